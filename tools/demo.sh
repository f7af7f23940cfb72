#!/usr/bin/env bash
# make demo: unpack the Sweet Home 3D catalogs, pick the small household objects (largest side
# under 30 cm), build a release of them (ingest, render), dump views and contact sheets, then
# render a noisy sensor view of one object as a robot's RGB-D camera would see it.
set -euo pipefail
bin=${1:-build}; demo=${2:-build/demo}; sh3f=${3:-/usr/share/sweethome3d/furniture}
if ! ls "$sh3f"/*.sh3f >/dev/null 2>&1; then
  echo "demo: no .sh3f catalogs in $sh3f (install Debian's sweethome3d-furniture: make deps)" >&2
  exit 1
fi
mkdir -p "$demo/catalogs"
catalogs=()
for f in "$sh3f"/*.sh3f; do
  name=$(basename "$f" .sh3f)
  dir="$demo/catalogs/$name"
  if [ ! -f "$dir/.unpacked" ]; then
    echo "demo: unpacking $f"
    rm -rf "$dir" && mkdir -p "$dir"
    unzip -q -o "$f" -d "$dir"
    touch "$dir/.unpacked"
  fi
  catalogs+=(--catalog "$dir")
done
"$bin/tools/capgrasp-sh3f" "${catalogs[@]}" --max-size-cm 30 --out "$demo/manifest.csv"
# One object is held out of the release (the first mug, else the last row): the query at the
# end is of an object the release has never seen.
held_row=$(awk 'NR > 1 && tolower($0) ~ /mug/ { print NR; exit }' "$demo/manifest.csv")
held_row=${held_row:-$(wc -l < "$demo/manifest.csv")}
awk -v n="$held_row" -v h="$demo/holdout.csv" -v r="$demo/release.csv" \
  'NR == 1 { print > h; print > r; next } NR == n { print > h; next } { print > r }' "$demo/manifest.csv"
"$bin/builder/capgrasp-build" --input "$demo/release.csv" --out "$demo/release.db" \
  --dump-views "$demo/views" --codebook-words 500 --codebook-knn 100 \
  --grasp-trials 200
# A query as a sensor sees it: a coffee mug of the release, seen by a Kinect-like camera
# (640 x 480, f = 525 px) from 0.6 m, with sensor noise. Sweet Home 3D models are y-up.
mug=$(sqlite3 "$demo/release.db" "SELECT model_id FROM models WHERE name LIKE 'Coffee mug%' ORDER BY model_id LIMIT 1")
if [ -n "$mug" ]; then
  eye=$(sqlite3 -separator ' ' "$demo/release.db" "SELECT com_x_m, com_y_m, com_z_m FROM models WHERE model_id = $mug" |
        awk '{printf "%.4f,%.4f,%.4f", $1 + 0.42, $2 + 0.30, $3 + 0.30}')
  "$bin/tools/capgrasp-render" --db "$demo/release.db" --model "$mug" --look-from "$eye" --up 0,1,0 \
    --noise --out "$demo/query_depth.png"
  "$bin/tools/capgrasp-render" views --db "$demo/release.db" --model "$mug" --out-dir "$demo/mug_views"
  echo "demo: sensor view of the coffee mug: $demo/query_depth.png (+ .json); its 60 views: $demo/mug_views"
  "$bin/tools/capgrasp-render" grasp --db "$demo/release.db" --model "$mug" --out "$demo/mug_grasp.png"
  echo "demo: the mug's best planned Barrett grasp: $demo/mug_grasp.png"
fi
echo "demo: release $demo/release.db"
sqlite3 "$demo/release.db" "SELECT COUNT(*) || ' models, ' || (SELECT COUNT(*) FROM views) || ' views, ' || (SELECT COUNT(*) FROM grasps) || ' grasps, ' || (SELECT COUNT(*) FROM rejects) || ' rejected' FROM models"
echo "demo: contact sheets in $demo/views/*/contact_sheet.png"

# The online half: the held-out object (ingested alone, for its mesh at real size) seen by the
# sensor from 0.6 m, posted to a running capgrasp-serve, the ranked grasps printed and drawn.
"$bin/builder/capgrasp-build" --input "$demo/holdout.csv" --out "$demo/holdout.db" --stages ingest --quiet
held=$(sqlite3 "$demo/holdout.db" "SELECT name FROM models LIMIT 1")
eye=$(sqlite3 -separator ' ' "$demo/holdout.db" "SELECT com_x_m, com_y_m, com_z_m FROM models LIMIT 1" |
      awk '{printf "%.4f,%.4f,%.4f", $1 + 0.42, $2 + 0.30, $3 + 0.30}')
"$bin/tools/capgrasp-render" --db "$demo/holdout.db" --model 1 --look-from "$eye" --up 0,1,0 \
  --noise --seed 3 --out "$demo/unseen_depth.png"
log="$demo/serve.log"
"$bin/server/capgrasp-serve" --db "$demo/release.db" --port 0 > "$log" 2>&1 &
serve_pid=$!
trap 'kill -TERM $serve_pid 2>/dev/null || true' EXIT
url=""
for _ in $(seq 1 600); do
  url=$(grep -o 'http://127.0.0.1:[0-9]*' "$log" | head -1 || true)
  if [ -n "$url" ] && curl -sf "$url/v1/ready" >/dev/null; then break; fi
  sleep 0.5
done
echo "demo: capgrasp-serve at $url; query: '$held', not in the release"
"$bin/server/capgrasp-query" --server "$url" --depth "$demo/unseen_depth.png" --db "$demo/release.db" \
  --json "$demo/unseen_plan.json" --picture "$demo/unseen_plan.png"
kill -TERM $serve_pid && wait $serve_pid
trap - EXIT
echo "demo: ranked grasps $demo/unseen_plan.json, picture $demo/unseen_plan.png"
