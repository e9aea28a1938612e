#!/usr/bin/env bash
# Lightbone in one command: installs the Debian packages, builds (unless already built),
# fetches the sample data, starts a 2-shard stack on loopback, ingests the Scopia
# furniture catalogue (~400 models) and runs a few searches. Safe to re-run: a running
# stack is reused and models already stored are skipped.
#   deploy/local/demo.sh [--data DIR] [--base-port P]     (options go to stack.sh)
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
BUILD="${LIGHTBONE_BUILD:-$REPO/build}"
DATA="${LIGHTBONE_DATA:-$REPO/data}"
STACK_ARGS=("$@")
for a in "$@"; do
  case "$a" in -h|--help) sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;; esac
done

step() { echo; echo "==> $*"; }

step "dependencies (deploy/install-deps.sh)"
bash "$REPO/deploy/install-deps.sh"

step "build ($BUILD)"
TARGETS=(lightbone lightbone-descriptor lightbone-shard lightbone-gateway lightbone-shape
         lightbone-reconstruct)
built=1
for t in "${TARGETS[@]}"; do [ -x "$BUILD/bin/$t" ] || built=""; done
if [ -n "$built" ]; then
  echo "already built (rebuild with: cmake --build $BUILD -j2)"
else
  export CCACHE_BASEDIR="$REPO"
  cmake -S "$REPO" -B "$BUILD" -DCMAKE_BUILD_TYPE=RelWithDebInfo >/dev/null
  cmake --build "$BUILD" -j2 --target "${TARGETS[@]}"
fi
export LIGHTBONE_BUILD="$BUILD"
CLI="$BUILD/bin/lightbone"

step "sample data ($DATA)"
bash "$REPO/scripts/fetch-data.sh" "$DATA"
CATALOGUE="$DATA/furniture/Scopia"
echo "$(find "$CATALOGUE" -name '*.obj' | wc -l) furniture models in $CATALOGUE"

step "stack (deploy/local/stack.sh up ${STACK_ARGS[*]})"
up_out="$("$REPO/deploy/local/stack.sh" up "${STACK_ARGS[@]}")"
echo "$up_out"
GATEWAY="$(sed -n 's/.*gateway *\(127\.0\.0\.1:[0-9]*\).*/\1/p' <<<"$up_out" | head -n 1)"
GATEWAY="${GATEWAY:-127.0.0.1:50051}"
lb() { "$CLI" --gateway "$GATEWAY" "$@"; }

step "ingest the catalogue (models already stored are skipped)"
# --json gives one line per file (the progress bar still goes to the terminal); a model
# that is already stored comes back as ALREADY_EXISTS, which is fine on a re-run.
INGEST_LOG="$(mktemp "${TMPDIR:-/tmp}/lightbone-demo-ingest.XXXXXX.jsonl")"
lb --json ingest -j 2 "$CATALOGUE" >"$INGEST_LOG" || true
new="$(jq -s '[.[] | select(.file and .status == "OK")] | length' "$INGEST_LOG")"
old="$(jq -s '[.[] | select(.file and .status == "ALREADY_EXISTS")] | length' "$INGEST_LOG")"
bad="$(jq -s '[.[] | select(.file and .status != "OK" and .status != "ALREADY_EXISTS")] | length' "$INGEST_LOG")"
echo "ingest: $new new, $old already stored, $bad refused"
jq -r 'select(.file and .status != "OK" and .status != "ALREADY_EXISTS") | "  \(.file): \(.status): \(.error)"' \
  "$INGEST_LOG" | cut -c1-220
rm -f "$INGEST_LOG"
[ $((new + old)) -gt 0 ] || { echo "demo: nothing could be ingested" >&2; exit 1; }

step "stats"
lb stats

CHAIR="$CATALOGUE/scopia/chair/chair.obj"
step "search: models that look like $(basename "$CHAIR")"
lb search "$CHAIR" -k 8

# A copy of the chair turned 90 degrees about x and shrunk: the LightField descriptor is
# insensitive to rotation and scale, so the original chair should still rank first.
TURNED="$(mktemp "${TMPDIR:-/tmp}/lightbone-demo-chair.XXXXXX.off")"
trap 'rm -f "$TURNED"' EXIT
awk -v ax=90 -v ay=0 -v az=35 -v s=0.3 -f "$REPO/tests/integration/transform_mesh.awk" "$CHAIR" >"$TURNED"
step "search: the same chair, rotated and scaled (written to $TURNED)"
lb search "$TURNED" -k 5

# A drawing as the query: a side view of a chair, drawn by the test helper when built.
if [ -x "$BUILD/bin/tests/draw_sketch" ]; then
  SKETCH="$(mktemp "${TMPDIR:-/tmp}/lightbone-demo-sketch.XXXXXX.png")"
  trap 'rm -f "$TURNED" "$SKETCH"' EXIT
  "$BUILD/bin/tests/draw_sketch" "$SKETCH" chair 256
  step "search by sketch: a chair drawn from the side ($SKETCH)"
  lb search --sketch "$SKETCH" -k 5
fi

# The shape service: the skeleton of CGAL's elephant by the Domain Connected Graph, with
# its quality measures; the files (JSON, Maya ASCII, OBJ, PNG) go to a temporary folder.
OUT="$(mktemp -d "${TMPDIR:-/tmp}/lightbone-demo-out.XXXXXX")"
ELEPHANT="$DATA/cgal/meshes/elephant.off"
if [ -f "$ELEPHANT" ]; then
  step "skeleton of $(basename "$ELEPHANT") (lightbone-shape, Domain Connected Graph) -> $OUT"
  lb skeleton "$ELEPHANT" --method dcg --out "$OUT"
  step "curvature of $(basename "$ELEPHANT")"
  lb curvature "$ELEPHANT" --out "$OUT/elephant.curvature.tsv"
fi

# The reconstruction service: the shared synthetic range scans of an armadillo (12 scans,
# poses unknown) merged into one closed mesh, simplified, and found in the catalogue.
SCANS="$REPO/../shared/data/scans/armadillo"
if [ -f "$SCANS/scans.json" ]; then
  step "reconstruct 12 range scans ($SCANS) -> $OUT/armadillo.ply (lightbone-reconstruct)"
  lb reconstruct "$SCANS" --out "$OUT/armadillo.ply"
  step "simplify it to 5,000 faces; search with it (CGAL's armadillo model is in the catalogue)"
  lb simplify "$OUT/armadillo.ply" --faces 5000 --out "$OUT/armadillo-5k.ply"
  if [ -f "$DATA/cgal/meshes/armadillo.off" ]; then
    lb ingest "$DATA/cgal/meshes/armadillo.off" --id cgal/armadillo >/dev/null 2>&1 || true
  fi
  lb search "$OUT/armadillo-5k.ply" -k 3
  step "ingest the reconstruction like any other model"
  lb ingest "$OUT/armadillo-5k.ply" --id demo/armadillo-reconstructed --overwrite
  step "progressive mesh of the simplified scan: encode, then decode a coarse level"
  lb progressive encode "$OUT/armadillo-5k.ply" --out "$OUT/armadillo.lbpm"
  lb progressive decode "$OUT/armadillo.lbpm" --vertices 500 --out "$OUT/armadillo-500v.ply"
fi

cat <<EOF

==> done. The stack keeps running.
  more queries:   $CLI --gateway $GATEWAY search path/to/model.obj -k 10
                  $CLI --gateway $GATEWAY search --sketch drawing.png -k 10
                  $CLI --gateway $GATEWAY search --id <model id>
                  $CLI --gateway $GATEWAY eval --labels $REPO/../shared/data/furniture-dev.tsv --root $DATA/furniture
  shape:          $CLI --gateway $GATEWAY skeleton MESH --method rbf|dcg --out DIR
                  $CLI --gateway $GATEWAY implicit MESH --out DIR
  reconstruction: $CLI --gateway $GATEWAY reconstruct SCAN_DIR --out mesh.ply
  demo outputs:   $OUT
  status:         $REPO/deploy/local/stack.sh status ${STACK_ARGS[*]}
  stop:           $REPO/deploy/local/stack.sh down ${STACK_ARGS[*]}
EOF
