#!/usr/bin/env bash
# Speed-up of a work-directory build (docs/cluster.md) on this machine: the per-model steps
# (models, bags, pairs) of one release with 1 worker (K = 1) and with 2 workers (K = 2, both
# shards at once), each worker one process with --jobs 1 as a cluster task would be; the codebook
# and the merge run once either way. Both releases must have the same digest.
# Usage: bench/cluster_speedup.sh BUILD_DIR OUT_DIR BUILD_OPTIONS...   (--input ... etc.)
# Writes OUT_DIR/cluster_speedup.txt: per step the wall seconds with 1 and 2 workers and their
# ratio, the machine's load average before and after, and the two digests.
set -euo pipefail
bin=$1/builder/capgrasp-build; out=$2; shift 2
mkdir -p "$out"
report=$out/cluster_speedup.txt
: > "$out/times.txt"
now() { date +%s.%N; }
run_k() {
  local k=$1 work=$out/work$1 local_dir=$out/local$1
  shift
  rm -rf "$work" "$local_dir" "$out/release$1.db"
  "$bin" plan --work "$work" --shards "$k" "$@" > /dev/null
  for step in models codebook bags pairs merge; do
    local start; start=$(now)
    case $step in
      codebook) "$bin" codebook --work "$work" --local-dir "$local_dir" --jobs 1 --quiet > /dev/null ;;
      merge) "$bin" merge --work "$work" --local-dir "$local_dir" --out "$out/release$k.db" \
               --quiet > /dev/null ;;
      *)
        local pids=()
        for ((i = 0; i < k; i++)); do
          "$bin" shard --step "$step" --shard "$i/$k" --work "$work" --local-dir "$local_dir" \
            --jobs 1 --quiet > "$out/$step.$i-of-$k.log" &
          pids+=($!)
        done
        for p in "${pids[@]}"; do wait "$p"; done ;;
    esac
    echo "$k $step $(awk -v a="$(now)" -v b="$start" 'BEGIN {print a - b}')" >> "$out/times.txt"
  done
}
load_before=$(cut -d' ' -f1-3 /proc/loadavg)
run_k 1 "$@"
run_k 2 "$@"
load_after=$(cut -d' ' -f1-3 /proc/loadavg)
{
  echo "cores: $(nproc); load average before: $load_before; after: $load_after"
  echo "models: $(sqlite3 "$out/release1.db" 'SELECT COUNT(*) FROM models')"
  printf '%-9s %10s %10s %8s\n' step "1 worker" "2 workers" speedup
  for step in models codebook bags pairs merge; do
    a=$(awk -v s=$step '$1 == 1 && $2 == s {print $3}' "$out/times.txt")
    b=$(awk -v s=$step '$1 == 2 && $2 == s {print $3}' "$out/times.txt")
    printf '%-9s %10.1f %10.1f %8.2f\n' "$step" "$a" "$b" "$(awk -v a="$a" -v b="$b" 'BEGIN {print a / b}')"
  done
  a=$(awk '$1 == 1 && ($2 == "models" || $2 == "bags" || $2 == "pairs") {t += $3} END {print t}' "$out/times.txt")
  b=$(awk '$1 == 2 && ($2 == "models" || $2 == "bags" || $2 == "pairs") {t += $3} END {print t}' "$out/times.txt")
  printf '%-9s %10.1f %10.1f %8.2f\n' per-model "$a" "$b" "$(awk -v a="$a" -v b="$b" 'BEGIN {print a / b}')"
  echo "digest K=1: $("$bin" digest "$out/release1.db" | tail -1)"
  echo "digest K=2: $("$bin" digest "$out/release2.db" | tail -1)"
} > "$report"
cat "$report"
