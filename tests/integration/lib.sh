# lib.sh: helpers for Lightbone's integration tests, which run the real binaries on
# loopback the way a user does: deploy/local/stack.sh and the `lightbone` CLI.
# Source it from a test script; it sets up a private work folder and a stack on free
# ports, counts checks, prints "N passed, N failed" and stops the stack on exit.
#
# Environment (set by ctest, see CMakeLists.txt; defaults suit a manual run):
#   LIGHTBONE_SOURCE_DIR  repository root        LIGHTBONE_BIN    build/bin folder
#   LIGHTBONE_DATA        sample data            LIGHTBONE_SHARED shared folder (read only)
#   LIGHTBONE_TEST_TOOLS  folder with draw_sketch
#   LIGHTBONE_KEEP=1      keep the work folder even when every check passed
# shellcheck shell=bash disable=SC2034

set -uo pipefail

IT_NAME="$(basename "$0" .sh)"
REPO="${LIGHTBONE_SOURCE_DIR:-$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)}"
BIN="${LIGHTBONE_BIN:-$REPO/build/bin}"
TOOLS="${LIGHTBONE_TEST_TOOLS:-$BIN/tests}"
DATA="${LIGHTBONE_DATA:-$REPO/data}"
SHARED="${LIGHTBONE_SHARED:-$REPO/../shared}"
# stack.sh takes its binaries from $LIGHTBONE_BUILD/bin.
LIGHTBONE_BUILD="$(cd "$BIN/.." && pwd)"
export LIGHTBONE_BUILD
CLI="$BIN/lightbone"
STACK_SH="$REPO/deploy/local/stack.sh"
AWK_TRANSFORM="$REPO/tests/integration/transform_mesh.awk"

WORK="$(mktemp -d "${TMPDIR:-/tmp}/lightbone-$IT_NAME.XXXXXX")"
STACK_DIR="$WORK/stack"
BASE_PORT=""
SHARD_COUNT=0
PASSED=0
FAILED=0

log() { echo "[$IT_NAME $(date +%H:%M:%S)] $*"; }
pass() { PASSED=$((PASSED + 1)); echo "  ok:   $*"; }
fail() { FAILED=$((FAILED + 1)); echo "  FAIL: $*"; }
# check DESCRIPTION COMMAND...: passes when COMMAND exits 0.
check() {
  local what="$1"; shift
  if "$@"; then pass "$what"; else fail "$what"; fi
}
# check_eq DESCRIPTION EXPECTED ACTUAL
check_eq() {
  if [ "$2" = "$3" ]; then pass "$1 ($3)"; else fail "$1: expected '$2', got '$3'"; fi
}
# fatal MESSAGE: a check that makes the rest meaningless.
fatal() { fail "$*"; exit 1; }

need_file() { [ -e "$1" ] || fatal "missing $1${2:+: $2}"; }
need_data() {
  local f
  for f in "$@"; do need_file "$f" "run scripts/fetch-data.sh (or tests/run.sh)"; done
}

gateway_addr() { echo "127.0.0.1:$BASE_PORT"; }
# cli ARGS...: the CLI against this test's gateway; never reads a terminal.
cli() { "$CLI" --gateway "$(gateway_addr)" "$@" </dev/null; }
stack() { local cmd="$1"; shift; "$STACK_SH" "$cmd" --data "$STACK_DIR" "$@" </dev/null; }
pid_of() { cat "$STACK_DIR/run/$1.pid" 2>/dev/null; }
alive() { local p; p="$(pid_of "$1")" && [ -n "$p" ] && kill -0 "$p" 2>/dev/null; }

port_free() {  # port_free PORT: nothing accepts connections on it
  ! (exec 3<>"/dev/tcp/127.0.0.1/$1") 2>/dev/null
}

# start_stack N: a stack of N shards on a random free block of ports; retries on a clash.
# $STACK_UP_ARGS: further `stack.sh up` options (e.g. --skeletons).
start_stack() {
  SHARD_COUNT="$1"
  local attempt p i free out
  for attempt in 1 2 3 4 5; do
    p=$((20000 + (RANDOM * 32768 + RANDOM) % 40000))
    free=1
    for ((i = 0; i < SHARD_COUNT + 2; i++)); do port_free $((p + i)) || { free=0; break; }; done
    [ $free -eq 1 ] || continue
    # shellcheck disable=SC2086
    if out="$(stack up --shards "$SHARD_COUNT" --base-port "$p" --timeout 120 ${STACK_UP_ARGS:-} 2>&1)"; then
      BASE_PORT="$p"
      log "stack up: $SHARD_COUNT shards, gateway $(gateway_addr), data $STACK_DIR"
      return 0
    fi
    stack down --grace 5 >/dev/null 2>&1
    if grep -q -i 'already in use' <<<"$out" ||
       grep -q -i 'already in use' "$STACK_DIR"/logs/*.log 2>/dev/null; then
      log "ports $p.. taken (attempt $attempt), retrying"
      rm -rf "$STACK_DIR"
      continue
    fi
    echo "$out"
    fatal "stack.sh up failed"
  done
  fatal "no free block of ports after 5 attempts"
}

# restart_stack: `stack.sh up` on the existing folder (same shards and ports).
restart_stack() {
  local out
  out="$(stack up --timeout 120 2>&1)" || { echo "$out"; fatal "stack.sh up (restart) failed"; }
  echo "$out" | sed 's/^/    /'
}

# acked_ids INGEST_JSON: "file<TAB>id<TAB>shard" for every model the CLI's `ingest --json`
# output reports as acknowledged (stored durably).
acked_ids() {
  jq -r 'select(type == "object" and .file != null and (.status // .code // "OK") == "OK")
         | [.file, .id, (.shard | tostring)] | @tsv' "$1"
}

# jqe FILTER: jq -e on stdin, quietly (for check).
jqe() { jq -e "$@" >/dev/null; }

# The id of a search answer's hit at RANK (0-based), from `search --json` output.
hit_id() { jq -r ".results[$2].id // empty" <<<"$1"; }

# transform_off IN OUT [awk -v assignments...]: a rotated/scaled/moved OFF copy of IN.
transform_off() {
  local in="$1" out="$2"; shift 2
  awk "$@" -f "$AWK_TRANSFORM" "$in" >"$out"
}

dump_logs() {
  local f
  for f in "$STACK_DIR"/logs/*.log; do
    [ -f "$f" ] || continue
    echo "----- last lines of $f -----"
    tail -n 15 "$f"
  done
}

# skip REASON: this test cannot run here (e.g. no shared folder); ctest reports it as
# skipped (SKIP_RETURN_CODE 77), never as passed.
skip() { echo "$IT_NAME: skipped: $*"; SKIPPING=1; exit 77; }
SKIPPING=0

finish() {
  local rc=$?
  if [ -d "$STACK_DIR/run" ]; then stack down --grace 10 >/dev/null 2>&1; fi
  if [ "$SKIPPING" = 1 ] && [ $FAILED -eq 0 ]; then
    rm -rf "$WORK"
    exit 77
  fi
  [ $rc -ne 0 ] && [ $FAILED -eq 0 ] && fail "test script exited with status $rc"
  if [ $FAILED -gt 0 ]; then
    dump_logs
    echo "work folder kept: $WORK"
    touch "$WORK/.keep"
  elif [ "${LIGHTBONE_KEEP:-0}" = 1 ]; then
    echo "work folder kept: $WORK"
    touch "$WORK/.keep"
  else
    rm -rf "$WORK"
  fi
  echo "$IT_NAME: $PASSED passed, $FAILED failed"
  [ $FAILED -eq 0 ] && [ $PASSED -gt 0 ]
  exit $?
}
trap finish EXIT
trap 'exit 143' TERM
trap 'exit 130' INT
# If this script is killed outright (ctest's timeout), a watchdog stops the stack anyway.
(
  trap '' TERM INT
  while kill -0 $$ 2>/dev/null; do sleep 1; done
  [ -d "$STACK_DIR/run" ] && "$STACK_SH" down --data "$STACK_DIR" --grace 2 >/dev/null 2>&1
  [ -d "$WORK" ] && [ ! -f "$WORK/.keep" ] && rm -rf "$WORK"
) </dev/null >/dev/null 2>&1 &

need_file "$CLI" "build the project first"
command -v jq >/dev/null || fatal "jq is missing: run deploy/install-deps.sh"
