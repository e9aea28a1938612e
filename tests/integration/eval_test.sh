#!/usr/bin/env bash
# Retrieval quality of the running system on the shared labelled furniture catalogue:
# `lightbone eval` ingests every row through the gateway, queries each model of a class
# with 2+ members by its id, and scores the rankings with the Princeton Shape Benchmark
# measures. Asserts the measures are sane for LightField descriptors (the paper reports
# DCG ~0.64 on the PSB; random ranking on this catalogue scores far lower).
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

LABELS="$SHARED/data/furniture-dev.tsv"
# The labels exist only in the shared folder beside the checkout (CI has it); on a
# machine without one there is nothing to score: skip (ctest's SKIP_RETURN_CODE 77).
if [ ! -d "$SHARED" ]; then
  skip "no shared folder at $SHARED (set LIGHTBONE_SHARED) for the labelled catalogue"
fi
need_file "$LABELS" "the shared labelled catalogue (LIGHTBONE_SHARED=$SHARED)"
need_data "$DATA/furniture/Scopia/scopia"
start_stack 2

log "eval on $(($(wc -l <"$LABELS") - 1)) labelled models"
cli --json eval --labels "$LABELS" --root "$DATA/furniture" -j 2 >"$WORK/eval.json" 2>"$WORK/eval.err"
rc=$?
tail -n 5 "$WORK/eval.err"
jq -c '{nn, ft, st, e, dcg, queries, models, mean_query_ms, partial_answers}' "$WORK/eval.json"
rows=$(($(wc -l <"$LABELS") - 1))
failures="$(jq -r '.ingest_failures | length' "$WORK/eval.json")"
# eval exits 1 when some rows could not be ingested (and excludes them); a handful of the
# catalogue's OBJ files are refused by the mesh loader today (reported, see eval.err).
check "eval exit status $rc: 0, or 1 for ingest failures only" \
  test "$rc" -eq 0 -o \( "$rc" -eq 1 -a "$failures" -gt 0 \)
check_eq "rows ingested + rows refused" "$rows" "$(( $(jq -r '.models' "$WORK/eval.json") + failures ))"
check "at most 2% of the catalogue refused ($failures)" test $((failures * 100)) -le $((rows * 2))
check "every refusal is a clear INVALID_ARGUMENT" \
  jqe '.ingest_failures | all(test("INVALID_ARGUMENT"))' <"$WORK/eval.json"
check "at least 200 queries" jqe '.queries >= 200' <"$WORK/eval.json"
check "no partial answers" jqe '.partial_answers == 0' <"$WORK/eval.json"
check "nearest neighbour > 0.4" jqe '.nn > 0.4' <"$WORK/eval.json"
check "DCG > 0.4" jqe '.dcg > 0.4' <"$WORK/eval.json"
check "measures ordered: first tier <= second tier <= 1" jqe '.ft <= .st and .st <= 1' <"$WORK/eval.json"
check "measures within [0, 1]" jqe '[.nn, .ft, .st, .e, .dcg] | all(. >= 0 and . <= 1)' <"$WORK/eval.json"

log "a second eval reuses the stored models and scores the same"
cli --json eval --labels "$LABELS" --root "$DATA/furniture" >"$WORK/eval2.json" 2>/dev/null
check_eq "second eval reuses every stored model" "$(jq -r '.models' "$WORK/eval.json")" \
  "$(jq -r '.reused' "$WORK/eval2.json")"
check_eq "same NN and DCG" "$(jq -c '[.nn, .dcg]' "$WORK/eval.json")" "$(jq -c '[.nn, .dcg]' "$WORK/eval2.json")"
