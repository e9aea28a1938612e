#!/usr/bin/env bash
# Runs lightbone-bench-retrieval at 10k, 100k and 1M models and keeps each JSON object in
# OUT (default data/bench/results, gitignored), with the load average before and after.
# Never run by ctest. The 1M step needs ~5 GB of disk per shard count and up to ~8 GB of
# memory (the largest in-process index, then four shard processes); it deletes its stores
# afterwards unless KEEP=1.
#
# Usage: tests/bench/retrieval/run_all.sh [SIZES...]     (default: 10000 100000 1000000)
#        env LIGHTBONE_BUILD (default build), OUT, QUERIES (20), CLIENTS (4), KEEP
set -euo pipefail
REPO="$(cd "$(dirname "$0")/../../.." && pwd)"
BUILD="${LIGHTBONE_BUILD:-$REPO/build}"
OUT="${OUT:-$REPO/data/bench/results}"
QUERIES="${QUERIES:-20}"
CLIENTS="${CLIENTS:-4}"
BENCH="$BUILD/bin/lightbone-bench-retrieval"
[ -x "$BENCH" ] || { echo "build first: $BENCH missing" >&2; exit 1; }
mkdir -p "$OUT"
sizes=("$@")
[ ${#sizes[@]} -gt 0 ] || sizes=(10000 100000 1000000)
for n in "${sizes[@]}"; do
  extra=()
  shards=1,2,4
  if [ "$n" -ge 1000000 ]; then
    # One-thread exhaustive search of 1M models takes ~8 s a query: 5 of them.
    extra+=(--single_thread_queries 5)
    [ "${KEEP:-0}" = 1 ] || extra+=(--keep_stores=false)
    shards="${SHARDS_1M:-4}"
  fi
  echo "== $n models ($(cut -d' ' -f1-3 /proc/loadavg))" >&2
  "$BENCH" --models "$n" --shards "$shards" --queries "$QUERIES" --clients "$CLIENTS" \
    --json "${extra[@]}" > "$OUT/retrieval-$n.json"
  echo "   -> $OUT/retrieval-$n.json" >&2
done
