#!/usr/bin/env bash
# make demo: unpack the Sweet Home 3D catalogs, pick the small household objects (largest side
# under 30 cm), build a release of them (ingest, render), dump views and contact sheets, then
# render a noisy sensor view of one object as a robot's RGB-D camera would see it.
set -euo pipefail
bin=${1:-build}; demo=${2:-build/demo}; sh3f=${3:-/usr/share/sweethome3d/furniture}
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
"$bin/builder/capgrasp-build" --input "$demo/manifest.csv" --out "$demo/release.db" \
  --dump-views "$demo/views"
# A query as a sensor sees it: the KatorLegaz coffee mug, 0.6 m away, Kinect-like camera.
mug=$(grep -m1 '^Coffee mug' "$demo/manifest.csv" | cut -d, -f2 || true)
if [ -n "$mug" ]; then
  "$bin/tools/capgrasp-render" --mesh "$demo/$mug" --size-m 0.12 \
    --look-from 0.45,0.35,0.25 --noise --out "$demo/query_depth.png" --pose-out "$demo/query_pose.json"
  echo "demo: sensor view of the coffee mug in $demo/query_depth.png"
fi
echo "demo: release $demo/release.db"
sqlite3 "$demo/release.db" "SELECT COUNT(*) || ' models, ' || (SELECT COUNT(*) FROM views) || ' views, ' || (SELECT COUNT(*) FROM rejects) || ' rejected' FROM models"
echo "demo: contact sheets in $demo/views/*/contact_sheet.png"
