#!/usr/bin/env bash
# Durability: ingest many furniture models in the background, kill -9 a shard in the
# middle, restart it with stack.sh up, then every model the CLI reported as acknowledged
# must be retrievable with `get` (an ingest is acknowledged only once synced).
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

F="$DATA/furniture/Scopia/scopia"
need_data "$F"
# 48 of the smaller models, a stable choice.
mapfile -t FILES < <(find "$F" -name '*.obj' -size -400k | sort | head -n 48)
[ "${#FILES[@]}" -ge 40 ] || fatal "expected at least 40 furniture models under $F"

start_stack 2

log "ingest ${#FILES[@]} models in the background"
cli --json ingest "${FILES[@]}" >"$WORK/ingest.jsonl" 2>"$WORK/ingest.err" &
ingest_pid=$!
# Kill shard-0 once it has stored a few models (its log has one line per Put).
puts() { grep -c '"method":"Put"' "$STACK_DIR/logs/shard-0.log" 2>/dev/null || true; }
while [ "$(puts)" -lt 4 ] && kill -0 $ingest_pid 2>/dev/null; do sleep 0.1; done
check "ingest still running when the shard is killed" kill -0 $ingest_pid
victim="$(pid_of shard-0)"
kill -9 "$victim"
log "killed shard-0 (pid $victim) after $(puts) puts"
wait $ingest_pid
rc=$?
check "ingest reports failures for the dead shard (exit $rc)" test "$rc" -ne 0
acked_ids "$WORK/ingest.jsonl" >"$WORK/acked.tsv"
n_acked="$(wc -l <"$WORK/acked.tsv")"
n_on0="$(awk -F'\t' '$3 == 0' "$WORK/acked.tsv" | wc -l)"
log "$n_acked acknowledged, $n_on0 of them on shard-0"
check "some models acknowledged by shard-0 before the kill" test "$n_on0" -ge 4
check "models kept flowing to shard-1 after the kill" test "$((n_acked - n_on0))" -ge 4
check "not every model was acknowledged" test "$n_acked" -lt "${#FILES[@]}"

log "restart shard-0"
restart_stack
missing=0
while IFS=$'\t' read -r file id _; do
  if ! cli get "$id" >/dev/null 2>&1; then
    missing=$((missing + 1))
    echo "    lost: $id ($file)"
  fi
done <"$WORK/acked.tsv"
check_eq "every acknowledged model survives kill -9" 0 "$missing"

log "re-running the ingest completes the catalogue (stored models are skipped)"
cli --json ingest "${FILES[@]}" >"$WORK/ingest2.jsonl" 2>"$WORK/ingest2.err"
stats="$(cli --json stats)"
check_eq "catalogue complete after the second run" "${#FILES[@]}" \
  "$(jq -r '.model_count // .models // empty' <<<"$stats")"
