#!/usr/bin/env bash
# Speed-up of a work-directory build (docs/cluster.md) on this machine: the per-model steps
# (models, bags, pairs) of one release with 1 worker (K = 1) and with 2 workers (K = 2, both
# shards at once), each worker one process with --jobs 1 as a cluster task would be; the codebook
# and the merge run once either way. Both releases must have the same digest.
# Usage: bench/cluster_speedup.sh BUILD_DIR OUT_DIR BUILD_OPTIONS...   (--input ... etc.)
# Writes OUT_DIR/cluster_speedup.txt: per step the wall seconds with 1 and 2 workers and their
# ratio, the machine's load average before and after; the CPU seconds of the per-model steps with
# K = 1, with K = 2 in all and on the slowest worker (their ratio: the speed-up when each worker
# has a core to itself, which a shared machine may not give); and the two digests.
set -euo pipefail
bin=$1/builder/capgrasp-build; out=$2; shift 2
mkdir -p "$out"
report=$out/cluster_speedup.txt
: > "$out/times.txt"
: > "$out/cpu.txt"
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
          /usr/bin/time -f "$k $step $i %e %U %S" -a -o "$out/cpu.txt" \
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
  # CPU seconds (user + sys) of the per-model steps: in all, and of the slowest worker, whose
  # CPU bounds the wall time when each worker has a core of its own.
  echo
  printf '%-9s %12s %12s %14s %10s\n' step "CPU K=1" "CPU K=2 sum" "K=2 slowest" "bound"
  for step in models bags pairs; do
    awk -v s=$step '
      $2 == s && $1 == 1 {a += $5 + $6}
      $2 == s && $1 == 2 {b += $5 + $6; if ($5 + $6 > m) m = $5 + $6}
      END {printf "%-9s %12.1f %12.1f %14.1f %10.2f\n", s, a, b, m, a / m}' "$out/cpu.txt"
  done
  awk '
    $1 == 1 {a += $5 + $6}
    $1 == 2 {b += $5 + $6; w[$3] += $5 + $6}
    END {m = w[0] > w[1] ? w[0] : w[1];
         printf "%-9s %12.1f %12.1f %14.1f %10.2f\n", "per-model", a, b, m, a / m}' "$out/cpu.txt"
  echo "digest K=1: $("$bin" digest "$out/release1.db" | tail -1)"
  echo "digest K=2: $("$bin" digest "$out/release2.db" | tail -1)"
} > "$report"
cat "$report"
