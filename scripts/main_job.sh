#!/usr/bin/env bash
# sartor's main job end to end, on the embedded default (one SQLite file):
#   1. populate a body database: synthesised people (ANSUR II joint distribution
#      per sex), each scanned in memory, run through the scan pipeline and stored;
#   2. query it: percentiles, a size chart with its representative bodies;
#   3. train the surrogate on the stored bodies and generate a made-to-measure
#      body and a dress from four tape measurements.
#
# Usage: bash scripts/main_job.sh [--count N] [--out DIR] [--build-dir DIR]
#   --count N   people to populate (default 2000, about 8.5 minutes on 2 cores;
#               --count 300 for a quick run of about 1.5 minutes)
#   --out DIR   where the database and the files go (default out/)
set -euo pipefail
cd "$(dirname "$0")/.."
count=2000
out=out
build=build
while [ $# -gt 0 ]; do
  case "$1" in
    --count) count="$2"; shift 2 ;;
    --out) out="$2"; shift 2 ;;
    --build-dir) build="$2"; shift 2 ;;
    *) echo "main_job.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
sartor="$build/sartor"
db="$out/population.sartor"
mkdir -p "$out"
echo "== populate $count people into $db" >&2
# A body the pipeline refuses is recorded with its reason; the job goes on.
# A person the pipeline refuses is recorded with the reason and replaced by the
# next of the same sex; see them with:
#   sartor sql "SELECT file_name, error FROM scans WHERE status = 'failed'" --db FILE
"$sartor" populate --count "$count" --seed 1 --db "$db"
echo "== key measurements" >&2
"$sartor" stats stature bust_girth waist_girth hip_girth --db "$db"
echo "== women's dress size chart (bust x hip), 90% cover" >&2
"$sartor" sizes --preset womens-dress --sex female --cover 0.9 --db "$db" \
  --svg "$out/sizes.svg" --export-representatives "$out/sizes"
echo "== train the surrogate on the stored bodies" >&2
"$sartor" train --db "$db" --folds 5
echo "== made to measure: a body and a dress from four measurements" >&2
"$sartor" generate --db "$db" --sex female --stature 1650 --bust-girth 920 --waist-girth 740 \
  --hip-girth 1000 -o "$out/mtm_body.glb" --measurements "$out/mtm_body.smis"
"$sartor" garment --db "$db" --sex female --stature 1650 --bust-girth 920 --waist-girth 740 \
  --hip-girth 1000 --type dress -o "$out/mtm_dress"
"$sartor" view "$out/mtm_body.glb" "$out/mtm_dress/garment.glb" -o "$out/mtm_view.html"
echo "== the report: population, size chart, representative bodies and the dress in one page" >&2
"$sartor" report --db "$db" --chart womens-dress \
  --measure stature=1650,bust_girth=920,waist_girth=740,hip_girth=1000 -o "$out/report.html"
echo "== done: $out/ (database, size chart, representatives, made-to-measure body, dress patterns, viewer, report.html)" >&2
