#!/usr/bin/env bash
# make bench: runs every Google Benchmark binary of bench/ and keeps their JSON beside the
# console output in $BUILD/bench-results/.
set -euo pipefail
bin=${1:-build}; shift || true
out="$bin/bench-results"
mkdir -p "$out"
for b in "$bin"/bench/capgrasp_*_bench; do
  [ -x "$b" ] || continue
  name=$(basename "$b")
  echo "== $name"
  "$b" --benchmark_out="$out/$name.json" --benchmark_out_format=json "$@" | tee "$out/$name.txt"
done
