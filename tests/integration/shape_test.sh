#!/usr/bin/env bash
# lightbone-shape through the CLI on loopback, as a user would use it: the real
# lightbone-shape binary on a free port and `lightbone --shape ADDR ...` commands:
# implicit surfaces (dense and partition of unity; level-set mesh and cross-section PNGs
# written), skeletons by both methods (json, .ma, .obj, .png and quality measures),
# curvature, silhouette and prongs, and bad input refused with INVALID_ARGUMENT.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

M="$DATA/cgal/meshes"
need_data "$M/pig.off" "$M/hand.off" "$M/bull.off" "$M/sphere.off"
need_file "$BIN/lightbone-shape" "build lightbone-shape"
command -v jq >/dev/null || fatal "jq is needed"

SHAPE_PID=""
stop_shape() {
  if [ -n "$SHAPE_PID" ]; then
    kill "$SHAPE_PID" 2>/dev/null
    wait "$SHAPE_PID" 2>/dev/null
    SHAPE_PID=""
  fi
}
trap 'rc=$?; stop_shape; (exit $rc); finish' EXIT

SHAPE_PORT=""
for attempt in 1 2 3 4 5; do
  p=$((20000 + (RANDOM * 32768 + RANDOM) % 40000))
  port_free "$p" || continue
  # --threads=1: one call at a time must still be served (a poller thread beside it).
  "$BIN/lightbone-shape" --addr "127.0.0.1:$p" --threads=1 >"$WORK/shape.log" 2>&1 &
  SHAPE_PID=$!
  for _ in $(seq 1 100); do
    if ! port_free "$p"; then SHAPE_PORT="$p"; break; fi
    kill -0 "$SHAPE_PID" 2>/dev/null || break
    sleep 0.1
  done
  [ -n "$SHAPE_PORT" ] && break
  stop_shape
done
[ -n "$SHAPE_PORT" ] || { tail "$WORK/shape.log"; fatal "lightbone-shape did not start"; }
log "lightbone-shape on 127.0.0.1:$SHAPE_PORT"
scli() { "$CLI" --shape "127.0.0.1:$SHAPE_PORT" "$@" </dev/null; }
is_png() { [ "$(head -c 4 "$1" | od -An -tx1 | tr -d ' \n')" = "89504e47" ]; }

# ---- implicit ----
log "implicit"
out="$(scli --json implicit "$M/pig.off" --out "$WORK/imp" --levels 0,1 --grid 64 --size 128)"
check "pig: dense fit of 2 x vertices constraints" \
  jqe '.stats.solver == "dense" and .stats.constraints > 900 and .stats.max_abs_surface_value < 0.1' <<<"$out"
check "pig: the zero level set is a closed manifold" jqe '.level_sets[0].closed_manifold' <<<"$out"
check "pig: the inner level set (f = 1) is smaller" \
  jqe '.level_sets[1].faces < .level_sets[0].faces' <<<"$out"
check "level-set OFF written" bash -c "head -c 3 \"$WORK/imp/pig.level_0.off\" | grep -q OFF"
for a in x y z; do
  check "cross-section $a is a PNG" is_png "$WORK/imp/pig.section_$a.png"
done
out="$(scli --json implicit "$M/bull.off" --solver pu)"
check "bull: partition of unity" \
  jqe '.stats.solver == "pu" and .stats.blocks > 10 and .stats.rms_surface_value < 0.05' <<<"$out"
text="$(scli implicit "$M/hand.off" --basis tps 2>/dev/null)"
check "plain-text stats name the solver and constraints" grep -q "dense solver, 2394 constraints" <<<"$text"
err="$(scli implicit "$M/pig.off" --basis cubic 2>&1)"; rc=$?
check "an unknown basis is refused (exit $rc)" bash -c "[ $rc -eq 1 ] && grep -q -- '--basis' <<<\"$err\""
printf 'OFF\n3 1 0\n0 0 0\n1 0 0\n' >"$WORK/broken.off"
err="$(scli implicit "$WORK/broken.off" 2>&1)"; rc=$?
check "a broken mesh is INVALID_ARGUMENT (exit $rc)" bash -c "[ $rc -eq 1 ] && grep -q INVALID_ARGUMENT <<<\"$err\""
err="$(scli implicit "$M/pig.off" --lambda -1 2>&1)"
check "a negative lambda is INVALID_ARGUMENT naming lambda" bash -c "grep -q INVALID_ARGUMENT <<<\"$err\" && grep -q lambda <<<\"$err\""

# ---- skeleton ----
log "skeleton"
for method in rbf dcg; do
  out="$(scli --json skeleton "$M/hand.off" --method "$method" --out "$WORK/sk")"; rc=$?
  check "hand $method skeleton (exit $rc)" jqe ".method == \"$method\" and .nodes > 2" <<<"$out"
  check "hand $method: quality measures in range" \
    jqe '.quality.inside_fraction > 0.5 and .quality.inside_fraction <= 1 and .quality.appendix_b_median >= 0 and .quality.genus == 0' <<<"$out"
  check "hand $method: JSON written with nodes and edges" \
    jqe '(.nodes | length) > 2 and (.edges | length) > 1' <"$WORK/sk/hand.$method.json"
  check "hand $method: Maya ASCII joints" grep -q "createNode joint" "$WORK/sk/hand.$method.ma"
  check "hand $method: OBJ polylines" grep -q "^l " "$WORK/sk/hand.$method.obj"
  check "hand $method: PNG" is_png "$WORK/sk/hand.$method.png"
done
: >"$WORK/a_file"
err="$(scli skeleton "$M/hand.off" --method dcg --out "$WORK/a_file/sk" 2>&1)"; rc=$?
check "an --out folder under a file is refused (exit $rc)" \
  bash -c "[ $rc -eq 1 ] && grep -q 'cannot create' <<<\"$err\""
check "it was refused before any call (the service logged only the two skeletons above)" \
  bash -c "[ \$(grep -c ExtractSkeleton \"$WORK/shape.log\") -eq 2 ]"
err="$(scli skeleton "$M/hand.off" --method mcf 2>&1)"; rc=$?
check "an unknown method is refused (exit $rc)" bash -c "[ $rc -eq 1 ] && grep -q -- '--method' <<<\"$err\""

# ---- curvature, silhouette, prongs ----
log "features"
out="$(scli --json curvature "$M/sphere.off" --out "$WORK/sphere.tsv")"
check_eq "curvature TSV: a header and one row per vertex" 163 "$(wc -l <"$WORK/sphere.tsv")"
check "sphere: positive mean Gaussian curvature" jqe '.mean_gaussian_curvature > 0' <<<"$out"
out="$(scli --json silhouette "$M/pig.off" --view 0,0,-1 --out "$WORK/pig_sil.png")"
check "silhouette edges found" jqe '.silhouette_edges > 20' <<<"$out"
check "silhouette PNG" is_png "$WORK/pig_sil.png"
err="$(scli silhouette "$M/pig.off" --view 0,0,0 --out "$WORK/x.png" 2>&1)"
check "a zero view direction is INVALID_ARGUMENT" grep -q INVALID_ARGUMENT <<<"$err"
out="$(scli --json prongs "$M/hand.off")"
# CGAL's hand.off is a fist: the wrist and the thumb are its prongs (tests/unit/surface_features).
check "hand: prongs found, tips are vertices" \
  jqe '(.prongs | length) >= 2 and all(.prongs[]; .tip < 1197 and .vertices > 0)' <<<"$out"
