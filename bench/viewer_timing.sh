#!/usr/bin/env bash
# The web viewer's first paint and query-to-picture time: capgrasp-serve on 127.0.0.1 (2 request
# threads) and bench/viewer_timing.mjs in Debian's chromium, loopback only. Usage:
#   bench/viewer_timing.sh BUILD_DIR RELEASE OUT_DIR [MODEL_IDS] [LOADS]
# Writes OUT_DIR/viewer_timing.json and, in OUT_DIR, viewer-query.png and viewer-release.png
# (the first model's query and release views).
set -euo pipefail
here=$(cd "$(dirname "$0")/.." && pwd)
bin=$1; db=$2; out=$3; models=${4:-1}; loads=${5:-5}
mkdir -p "$out"
log="$out/viewer_serve.log"
"$bin/server/capgrasp-serve" --db "$db" --port 0 --threads 2 > "$log" 2>&1 &
pid=$!
trap 'kill -TERM $pid 2>/dev/null || true' EXIT
url=""
for _ in $(seq 1 1200); do
  url=$(grep -o 'http://127.0.0.1:[0-9]*' "$log" | head -1 || true)
  if [ -n "$url" ] && curl -sf "$url/v1/ready" >/dev/null; then break; fi
  sleep 0.5
done
node "$here/bench/viewer_timing.mjs" --url "$url" --modules "$here/server/viewer/node_modules" \
  --models "$models" --loads "$loads" --screenshots "$out" > "$out/viewer_timing.json"
kill -TERM $pid && wait $pid
trap - EXIT
cat "$out/viewer_timing.json"
