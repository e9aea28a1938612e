#!/usr/bin/env bash
# Runs a whole Lightbone cluster as processes on loopback: one descriptor service, N shards,
# the gateway, and the shape and reconstruction services. See `stack.sh --help`.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"

usage() {
  cat <<EOF
Usage: deploy/local/stack.sh up|down|status [options]

  up       start every service that is not running, then wait until all of them answer
           their gRPC health check; an existing data folder restarts on the same data
  down     stop every service: SIGTERM, then SIGKILL after the grace period
  status   each service's pid, address and state, then the cluster's stats

Options:
  --data DIR       state folder (default: $REPO/.lightbone/stack, i.e.
                   ./.lightbone/stack relative to the repository)
  --shards N       number of shards, fixed when DIR is first used (default 2)
  --base-port P    gateway on P, descriptor on P+1, shards on P+2..P+1+N, shape on P+100,
                   reconstruct on P+101 (default 50051)
  --timeout S      how long 'up' waits for the health checks (default 90)
  --grace S        how long 'down' waits after SIGTERM before SIGKILL (default 15)
  --skeletons      the gateway stores each ingested model's skeleton signature through the
                   stack's shape service (lightbone-gateway --shape), for searches re-ranked
                   by LightField + skeleton (lightbone search --skeleton-weight W); every
                   ingest then also extracts an RBF skeleton
  -h, --help       this text

Layout of DIR:
  stack.conf            shard count and base port, written by the first 'up'
  shard-<i>/            each shard's data (RocksDB)
  logs/<service>.log    each service's log (JSON lines), appended across restarts
  run/<service>.pid     pids of the running services

Binaries come from \$LIGHTBONE_BUILD/bin when LIGHTBONE_BUILD is set, else $REPO/build/bin.
Extra flags per service: \$LIGHTBONE_DESCRIPTOR_ARGS, \$LIGHTBONE_SHARD_ARGS,
\$LIGHTBONE_GATEWAY_ARGS (e.g. LIGHTBONE_GATEWAY_ARGS=--shard_timeout_ms=2000),
\$LIGHTBONE_SHAPE_ARGS, \$LIGHTBONE_RECONSTRUCT_ARGS.

Exit status: 0 on success; 'status' exits 3 when some service is down.
EOF
}

die() { echo "stack: $*" >&2; exit 1; }

CMD=""
DATA=""
SHARDS=""
BASE_PORT=""
TIMEOUT=90
GRACE=15
SKELETONS=0
while [ $# -gt 0 ]; do
  case "$1" in
    up|down|status) [ -z "$CMD" ] || die "one command at a time (got '$CMD' and '$1')"; CMD="$1" ;;
    --data) [ $# -ge 2 ] || die "--data needs a folder"; DATA="$2"; shift ;;
    --data=*) DATA="${1#*=}" ;;
    --shards) [ $# -ge 2 ] || die "--shards needs a number"; SHARDS="$2"; shift ;;
    --shards=*) SHARDS="${1#*=}" ;;
    --base-port) [ $# -ge 2 ] || die "--base-port needs a port"; BASE_PORT="$2"; shift ;;
    --base-port=*) BASE_PORT="${1#*=}" ;;
    --timeout) [ $# -ge 2 ] || die "--timeout needs seconds"; TIMEOUT="$2"; shift ;;
    --timeout=*) TIMEOUT="${1#*=}" ;;
    --grace) [ $# -ge 2 ] || die "--grace needs seconds"; GRACE="$2"; shift ;;
    --grace=*) GRACE="${1#*=}" ;;
    --skeletons) SKELETONS=1 ;;
    -h|--help|help) usage; exit 0 ;;
    *) usage >&2; die "unknown argument '$1'" ;;
  esac
  shift
done
[ -n "$CMD" ] || { usage >&2; exit 2; }

is_uint() { case "$1" in ''|*[!0-9]*) return 1 ;; *) return 0 ;; esac; }
[ -z "$SHARDS" ] || { is_uint "$SHARDS" && [ "$SHARDS" -ge 1 ] && [ "$SHARDS" -le 64 ]; } ||
  die "--shards must be a number from 1 to 64 (got '$SHARDS')"
[ -z "$BASE_PORT" ] || { is_uint "$BASE_PORT" && [ "$BASE_PORT" -ge 1024 ] && [ "$BASE_PORT" -le 65400 ]; } ||
  die "--base-port must be a number from 1024 to 65400 (got '$BASE_PORT')"
is_uint "$TIMEOUT" || die "--timeout must be whole seconds (got '$TIMEOUT')"
is_uint "$GRACE" || die "--grace must be whole seconds (got '$GRACE')"

DATA="${DATA:-$REPO/.lightbone/stack}"
mkdir -p "$DATA"
DATA="$(cd "$DATA" && pwd)"
DATA_FLAG=""
[ "$DATA" = "$REPO/.lightbone/stack" ] || DATA_FLAG=" --data $DATA"
CONF="$DATA/stack.conf"
BIN="${LIGHTBONE_BUILD:+$LIGHTBONE_BUILD/bin}"
BIN="${BIN:-$REPO/build/bin}"
CLI="$BIN/lightbone"

# --- configuration: the shard count is fixed once a folder holds data ----------------------
conf_get() { [ -f "$CONF" ] || return 0; sed -n "s/^$1=//p" "$CONF" | tail -n 1; }
CONF_SHARDS="$(conf_get shards)"
CONF_PORT="$(conf_get base_port)"
if [ -n "$CONF_SHARDS" ]; then
  if [ -n "$SHARDS" ] && [ "$SHARDS" != "$CONF_SHARDS" ]; then
    die "$DATA holds a stack of $CONF_SHARDS shards; refusing --shards $SHARDS: models are placed
by a hash of their id over the shard count, so re-sharding would misroute every model.
Use --shards $CONF_SHARDS (or leave it out), or a new --data folder."
  fi
  SHARDS="$CONF_SHARDS"
fi
SHARDS="${SHARDS:-2}"
BASE_PORT="${BASE_PORT:-${CONF_PORT:-50051}}"

GATEWAY_PORT=$BASE_PORT
DESCRIPTOR_PORT=$((BASE_PORT + 1))
SERVICES=(descriptor)
for ((i = 0; i < SHARDS; i++)); do SERVICES+=("shard-$i"); done
SERVICES+=(gateway)

port_of() {
  case "$1" in
    gateway) echo "$GATEWAY_PORT" ;;
    descriptor) echo "$DESCRIPTOR_PORT" ;;
    shard-*) echo $((BASE_PORT + 2 + ${1#shard-})) ;;
    shape) echo $((BASE_PORT + 100)) ;;
    reconstruct) echo $((BASE_PORT + 101)) ;;
  esac
}
addr_of() { echo "127.0.0.1:$(port_of "$1")"; }
binary_of() {
  case "$1" in
    gateway) echo "$BIN/lightbone-gateway" ;;
    descriptor) echo "$BIN/lightbone-descriptor" ;;
    shard-*) echo "$BIN/lightbone-shard" ;;
    shape) echo "$BIN/lightbone-shape" ;;
    reconstruct) echo "$BIN/lightbone-reconstruct" ;;
  esac
}
# The shape and reconstruction services stand beside the retrieval stack (no dependencies).
SERVICES+=(shape reconstruct)

shard_addrs() {
  local out="" i
  for ((i = 0; i < SHARDS; i++)); do out+="${out:+,}$(addr_of "shard-$i")"; done
  echo "$out"
}

pidfile() { echo "$DATA/run/$1.pid"; }
logfile() { echo "$DATA/logs/$1.log"; }

# Prints the pid of a running service, or fails. Guards against a recycled pid by checking
# that the process runs the service's binary.
running_pid() {
  local f pid exe
  f="$(pidfile "$1")"
  [ -f "$f" ] || return 1
  pid="$(cat "$f" 2>/dev/null)"
  is_uint "$pid" || return 1
  kill -0 "$pid" 2>/dev/null || return 1
  exe="$(readlink "/proc/$pid/exe" 2>/dev/null || true)"
  case "$exe" in
    */"$(basename "$(binary_of "$1")")"*) ;;
    */setsid) ;;  # an instant after start, before setsid has exec'd the service
    *) return 1 ;;
  esac
  echo "$pid"
}

healthy() {  # healthy SERVICE: one quick health check
  timeout 10 "$CLI" health "$(addr_of "$1")" >/dev/null 2>&1
}

log_tail() {
  local f
  f="$(logfile "$1")"
  echo "----- last lines of $f -----" >&2
  tail -n 25 "$f" >&2 2>/dev/null || echo "(no log)" >&2
  echo "-----" >&2
}

start_service() {
  local svc="$1" bin args=()
  bin="$(binary_of "$svc")"
  case "$svc" in
    descriptor)
      # shellcheck disable=SC2206  # extra flags are words on purpose
      args=(--addr "$(addr_of descriptor)" ${LIGHTBONE_DESCRIPTOR_ARGS:-}) ;;
    shard-*)
      mkdir -p "$DATA/$svc"
      # shellcheck disable=SC2206
      args=(--addr "$(addr_of "$svc")" --data_dir "$DATA/$svc" ${LIGHTBONE_SHARD_ARGS:-}) ;;
    gateway)
      # shellcheck disable=SC2206
      args=(--addr "$(addr_of gateway)" --descriptor "$(addr_of descriptor)"
            --shards "$(shard_addrs)")
      [ "$SKELETONS" = 1 ] && args+=(--shape "$(addr_of shape)")
      # shellcheck disable=SC2206
      args+=(${LIGHTBONE_GATEWAY_ARGS:-}) ;;
    shape)
      # shellcheck disable=SC2206
      args=(--addr "$(addr_of shape)" ${LIGHTBONE_SHAPE_ARGS:-}) ;;
    reconstruct)
      # shellcheck disable=SC2206
      args=(--addr "$(addr_of reconstruct)" ${LIGHTBONE_RECONSTRUCT_ARGS:-}) ;;
  esac
  # setsid: the service outlives this script and ignores the terminal's Ctrl-C.
  # fd 9 (the lock) is closed so that the services do not hold it.
  setsid "$bin" "${args[@]}" </dev/null >>"$(logfile "$svc")" 2>&1 9>&- &
  echo $! >"$(pidfile "$svc")"
}

cmd_up() {
  local svc missing=() started=() pid
  for svc in "${SERVICES[@]}"; do
    [ -x "$(binary_of "$svc")" ] || missing+=("$(binary_of "$svc")")
  done
  [ -x "$CLI" ] || missing+=("$CLI")
  [ ${#missing[@]} -eq 0 ] || die "missing binaries: ${missing[*]}
build them first: cmake -S $REPO -B ${LIGHTBONE_BUILD:-$REPO/build} && cmake --build ${LIGHTBONE_BUILD:-$REPO/build} -j2"

  if [ -n "$CONF_PORT" ] && [ "$CONF_PORT" != "$BASE_PORT" ]; then
    for svc in "${SERVICES[@]}"; do
      running_pid "$svc" >/dev/null &&
        die "the stack in $DATA runs on base port $CONF_PORT; stop it (down) before moving it to $BASE_PORT"
    done
  fi

  # A port some other program listens on would make that service exit at start: say so first.
  local busy=()
  for svc in "${SERVICES[@]}"; do
    running_pid "$svc" >/dev/null && continue
    if (exec 3<>"/dev/tcp/127.0.0.1/$(port_of "$svc")") 2>/dev/null; then
      busy+=("$svc:$(port_of "$svc")")
    fi
  done
  [ ${#busy[@]} -eq 0 ] || die "port already in use by another program: ${busy[*]}
(choose another --base-port; this stack uses $BASE_PORT..$((BASE_PORT + 1 + SHARDS)), $((BASE_PORT + 100)) and $((BASE_PORT + 101)))"

  if [ ! -f "$CONF" ]; then
    printf '# Lightbone local stack. The shard count must not change once models are stored.\nshards=%s\nbase_port=%s\n' \
      "$SHARDS" "$BASE_PORT" >"$CONF"
  elif [ "$CONF_PORT" != "$BASE_PORT" ]; then
    sed -i "s/^base_port=.*/base_port=$BASE_PORT/" "$CONF"
  fi

  for svc in "${SERVICES[@]}"; do
    if pid="$(running_pid "$svc")"; then
      continue
    fi
    start_service "$svc"
    started+=("$svc")
  done

  # Wait for every service's health check; a service that exits fails at once.
  local deadline=$((SECONDS + TIMEOUT)) pending=("${SERVICES[@]}") still
  while [ ${#pending[@]} -gt 0 ]; do
    still=()
    for svc in "${pending[@]}"; do
      if ! running_pid "$svc" >/dev/null; then
        echo "stack: $svc exited during start-up (address $(addr_of "$svc"))" >&2
        log_tail "$svc"
        echo "stack: the other services are left running; stop them with: $REPO/deploy/local/stack.sh down$DATA_FLAG" >&2
        exit 1
      fi
      healthy "$svc" || still+=("$svc")
    done
    pending=("${still[@]+"${still[@]}"}")
    [ ${#pending[@]} -eq 0 ] && break
    if [ $SECONDS -ge $deadline ]; then
      for svc in "${pending[@]}"; do
        echo "stack: $svc (pid $(running_pid "$svc" || echo '?'), $(addr_of "$svc")) is not SERVING after ${TIMEOUT} s" >&2
        log_tail "$svc"
      done
      echo "stack: services are left running; stop them with: $REPO/deploy/local/stack.sh down$DATA_FLAG" >&2
      exit 1
    fi
    sleep 0.3
  done

  # The gateway itself must reach every shard and the descriptor (after a restart its
  # channels may still be in reconnect backoff): `lightbone stats` exits 0 only then.
  while ! timeout 15 "$CLI" --gateway "$(addr_of gateway)" stats >/dev/null 2>&1; do
    if [ $SECONDS -ge $deadline ]; then
      echo "stack: every service is SERVING, but the gateway does not reach all of them after ${TIMEOUT} s:" >&2
      timeout 15 "$CLI" --gateway "$(addr_of gateway)" stats >&2 || true
      exit 1
    fi
    sleep 0.3
  done

  if [ ${#started[@]} -eq 0 ]; then
    echo "stack: already running ($SHARDS shards, data $DATA); gateway $(addr_of gateway)"
  else
    echo "stack: up ($SHARDS shards, data $DATA); started: ${started[*]}"
    echo "  gateway     $(addr_of gateway)   e.g. $CLI --gateway $(addr_of gateway) stats"
    echo "  descriptor  $(addr_of descriptor)"
    echo "  shards      $(shard_addrs)"
    echo "  shape       $(addr_of shape)   reconstruct $(addr_of reconstruct)"
    echo "  logs        $DATA/logs/   stop with: $REPO/deploy/local/stack.sh down$DATA_FLAG"
  fi
}

cmd_down() {
  local svc pid stopping=() i
  # Reconstruct and shape, then the gateway (no new requests), then the shards, then the
  # descriptor.
  for ((i = ${#SERVICES[@]} - 1; i >= 0; i--)); do
    svc="${SERVICES[$i]}"
    if pid="$(running_pid "$svc")"; then
      kill -TERM "$pid" 2>/dev/null || true
      stopping+=("$svc:$pid")
    else
      rm -f "$(pidfile "$svc")"
    fi
  done
  if [ ${#stopping[@]} -eq 0 ]; then
    echo "stack: not running (data $DATA)"
    return 0
  fi
  local ticks=$((GRACE * 5)) entry left
  while :; do
    left=()
    for entry in "${stopping[@]}"; do
      kill -0 "${entry#*:}" 2>/dev/null && left+=("$entry")
    done
    [ ${#left[@]} -eq 0 ] && break
    ticks=$((ticks - 1))
    if [ $ticks -lt 0 ]; then
      for entry in "${left[@]}"; do
        echo "stack: ${entry%%:*} (pid ${entry#*:}) still running after ${GRACE} s: SIGKILL" >&2
        kill -KILL "${entry#*:}" 2>/dev/null || true
      done
      sleep 0.2
      break
    fi
    sleep 0.2
  done
  for entry in "${stopping[@]}"; do rm -f "$(pidfile "${entry%%:*}")"; done
  echo "stack: stopped ${#stopping[@]} services (data kept in $DATA)"
}

cmd_status() {
  local svc pid state down=0
  if [ ! -f "$CONF" ]; then
    echo "stack: no stack in $DATA (start one with: deploy/local/stack.sh up$DATA_FLAG)"
    return 3
  fi
  printf '%-12s %-8s %-17s %s\n' SERVICE PID ADDRESS STATE
  for svc in "${SERVICES[@]}"; do
    if pid="$(running_pid "$svc")"; then
      if healthy "$svc"; then state=up; else state="running, not serving"; down=1; fi
    else
      pid="-"; state=down; down=1
    fi
    printf '%-12s %-8s %-17s %s\n' "$svc" "$pid" "$(addr_of "$svc")" "$state"
  done
  echo "data: $DATA ($SHARDS shards)"
  if running_pid gateway >/dev/null && [ -x "$CLI" ]; then
    echo
    timeout 20 "$CLI" --gateway "$(addr_of gateway)" stats || true
  fi
  [ $down -eq 0 ] || return 3
}

mkdir -p "$DATA/run" "$DATA/logs"
# One stack command at a time per folder.
exec 9>"$DATA/run/lock"
flock -w 120 9 || die "another stack.sh is working on $DATA"
case "$CMD" in
  up) cmd_up ;;
  down) cmd_down ;;
  status) cmd_status ;;
esac
