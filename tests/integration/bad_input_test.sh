#!/usr/bin/env bash
# Bad files through the whole system: random bytes named x.obj, a truncated OFF, NaN
# coordinates, an empty file, faces that point past the vertices, a sketch that is no
# image. The CLI reports INVALID_ARGUMENT naming the problem; every service stays up and
# a good model is ingested and found afterwards.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

M="$DATA/cgal/meshes"
need_data "$M/eight.off" "$M/pig.off"
# A small message limit on the gateway, so that an oversized request is cheap to make.
export LIGHTBONE_GATEWAY_ARGS="--max_message_mb=2"
start_stack 2

head -c 6000 /dev/urandom >"$WORK/x.obj"
head -c 6000 /dev/urandom >"$WORK/noise.off"
# Header promises 468 vertices and 891 faces; the file stops after 100 vertex lines.
head -n 102 "$M/pig.off" >"$WORK/truncated.off"
# A valid mesh whose vertex 3 is NaN, one whose vertex 5 is infinite.
awk 'NR == 5 { print "nan nan nan"; next } { print }' "$M/eight.off" >"$WORK/nan.off"
awk 'NR == 7 { print "1 inf 0"; next } { print }' "$M/eight.off" >"$WORK/inf.off"
: >"$WORK/empty.off"
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 9999\n' >"$WORK/bad-index.off"
printf 'OFF\n0 0 0\n' >"$WORK/no-faces.off"
printf 'v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n' >"$WORK/bad-index.obj"

for f in x.obj noise.off truncated.off nan.off inf.off empty.off bad-index.off no-faces.off bad-index.obj; do
  cli ingest "$WORK/$f" >"$WORK/$f.out" 2>&1
  rc=$?
  check "ingest $f fails (exit $rc)" test "$rc" -ne 0
  check "ingest $f reports INVALID_ARGUMENT" grep -q INVALID_ARGUMENT "$WORK/$f.out"
  grep -m 1 -E 'INVALID_ARGUMENT|error' "$WORK/$f.out" | cut -c1-200 | sed 's/^ */      /'
done

log "an oversized request"
head -c $((3 * 1024 * 1024)) /dev/urandom >"$WORK/huge.obj"
cli ingest "$WORK/huge.obj" >"$WORK/huge.out" 2>&1
check "ingest of a 3 MiB file over a 2 MiB limit reports RESOURCE_EXHAUSTED" \
  grep -q RESOURCE_EXHAUSTED "$WORK/huge.out"
grep -m 1 RESOURCE_EXHAUSTED "$WORK/huge.out" | cut -c1-200 | sed 's/^ */      /'

log "bad queries"
cli search "$WORK/nan.off" >"$WORK/search-nan.out" 2>&1
check "search by a NaN mesh reports INVALID_ARGUMENT" grep -q INVALID_ARGUMENT "$WORK/search-nan.out"
# A mesh query is measured for roughness (the eroded descriptor's gate) only once valid.
cli search "$WORK/bad-index.off" >"$WORK/search-bad-index.out" 2>&1
check "search by a mesh with an out-of-range index reports INVALID_ARGUMENT" \
  grep -q INVALID_ARGUMENT "$WORK/search-bad-index.out"
cp "$WORK/x.obj" "$WORK/noise.png"
cli search --sketch "$WORK/noise.png" >"$WORK/search-noise.out" 2>&1
check "sketch search by a non-image reports INVALID_ARGUMENT" grep -q INVALID_ARGUMENT "$WORK/search-noise.out"

log "bad gateway flags"
"$BIN/lightbone-gateway" --shards=127.0.0.1:1 --query_erosion_min_fold=200 >"$WORK/flag.out" 2>&1
rc=$?
check "--query_erosion_min_fold=200 is refused (exit $rc)" test "$rc" -eq 2
check "the refusal names the flag" grep -q 'query_erosion_min_fold must be in' "$WORK/flag.out"

log "every service is still up and serving"
for svc in descriptor shard-0 shard-1 gateway; do check "$svc alive" alive "$svc"; done
check "status: all up" stack status

log "a good model after the bad ones"
check "ingest pig.off" cli ingest "$M/pig.off"
ans="$(cli --json search "$M/pig.off" -k 3)"
check_eq "only the good model is stored" 1 "$(jq '.results | length' <<<"$ans")"
