#!/usr/bin/env bash
# The query server's load benchmark: capgrasp-serve on 127.0.0.1 and capgrasp-load, a separate
# client process, on loopback only. Usage: bench/serve_load.sh BUILD_DIR RELEASE OUT_DIR
# [DURATION_S]. Writes OUT_DIR/serve_load.json: one client (p50/p99), a single view, live
# cross-tests, 8 clients for DURATION_S (default 60) s, the server's resident memory before
# and after preparing its models, and its cache's per-model bytes and cold preparation time.
# PLAN_THREADS (default 2): the server's --plan-threads, the threads of one request's work.
set -euo pipefail
bin=$1; db=$2; out=$3; duration=${4:-60}; plan_threads=${PLAN_THREADS:-2}
mkdir -p "$out"
log="$out/serve.log"
"$bin/server/capgrasp-serve" --db "$db" --port 0 --threads 2 --plan-threads "$plan_threads" > "$log" 2>&1 &
pid=$!
trap 'kill -TERM $pid 2>/dev/null || true' EXIT
url=""
rss_start=""
for _ in $(seq 1 1200); do
  url=$(grep -o 'http://127.0.0.1:[0-9]*' "$log" | head -1 || true)
  if [ -n "$url" ] && [ -z "$rss_start" ]; then rss_start=$(awk '/VmRSS/ {print $2}' /proc/$pid/status); fi
  if [ -n "$url" ] && curl -sf "$url/v1/ready" >/dev/null; then break; fi
  sleep 0.5
done
rss_ready=$(awk '/VmRSS/ {print $2}' /proc/$pid/status)
load="$bin/bench/capgrasp-load --db $db --server $url"
$load --requests 5 --scans 5 > /dev/null || true   # warm-up
one=$($load --clients 1 --requests 60 --scans 30)
single=$($load --clients 1 --requests 30 --scans 30 --single-view)
live=$($load --clients 1 --requests 20 --scans 20 --crosstest live)
eight=$($load --clients 8 --duration-s "$duration" --scans 40)
rss_end=$(awk '/VmRSS/ {print $2}' /proc/$pid/status)
kill -TERM $pid && wait $pid
trap - EXIT
models=$(sqlite3 "$db" "SELECT COUNT(*) FROM models")
cat > "$out/serve_load.json" <<JSON
{"release": "$db", "models": $models, "cores": $(nproc), "plan_threads": $plan_threads,
 "server_rss_kib": {"listening": ${rss_start:-0}, "ready": $rss_ready, "end": $rss_end},
 "one_client": $one,
 "single_view": $single,
 "live_crosstest": $live,
 "eight_clients": $eight}
JSON
echo "serve_load: $out/serve_load.json"
