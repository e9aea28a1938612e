#!/usr/bin/env bash
# The whole system as a user runs it: deploy/local/stack.sh with 3 shards, the CLI ingests
# real models (CGAL meshes and furniture OBJs), then searches by model, by a rotated and
# scaled copy, by sketch and by id; one shard is killed (partial answers, gateway stays
# up) and restarted (every model back); SIGTERM leaves logs ending with a stop line.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

M="$DATA/cgal/meshes"
F="$DATA/furniture/Scopia/scopia"
MODELS=("$M/pig.off" "$M/cow.off" "$M/elephant.off" "$M/hand.off" "$M/eight.off"
        "$M/cactus.off" "$F/chair/chair.obj" "$F/cup/cup.obj" "$F/round-table/round-table.obj"
        "$F/desk_lamp1/desk_lamp1.obj")
need_data "${MODELS[@]}"
need_file "$TOOLS/draw_sketch" "build target lightbone_it_draw_sketch"

start_stack 3

log "ingest ${#MODELS[@]} models"
ingest_out="$WORK/ingest.jsonl"
cli --json ingest "${MODELS[@]}" >"$ingest_out" 2>"$WORK/ingest.err"
check_eq "ingest exit status" 0 "$?"
acked_ids "$ingest_out" >"$WORK/acked.tsv"
check_eq "every model acknowledged" "${#MODELS[@]}" "$(wc -l <"$WORK/acked.tsv")"
id_of() { awk -F'\t' -v f="$1" '$1 == f { print $2; exit }' "$WORK/acked.tsv"; }
shard_of() { awk -F'\t' -v i="$1" '$2 == i { print $3; exit }' "$WORK/acked.tsv"; }

log "re-ingest is refused per model with ALREADY_EXISTS, nothing is duplicated"
cli ingest "$M/pig.off" >"$WORK/again.out" 2>&1
check "second ingest of pig.off reports ALREADY_EXISTS" grep -q ALREADY_EXISTS "$WORK/again.out"

log "stats"
stats="$(cli --json stats 2>&1)"
check_eq "stats counts every model" "${#MODELS[@]}" "$(jq -r '.model_count // .models // empty' <<<"$stats")"
check "plain stats runs" cli stats

log "search by an ingested model finds it at rank 1"
for f in "$M/pig.off" "$M/hand.off" "$F/chair/chair.obj" "$F/cup/cup.obj"; do
  ans="$(cli --json search "$f" -k 5)"
  check_eq "rank 1 for $(basename "$f")" "$(id_of "$f")" "$(hit_id "$ans" 0)"
  check_eq "all shards answered for $(basename "$f")" "3/3" \
    "$(jq -r '"\(.shards_answered)/\(.shards_total)"' <<<"$ans")"
done

log "a rotated, scaled and moved copy finds its original at rank 1"
transform_off "$M/pig.off" "$WORK/pig-turned.off" -v ax=37 -v ay=-64 -v az=121 -v s=3.5 -v tx=10 -v ty=-4 -v tz=2
transform_off "$F/chair/chair.obj" "$WORK/chair-turned.off" -v ax=90 -v ay=25 -v az=-40 -v s=0.2 -v tx=-3
transform_off "$M/elephant.off" "$WORK/elephant-turned.off" -v ax=-15 -v ay=180 -v az=33 -v s=7
for pair in "pig-turned.off:$M/pig.off" "chair-turned.off:$F/chair/chair.obj" \
            "elephant-turned.off:$M/elephant.off"; do
  ans="$(cli --json search "$WORK/${pair%%:*}" -k 5)"
  check_eq "rank 1 for ${pair%%:*}" "$(id_of "${pair#*:}")" "$(hit_id "$ans" 0)"
done

log "search by id excludes the model itself and ranks the others"
ans="$(cli --json search --id "$(id_of "$M/cow.off")" -k 20)"
check_eq "search --id returns every other model" "$(( ${#MODELS[@]} - 1 ))" "$(jq '.results | length' <<<"$ans")"
check "search --id leaves the query out" \
  test -z "$(jq -r --arg id "$(id_of "$M/cow.off")" '.results[] | select(.id == $id) | .id' <<<"$ans")"
check "distances ascend" jqe '[.results[].distance] as $d | $d == ($d | sort)' <<<"$ans"

log "sketch search with a drawn chair"
"$TOOLS/draw_sketch" "$WORK/chair-sketch.png" chair 256
"$TOOLS/draw_sketch" "$WORK/disc-sketch.png" disc 256
ans="$(cli --json search --sketch "$WORK/chair-sketch.png" -k 5)"
check_eq "sketch search returns 5 hits" 5 "$(jq '.results | length' <<<"$ans")"
check_eq "sketch search not partial" false "$(jq -r '.partial' <<<"$ans")"
chair_ranking="$(jq -c '[.results[].id]' <<<"$ans")"
ans="$(cli --json search --sketch "$WORK/disc-sketch.png" -k 5)"
check "a different drawing ranks the models differently" \
  test "$chair_ranking" != "$(jq -c '[.results[].id]' <<<"$ans")"
ans="$(cli --json search --sketch "$WORK/chair-sketch.png" "$WORK/disc-sketch.png" -k 3)"
check_eq "two-sketch search returns 3 hits" 3 "$(jq '.results | length' <<<"$ans")"

log "get"
check "get pig" cli get "$(id_of "$M/pig.off")"
cli get no-such-model-id >"$WORK/get-missing.out" 2>&1
check "get of an unknown id fails with NOT_FOUND" grep -q NOT_FOUND "$WORK/get-missing.out"

log "stack.sh up on a running stack says so and succeeds"
out="$(stack up 2>&1)"
check_eq "second up exit status" 0 "$?"
check "second up says already running" grep -q "already running" <<<"$out"
check "status shows every service up" stack status

log "a frozen (SIGSTOPped) shard: the answer is partial within the shard deadline, no hang"
frozen="$(pid_of shard-0)"
kill -STOP "$frozen"
t0=$(date +%s%N)
ans="$(cli --json --timeout 20 search --id "$(id_of "$M/pig.off")" -k 20 --shard-timeout-ms 1500)"
t1=$(date +%s%N)
kill -CONT "$frozen"
check_eq "search with a frozen shard is partial" true "$(jq -r '.partial' <<<"$ans")"
check_eq "shards answered with one frozen" "$((SHARD_COUNT - 1))/$SHARD_COUNT" \
  "$(jq -r '"\(.shards_answered)/\(.shards_total)"' <<<"$ans")"
check "the failure names shard 0 as past its deadline" \
  jqe '.failures | map(select(.shard == 0 and (.error | test("DEADLINE")))) | length == 1' <<<"$ans"
# 1.5 s shard deadline; generous bound for a loaded 2-core machine, far below the 20 s
# client deadline a hang would run into.
check "answered without waiting for the frozen shard" test $(( (t1 - t0) / 1000000 )) -lt 10000
ans="$(cli --json search --id "$(id_of "$M/pig.off")" -k 20)"
check_eq "the thawed shard answers again" "false $SHARD_COUNT/$SHARD_COUNT" \
  "$(jq -r '"\(.partial) \(.shards_answered)/\(.shards_total)"' <<<"$ans")"

log "kill -9 one shard: answers are partial, the gateway stays up"
victim=""
for ((i = 0; i < SHARD_COUNT; i++)); do
  n="$(awk -F'\t' -v s="$i" '$3 == s' "$WORK/acked.tsv" | wc -l)"
  if [ "$n" -gt 0 ] && [ "$n" -lt "${#MODELS[@]}" ]; then victim=$i; break; fi
done
[ -n "$victim" ] || fatal "no shard holds some but not all models: $(cut -f3 "$WORK/acked.tsv" | tr '\n' ' ')"
on_victim="$(awk -F'\t' -v s="$victim" '$3 == s { print $2 }' "$WORK/acked.tsv" | sort)"
vpid="$(pid_of "shard-$victim")"
kill -9 "$vpid"
while kill -0 "$vpid" 2>/dev/null; do sleep 0.1; done
ans="$(cli --json search "$M/pig.off" -k 20)"
check_eq "search after kill is partial" true "$(jq -r '.partial' <<<"$ans")"
check_eq "shards answered after kill" "$((SHARD_COUNT - 1))/$SHARD_COUNT" \
  "$(jq -r '"\(.shards_answered)/\(.shards_total)"' <<<"$ans")"
check_eq "hits come from the live shards only" "$(( ${#MODELS[@]} - $(wc -w <<<"$on_victim") ))" \
  "$(jq '.results | length' <<<"$ans")"
check "no hit from the dead shard" test -z "$(comm -12 <(jq -r '.results[].id' <<<"$ans" | sort) <(echo "$on_victim"))"
check "gateway still serving" "$CLI" health "$(gateway_addr)"
check "gateway process alive" alive gateway
check "status exits 3 with a shard down" test "$(stack status >/dev/null 2>&1; echo $?)" = 3

log "restart: stack.sh up brings the shard back with its models"
restart_stack
ans="$(cli --json search "$M/pig.off" -k 20)"
check_eq "search after restart is complete" "false $SHARD_COUNT/$SHARD_COUNT" \
  "$(jq -r '"\(.partial) \(.shards_answered)/\(.shards_total)"' <<<"$ans")"
check_eq "every model is back" "${#MODELS[@]}" "$(jq '.results | length' <<<"$ans")"
missing=0
while IFS=$'\t' read -r _ id _; do cli get "$id" >/dev/null 2>&1 || missing=$((missing + 1)); done <"$WORK/acked.tsv"
check_eq "get finds every model after restart" 0 "$missing"

log "delete"
del="$(id_of "$M/eight.off")"
check "delete eight" cli delete "$del"
cli get "$del" >"$WORK/get-deleted.out" 2>&1
check "get after delete fails with NOT_FOUND" grep -q NOT_FOUND "$WORK/get-deleted.out"
ans="$(cli --json search "$M/eight.off" -k 20)"
check "a deleted model is no longer found" \
  test -z "$(jq -r --arg id "$del" '.results[] | select(.id == $id) | .id' <<<"$ans")"

log "SIGTERM: every service drains and logs a stop line last"
stack down --grace 20
for f in "$STACK_DIR"/logs/*.log; do
  check "$(basename "$f") ends with a stop event" \
    jq -e 'select(.event != null) | .event == "stopped"' <<<"$(tail -n 1 "$f")"
done
check "no service left running" test -z "$(for s in "$STACK_DIR"/run/*.pid; do [ -f "$s" ] && cat "$s"; done)"
