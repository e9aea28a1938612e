#!/usr/bin/env bash
# Static checks of deploy/ that need no Docker engine nor cluster:
#  - shellcheck on every script of deploy/, scripts/, tests/run.sh, .ci/run and these tests;
#  - docker-compose.yml and deploy/k8s/*.yaml parse, and agree with each other and with the
#    binaries: the gateway's --shards list matches the shard services / StatefulSet
#    replicas, every container has gRPC readiness and liveness probes (k8s) or a
#    `lightbone health` check (compose) on its own port, every command is a built binary;
#  - the Dockerfile's runtime packages cover every shared library the built binaries load
#    (ldd -> dpkg -S -> must be in the apt dependency closure of the runtime list);
#  - the image's CMake configuration (tests and benchmarks off) configures and has every binary.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
PY=/usr/bin/python3

log "shellcheck"
command -v shellcheck >/dev/null || fatal "shellcheck is missing: run deploy/install-deps.sh"
scripts=("$REPO/deploy/install-deps.sh" "$REPO/deploy/local/stack.sh" "$REPO/scripts/fetch-data.sh"
         "$REPO/tests/run.sh" "$REPO/.ci/run" "$REPO/tests/integration/"*.sh)
[ -f "$REPO/deploy/local/demo.sh" ] && scripts+=("$REPO/deploy/local/demo.sh")
for s in "${scripts[@]}"; do
  check "shellcheck $(basename "$s")" shellcheck -x -P SCRIPTDIR -S warning "$s"
done

log "compose and k8s manifests"
"$PY" -c 'import yaml' 2>/dev/null || fatal "python3-yaml is missing: run deploy/install-deps.sh"
"$PY" - "$REPO/deploy" "$BIN" >"$WORK/manifests.out" 2>&1 <<'PYEOF'
import glob, os, re, sys, yaml
deploy, bindir = sys.argv[1], sys.argv[2]
problems = []
def need(cond, what):
    print(("ok      " if cond else "PROBLEM ") + what)
    if not cond: problems.append(what)
def flag(cmd, name):
    for a in cmd:
        if a.startswith("--" + name + "="): return a.split("=", 1)[1]
    return None
def binary_ok(cmd, where):
    need(os.access(os.path.join(bindir, cmd[0]), os.X_OK), f"{where}: command {cmd[0]} is a built binary")

compose = yaml.safe_load(open(os.path.join(deploy, "docker-compose.yml")))
svcs = compose["services"]
shard_svcs = sorted(s for s in svcs if s.startswith("shard-"))
gw = svcs["gateway"]["command"]
binary_ok(gw, "compose gateway")
need(flag(gw, "shards") == ",".join(f"{s}:50053" for s in shard_svcs),
     f"compose gateway --shards {flag(gw, 'shards')} lists the shard services {shard_svcs} in order")
need(flag(gw, "descriptor") == "descriptor:50052", "compose gateway --descriptor is descriptor:50052")
need("50051:50051" in [str(p) for p in svcs["gateway"].get("ports", [])], "compose publishes the gateway on 50051")
for name, s in svcs.items():
    cmd = s["command"]; binary_ok(cmd, f"compose {name}")
    port = flag(cmd, "addr").rsplit(":", 1)[1]
    hc = s.get("healthcheck", {}).get("test", [])
    need(hc[1:3] == ["lightbone", "health"] and hc[3].endswith(":" + port),
         f"compose {name} health check probes its own port {port}")
for s in shard_svcs:
    vols = svcs[s].get("volumes", [])
    need(any(v.split(":")[0] == s and v.split(":")[1] == flag(svcs[s]["command"], "data_dir") for v in vols)
         and s in (compose.get("volumes") or {}), f"compose {s} keeps --data_dir on its named volume")

docs = []
for f in sorted(glob.glob(os.path.join(deploy, "k8s", "*.yaml"))):
    if f.endswith("kustomization.yaml"):
        k = yaml.safe_load(open(f))
        for r in k["resources"]: need(os.path.exists(os.path.join(deploy, "k8s", r)), f"kustomization resource {r} exists")
        continue
    docs += [d for d in yaml.safe_load_all(open(f)) if d]
by = {(d["kind"], d["metadata"]["name"]): d for d in docs}
sts = by[("StatefulSet", "lightbone-shard")]
headless = by[("Service", "lightbone-shard")]
need(headless["spec"].get("clusterIP") == "None" and sts["spec"]["serviceName"] == "lightbone-shard",
     "shards have a headless Service named by the StatefulSet")
need(bool(sts["spec"].get("volumeClaimTemplates")), "StatefulSet has volumeClaimTemplates")
gwd = by[("Deployment", "lightbone-gateway")]
gcmd = gwd["spec"]["template"]["spec"]["containers"][0]["command"]
n = sts["spec"]["replicas"]
want = ",".join(f"lightbone-shard-{i}.lightbone-shard:50053" for i in range(n))
need(flag(gcmd, "shards") == want, f"k8s gateway --shards names the {n} StatefulSet pods in order")
need(flag(gcmd, "descriptor") == "lightbone-descriptor:50052", "k8s gateway --descriptor is the descriptor Service")
for d in docs:
    if d["kind"] not in ("Deployment", "StatefulSet"): continue
    name = d["metadata"]["name"]
    sel = d["spec"]["selector"]["matchLabels"]
    need(all(d["spec"]["template"]["metadata"]["labels"].get(k) == v for k, v in sel.items()),
         f"{name}: selector matches the pod labels")
    svc = by.get(("Service", name))
    need(svc is not None and svc["spec"]["selector"] == sel, f"{name}: a Service selects its pods")
    for c in d["spec"]["template"]["spec"]["containers"]:
        binary_ok(c["command"], f"k8s {name}")
        port = int(flag(c["command"], "addr").rsplit(":", 1)[1])
        need(port in [p["containerPort"] for p in c["ports"]], f"{name}: --addr port {port} is a containerPort")
        need(svc is not None and svc["spec"]["ports"][0]["port"] == port, f"{name}: Service port is {port}")
        for probe in ("readinessProbe", "livenessProbe"):
            need(c.get(probe, {}).get("grpc", {}).get("port") == port, f"{name}: {probe} is a gRPC probe on {port}")
        mounts = {m["name"] for m in c.get("volumeMounts", [])}
        vols = {v["name"] for v in d["spec"]["template"]["spec"].get("volumes", [])} | \
               {t["metadata"]["name"] for t in d["spec"].get("volumeClaimTemplates", [])}
        need(mounts <= vols, f"{name}: every volumeMount has a volume")
sys.exit(1 if problems else 0)
PYEOF
rc=$?
sed 's/^/    /' "$WORK/manifests.out"
check_eq "manifests agree (see lines above)" 0 "$rc"

log "Dockerfile runtime packages cover the binaries' shared libraries"
command -v apt-cache >/dev/null && command -v dpkg >/dev/null || fatal "needs dpkg and apt-cache (Debian)"
# The runtime stage's apt-get install list: the lines after --no-install-recommends up to "&& ...".
runtime_pkgs="$(awk '/^FROM .* AS runtime/ { rt = 1 }
  grab && $1 == "&&" { grab = 0 }
  grab { for (i = 1; i <= NF; i++) if ($i ~ /^lib/) print $i }
  rt && /--no-install-recommends/ { grab = 1 }' "$REPO/deploy/Dockerfile" | sort -u)"
check "runtime package list found" test -n "$runtime_pkgs"
# shellcheck disable=SC2086  # a list of package names
closure="$(apt-cache depends --recurse --no-recommends --no-suggests --no-conflicts --no-breaks \
             --no-replaces --no-enhances $runtime_pkgs 2>/dev/null | grep -v '^ ' | sed 's/:.*//' | sort -u)"
check "apt-cache resolves the runtime packages" test "$(wc -l <<<"$closure")" -gt 20
# What the image ships: build/bin/lightbone* of a build with tests and benchmarks off, so
# every binary here except the benchmarks (lightbone-bench-*, built only with tests on).
bins=()
for b in "$BIN"/lightbone*; do
  case "$(basename "$b")" in lightbone-bench-*) ;; *) [ -x "$b" ] && bins+=("$b") ;; esac
done
check "binaries to inspect: ${#bins[@]}" test -x "${bins[0]}"
# One dpkg -S for every library under each name it may be registered as (merged /usr).
libs="$(ldd "${bins[@]}" 2>/dev/null | awk '/=> \// { print $3 }' | sort -u)"
names="$(for lib in $libs; do
  real="$(readlink -f "$lib")"
  printf '%s %s\n' "$lib" "$lib" "$lib" "/usr$lib" "$lib" "$real" "$lib" "/usr$real"
done | sed 's#^\(/[^ ]*\) /usr/usr/#\1 /usr/#')"
# shellcheck disable=SC2046  # one argument per candidate path
owners="$(dpkg -S $(awk '{ print $2 }' <<<"$names" | sort -u) 2>/dev/null | sed 's/:[a-z0-9]*: /: /')"
uncovered=""
for lib in $libs; do
  pkg="$(awk -v l="$lib" '$1 == l { print $2 }' <<<"$names" | while read -r cand; do
           awk -v c="$cand" -F': ' '$2 == c { print $1; exit }' <<<"$owners"; done | head -n 1)"
  if [ -z "$pkg" ]; then uncovered+=" $lib(no package)"; continue; fi
  grep -qx "$pkg" <<<"$closure" || uncovered+=" $lib($pkg)"
done
check "libraries inspected: $(wc -w <<<"$libs")" test -n "$libs"
check_eq "libraries not covered by the runtime image" "" "$uncovered"

log "the image's build configuration (tests and benchmarks off) configures and has every binary"
if cmake -S "$REPO" -B "$WORK/image-build" -DCMAKE_BUILD_TYPE=Release \
     -DLIGHTBONE_BUILD_TESTS=OFF -DLIGHTBONE_BUILD_BENCHMARKS=OFF >"$WORK/image-configure.log" 2>&1; then
  pass "configure with LIGHTBONE_BUILD_TESTS=OFF"
  targets="$(cmake --build "$WORK/image-build" --target help 2>/dev/null)"
  for t in lightbone lightbone-descriptor lightbone-shard lightbone-gateway lightbone-shape \
           lightbone-reconstruct; do
    check "image build has target $t" grep -qx "\.\.\. $t" <<<"$targets"
  done
else
  tail -n 20 "$WORK/image-configure.log"
  fail "configure with LIGHTBONE_BUILD_TESTS=OFF"
fi
