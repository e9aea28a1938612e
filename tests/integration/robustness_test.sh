#!/usr/bin/env bash
# Robustness of the running system (paper sec. 4.3) on half of the shared labelled
# furniture catalogue (every other row, to stay near a minute): `lightbone eval --perturb`
# queries with a randomly transformed, noisy or decimated copy of each model, searched by
# mesh. Asserts the answers are complete, the original model is usually found first, the
# measures stay sane next to the unperturbed eval, and a seed reproduces its run.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

LABELS="$SHARED/data/furniture-dev.tsv"
if [ ! -d "$SHARED" ]; then
  skip "no shared folder at $SHARED (set LIGHTBONE_SHARED) for the labelled catalogue"
fi
need_file "$LABELS" "the shared labelled catalogue (LIGHTBONE_SHARED=$SHARED)"
need_data "$DATA/furniture/Scopia/scopia"
SUBSET="$WORK/labels.tsv"
awk 'NR == 1 || NR % 2 == 0' "$LABELS" >"$SUBSET"
start_stack 2

log "plain eval on $(($(wc -l <"$SUBSET") - 1)) labelled models"
cli --json eval --labels "$SUBSET" --root "$DATA/furniture" >"$WORK/plain.json" 2>"$WORK/plain.err"
check "plain eval exit status 0" test $? -eq 0
jq -c '{nn, ft, st, e, dcg, queries, models}' "$WORK/plain.json"
check "at least 80 queries" jqe '.queries >= 80' <"$WORK/plain.json"
queries="$(jq -r '.queries' "$WORK/plain.json")"
plain_nn="$(jq -r '.nn' "$WORK/plain.json")"

# Lower bounds on how often the original is hit 1: LightField is robust to all three, but
# its 10 light fields only approximate rotation invariance, noise of 3% of the diagonal
# shreds thin parts, and some catalogue models have exact twins (a tie may rank first).
declare -A MIN_RANK1=([similarity]=0.6 [noise]=0.4 [noise-axis]=0.6 [decimate]=0.7)
for p in similarity noise noise-axis decimate; do
  log "eval --perturb $p"
  cli --json eval --labels "$SUBSET" --root "$DATA/furniture" --perturb "$p" \
    >"$WORK/$p.json" 2>"$WORK/$p.err"
  check "$p: exit status 0" test $? -eq 0
  tail -n 1 "$WORK/$p.err"
  jq -c '{perturb, nn, ft, st, e, dcg, self_rank1, self_rank1_strict, self_mean_rank, self_missing, mean_query_ms}' \
    "$WORK/$p.json"
  check_eq "$p: perturb key" "$p" "$(jq -r '.perturb' "$WORK/$p.json")"
  check_eq "$p: same queries as the plain eval" "$queries" "$(jq -r '.queries' "$WORK/$p.json")"
  check_eq "$p: every original among the hits" 0 "$(jq -r '.self_missing' "$WORK/$p.json")"
  check "$p: no partial answers" jqe '.partial_answers == 0' <"$WORK/$p.json"
  # shellcheck disable=SC2016  # $m and $n below are jq variables
  check "$p: original first for >= ${MIN_RANK1[$p]} of queries" \
    jqe --argjson m "${MIN_RANK1[$p]}" '.self_rank1 >= $m' <"$WORK/$p.json"
  check "$p: ties counted as first: self_rank1 >= self_rank1_strict" \
    jqe '.self_rank1 >= .self_rank1_strict' <"$WORK/$p.json"
  check "$p: mean rank of the original >= 1" jqe '.self_mean_rank >= 1' <"$WORK/$p.json"
  check "$p: measures within [0, 1], FT <= ST" \
    jqe '([.nn, .ft, .st, .e, .dcg] | all(. >= 0 and . <= 1)) and .ft <= .st' <"$WORK/$p.json"
  # shellcheck disable=SC2016
  check "$p: NN within 0.2 of the unperturbed $plain_nn" \
    jqe --argjson n "$plain_nn" '.nn >= $n - 0.2' <"$WORK/$p.json"
done

log "the same seed reproduces a run"
cli --json eval --labels "$SUBSET" --root "$DATA/furniture" --perturb decimate --seed 1 \
  >"$WORK/again.json" 2>/dev/null
check_eq "decimate --seed 1 again: same measures and self ranks" \
  "$(jq -c '[.nn, .ft, .st, .e, .dcg, .self_rank1, .self_rank1_strict, .self_mean_rank]' "$WORK/decimate.json")" \
  "$(jq -c '[.nn, .ft, .st, .e, .dcg, .self_rank1, .self_rank1_strict, .self_mean_rank]' "$WORK/again.json")"

log "bad perturbation names are refused"
out="$(cli eval --labels "$SUBSET" --root "$DATA/furniture" --perturb twist 2>&1)"
check "unknown perturbation: exit status not 0" test $? -ne 0
check "unknown perturbation: the message names the choices" \
  grep -q "similarity,noise,noise-axis,decimate" <<<"$out"
