#!/usr/bin/env bash
# Whole-stack benchmark: starts a cluster on loopback (deploy/local/stack.sh) with a fresh
# data folder, ingests the labelled furniture catalogue, and measures, through the gateway
# as a client sees it:
#   - ingest throughput (describe + thumbnail + synced write), models/s, with --jobs J
#   - retrieval quality and query latency by stored id (lightbone eval)
#   - query latency by mesh file (the query is described first) and by 2D sketch,
#     server-side (describe_ms + search_ms from the reply) and client wall time
# Never run by ctest. Prints one JSON object on stdout; progress on stderr.
#
# Usage: tests/bench/system/stack_bench.sh [--shards N] [--jobs J] [--queries Q]
#        env LIGHTBONE_BUILD (default build), LIGHTBONE_DATA (default data),
#        LIGHTBONE_SHARED (default ../shared)
set -euo pipefail
REPO="$(cd "$(dirname "$0")/../../.." && pwd)"
BUILD="${LIGHTBONE_BUILD:-$REPO/build}"
DATA="${LIGHTBONE_DATA:-$REPO/data}"
SHARED="${LIGHTBONE_SHARED:-$REPO/../shared}"
SHARDS=2 JOBS=2 QUERIES=40
while [ $# -gt 0 ]; do
  case "$1" in
    --shards) SHARDS="$2"; shift ;;
    --jobs) JOBS="$2"; shift ;;
    --queries) QUERIES="$2"; shift ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
  shift
done
LB="$BUILD/bin/lightbone"
TSV="$SHARED/data/furniture-dev.tsv"
[ -x "$LB" ] || { echo "build first: $LB missing" >&2; exit 1; }
[ -f "$TSV" ] || { echo "labels missing: $TSV" >&2; exit 1; }
"$REPO/scripts/fetch-data.sh" "$DATA" >&2

WORK="$(mktemp -d)"
PORT=$((20000 + RANDOM % 20000))
export LIGHTBONE_BUILD="$BUILD"
cleanup() { "$REPO/deploy/local/stack.sh" down --data "$WORK/stack" >/dev/null 2>&1 || true; rm -rf "$WORK"; }
trap cleanup EXIT
"$REPO/deploy/local/stack.sh" up --data "$WORK/stack" --shards "$SHARDS" --base-port "$PORT" >&2
GW="127.0.0.1:$PORT"

# Eval first, on the empty cluster: it ingests the TSV's rows and scores every query.
echo "== eval" >&2
"$LB" --gateway "$GW" --json eval --labels "$TSV" --root "$DATA/furniture" > "$WORK/eval.json"

# Then ingest the catalogue folder again with parallel jobs, to measure throughput (its
# ids are file paths, unlike the TSV's, so every model is stored a second time: the mesh
# and sketch queries below run over twice the catalogue).
echo "== ingest" >&2
t0=$(date +%s.%N)
"$LB" --gateway "$GW" --json ingest --jobs "$JOBS" "$DATA/furniture/Scopia" > "$WORK/ingest.json" 2>/dev/null || true
t1=$(date +%s.%N)
ingested=$(jq -s 'map(select(.summary == true))[0].ok' "$WORK/ingest.json")
ingest_s=$(awk -v a="$t0" -v b="$t1" 'BEGIN { printf "%.3f", b - a }')

echo "== mesh queries" >&2
files=$(awk -F'\t' 'NR > 1 && $4 != "misc" { print $5 }' "$TSV" | head -n "$QUERIES")
: > "$WORK/mesh.tsv"
for f in $files; do
  s=$(date +%s%N)
  out=$("$LB" --gateway "$GW" --json search -k 10 "$DATA/furniture/$f") || { echo "query $f failed" >&2; continue; }
  e=$(date +%s%N)
  echo "$out" | jq -r --arg wall "$(( (e - s) / 1000 ))" '[.describe_ms, .search_ms, ($wall|tonumber/1000)] | @tsv' >> "$WORK/mesh.tsv"
done

echo "== sketch queries" >&2
DRAW="$BUILD/bin/tests/draw_sketch"
: > "$WORK/sketch.tsv"
if [ -x "$DRAW" ]; then
  for shape in chair table disc; do
    "$DRAW" "$WORK/$shape.png" "$shape" >/dev/null 2>&1 || continue
    for rep in 1 2 3 4 5; do
      s=$(date +%s%N)
      out=$("$LB" --gateway "$GW" --json search -k 10 --sketch "$WORK/$shape.png") || continue
      e=$(date +%s%N)
      echo "$out" | jq -r --arg wall "$(( (e - s) / 1000 ))" '[.describe_ms, .search_ms, ($wall|tonumber/1000)] | @tsv' >> "$WORK/sketch.tsv"
    done
  done
fi

stats() {  # stats FILE COLUMN -> {"median":..,"p90":..,"max":..}
  cut -f"$2" "$1" | sort -g | awk '{ v[NR] = $1 } END {
    if (NR == 0) { print "null"; exit }
    m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
    p = v[int(0.9 * (NR - 1)) + 1]
    printf "{\"n\":%d,\"median\":%.3f,\"p90\":%.3f,\"max\":%.3f}", NR, m, p, v[NR] }'
}

jq -n \
  --argjson eval "$(cat "$WORK/eval.json")" \
  --argjson ingested "${ingested:-0}" --arg ingest_s "$ingest_s" \
  --argjson shards "$SHARDS" --argjson jobs "$JOBS" \
  --argjson mesh_describe "$(stats "$WORK/mesh.tsv" 1)" \
  --argjson mesh_search "$(stats "$WORK/mesh.tsv" 2)" \
  --argjson mesh_wall "$(stats "$WORK/mesh.tsv" 3)" \
  --argjson sketch_describe "$(stats "$WORK/sketch.tsv" 1)" \
  --argjson sketch_search "$(stats "$WORK/sketch.tsv" 2)" \
  --argjson sketch_wall "$(stats "$WORK/sketch.tsv" 3)" \
  '{shards: $shards, ingest: {models: $ingested, seconds: ($ingest_s|tonumber),
     models_per_s: ($ingested / ($ingest_s|tonumber)), jobs: $jobs},
    eval: ($eval | {nn, ft, st, e, dcg, queries, models, mean_query_ms}),
    mesh_query_ms: {describe: $mesh_describe, search: $mesh_search, client_wall: $mesh_wall},
    sketch_query_ms: {describe: $sketch_describe, search: $sketch_search, client_wall: $sketch_wall}}'
