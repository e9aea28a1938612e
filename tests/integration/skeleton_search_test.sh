#!/usr/bin/env bash
# Skeleton signatures through the running stack, as a user drives it: `stack.sh up
# --skeletons` (the gateway gets the stack's shape service), `lightbone ingest` stores a
# signature with each model, `lightbone search --skeleton-weight` re-ranks by LightField +
# skeleton, for a stored model, a mesh file, and refuses a sketch; `--no-skeleton` models
# are still found.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

M="$DATA/cgal/meshes"
need_data "$M/pig.off" "$M/cow.off" "$M/elephant.off" "$M/eight.off" "$M/hand.off" "$M/camel.off"
need_file "$TOOLS/draw_sketch" "build target lightbone_it_draw_sketch"
command -v jq >/dev/null || fatal "jq is needed"

STACK_UP_ARGS="--skeletons" start_stack 2

log "ingest six CGAL meshes with skeleton signatures, one more without"
mkdir -p "$WORK/models"
for m in pig cow elephant eight hand camel; do cp "$M/$m.off" "$WORK/models/"; done
cli --json ingest "$WORK/models" >"$WORK/ingest.json" 2>"$WORK/ingest.err"
check "ingest exit status 0" test $? -eq 0
check_eq "six per-file lines with a stored signature" 6 \
  "$(jq -s '[.[] | select(.summary != true and .skeleton_stored == true and .skeleton_ms > 0)] | length' "$WORK/ingest.json")"
check_eq "summary counts six signatures" 6 "$(jq -s '.[-1].skeleton_stored' "$WORK/ingest.json")"
cli --json ingest "$M/pig.off" --id bare-pig --no-skeleton >"$WORK/bare.json" 2>"$WORK/bare.err"
check "--no-skeleton: stored without a signature, no error" \
  jqe -s '.[0] | .status == "OK" and .skeleton_stored == false and (has("skeleton_error") | not)' "$WORK/bare.json"

got="$(cli get eight)"
check "get: the eight's signature counts its two cycles" grep -q "skeleton  signature (rbf): .* 2 cycles" <<<"$got"
check "get --json: 21 signature values" jqe '.skeleton_signature.values | length == 21' <<<"$(cli --json get eight)"
check "get: a model without one says so" grep -q "skeleton  no signature" <<<"$(cli get bare-pig)"

log "search by a stored model, re-ranked"
plain="$(cli --json search --id cow -k 6)"
mixed="$(cli --json search --id cow -k 6 --skeleton-weight 0.3)"
check "plain search says nothing of skeletons" jqe 'has("skeleton_reranked") | not' <<<"$plain"
check "re-ranked, with a note" \
  jqe '.skeleton_reranked == true and (.skeleton_note | test("5 with a skeleton signature"))' <<<"$mixed"
check_eq "the same six hits, permuted" "$(jq -c '[.results[].id] | sort' <<<"$plain")" \
  "$(jq -c '[.results[].id] | sort' <<<"$mixed")"
check "each distance is LightField / median + 0.3 x skeleton" \
  jqe '([.results[].lightfield_distance] | sort | .[length / 2 | floor]) as $m
       | all(.results[]; (.distance - (.lightfield_distance / $m + 0.3 * .skeleton_distance)) | fabs < 1e-9)' <<<"$mixed"
check "combined distances ascend and their parts are given" \
  jqe '[.results[].distance] as $d | ($d == ($d | sort)) and
       all(.results[]; has("lightfield_distance") and .skeleton_distance >= 0)' <<<"$mixed"
check "the model without a signature takes the median skeleton term (1)" \
  jqe '.results[] | select(.id == "bare-pig") | .skeleton_distance == 1' <<<"$mixed"
table="$(cli search --id cow -k 3 --skeleton-weight 0.3)"
check "the table shows the parts and the note" \
  grep -q "combined.*lightfield.*skeleton" <<<"$table"
grep -q "(skeleton: re-ranked" <<<"$table" && pass "table note" || fail "table note: $table"

log "search by a mesh file: its skeleton comes from the shape service"
out="$(cli --json search "$M/elephant.off" -k 3 --skeleton-weight 0.3)"
check "the stored elephant first, both parts zero" \
  jqe '.skeleton_reranked and .results[0].id == "elephant" and .results[0].lightfield_distance == 0
       and (.results[0].skeleton_distance | fabs) < 1e-9' <<<"$out"

log "stats names the shape service"
out="$(cli --json stats)"
check "stats: the shape service is up" jqe '.shape_up == true and (.shape_address | length > 0)' <<<"$out"

log "refusals"
"$TOOLS/draw_sketch" "$WORK/disc.png" disc 256
err="$(cli search --sketch "$WORK/disc.png" --skeleton-weight 0.3 2>&1)"
check "a sketch cannot be re-ranked: exit 1, INVALID_ARGUMENT" \
  grep -q "INVALID_ARGUMENT.*sketch" <<<"$err"
err="$(cli search --id cow --skeleton-weight 20 2>&1)"
check "a weight outside [0, 10] is bad usage (exit 2)" test $? -eq 2
out="$(cli --json search --id bare-pig -k 3 --skeleton-weight 0.3)"
check "a query without a signature: LightField order, and why" \
  jqe '.skeleton_reranked == false and (.skeleton_note | test("without a skeleton signature"))' <<<"$out"
