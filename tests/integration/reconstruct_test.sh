#!/usr/bin/env bash
# lightbone-reconstruct through the CLI on a local stack, as a user would use it:
# simplification (face target, error bound, open mesh keeps its boundary), progressive
# meshes (encode on the service, decode here, prefixes, stream as levels arrive, damaged
# files refused), and reconstruction of the shared armadillo scans, whose mesh is then
# ingested into the catalogue and found by searching with it. The reconstruction part is
# skipped (exit 77) when the service was built without common/reconstruct or the shared
# scans are missing; every other check still runs first.
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

M="$DATA/cgal/meshes"
need_data "$M/armadillo.off" "$M/bull.off" "$M/mushroom.off"
need_file "$BIN/lightbone-reconstruct" "build lightbone-reconstruct"
start_stack 1

# ---- simplify ----
log "simplify"
out="$(cli --json simplify "$M/armadillo.off" --faces 5000 --out "$WORK/arm5k.ply")"
check "simplify to 5000 faces" jqe '.faces <= 5000 and .faces >= 4990 and .input_faces == 52000' <<<"$out"
check "simplified armadillo is a closed manifold" jqe '.topology.closed and .topology.manifold' <<<"$out"
check "the simplified PLY reads back (simplified again)" \
  bash -c "\"$CLI\" --gateway $(gateway_addr) --json simplify \"$WORK/arm5k.ply\" --faces 1000 --out \"$WORK/arm1k.off\" | jq -e '.faces <= 1000' >/dev/null"
check "OFF output" bash -c "head -c 3 \"$WORK/arm1k.off\" | grep -q OFF"
: >"$WORK/a_file"
err="$(cli simplify "$M/armadillo.off" --faces 5000 --out "$WORK/a_file/x.ply" 2>&1)"; rc=$?
check "an output under a file is refused before any work (exit $rc)" \
  bash -c "[ $rc -eq 1 ] && grep -q 'cannot create the folder' <<<\"$err\""
cli --json simplify "$M/pig.off" --faces 500 --out "$WORK/new/dir/pig.ply" >/dev/null
check "missing output folders are created" test -s "$WORK/new/dir/pig.ply"
out="$(cli --json simplify "$M/bull.off" --error 0.001 --out "$WORK/bull_e.ply")"
check "error bound respected" jqe '.max_error <= 0.001 and .faces < .input_faces' <<<"$out"
out="$(cli --json simplify "$M/mushroom.off" --faces 400 --out "$WORK/mush.ply")"
check_eq "open mesh keeps its 64 boundary edges" 64 "$(jq -r '.topology.boundary_edges' <<<"$out")"
out="$(cli --json simplify "$M/mushroom.off" --faces 400 --free-boundary --out "$WORK/mush_free.ply")"
check "free boundary may shrink, stays manifold" jqe '.topology.manifold and .topology.boundary_edges < 64' <<<"$out"
err="$(cli simplify "$M/armadillo.off" --out "$WORK/x.ply" 2>&1)"
check "simplify without --faces/--error is refused" grep -q -- "--faces" <<<"$err"
printf 'OFF\n3 1 0\n0 0 0\n' >"$WORK/broken.off"
err="$(cli simplify "$WORK/broken.off" --faces 10 --out "$WORK/x.ply" 2>&1)"; rc=$?
check "a broken mesh is INVALID_ARGUMENT (exit $rc)" bash -c "[ $rc -eq 1 ] && grep -q INVALID_ARGUMENT <<<\"$err\""

# ---- progressive ----
log "progressive"
out="$(cli --json progressive encode "$M/bull.off" --out "$WORK/bull.lbpm")"
check "encode bull: 6200 vertices, 12396 faces" jqe '.vertices == 6200 and .faces == 12396' <<<"$out"
check "compact: under 16 bytes per vertex" jqe '.bytes_per_vertex < 16' <<<"$out"
check_eq "file size = reported bytes" "$(jq -r .bytes <<<"$out")" "$(stat -c %s "$WORK/bull.lbpm")"
out="$(cli --json progressive decode "$WORK/bull.lbpm" --out "$WORK/bull_full.off")"
check "full decode is a closed manifold of 6200 vertices" jqe '.vertices == 6200 and .faces == 12396 and .closed' <<<"$out"
# Same vertex coordinates as the input, as multisets: each OFF coordinate rounded to the
# float32 the loader makes of it (perl pack "f"), printed exactly.
canon() {
  perl -ne 'BEGIN { $h = 0 } next if /^\s*(#|$)/; my @w = split; if ($h == 0) { $h = 1; next if $w[0] eq "OFF"; }
            if ($h == 1) { $n = $w[0]; $h = 2; next } if ($n > 0) { printf "%.9g %.9g %.9g\n", map { unpack("f", pack("f", $_)) } @w[0..2]; $n-- }' "$1" | sort
}
check "round trip: identical vertex coordinates" cmp -s <(canon "$M/bull.off") <(canon "$WORK/bull_full.off")
out="$(cli --json progressive decode "$WORK/bull.lbpm" --vertices 500 --out "$WORK/bull_500.ply")"
check "prefix of 500 vertices is a closed manifold" jqe '.vertices == 500 and .closed' <<<"$out"
cli --json progressive stream "$WORK/bull.lbpm" --out "$WORK/bull_stream.ply" >"$WORK/stream.jsonl"
check "stream: several levels, coarse first" jq -e -s 'length > 3 and (map(.vertices) | . == sort) and .[0].vertices < 100' "$WORK/stream.jsonl"
check "stream: every level manifold, ends at 6200 vertices" jq -e -s 'all(.manifold) and .[-1].vertices == 6200' "$WORK/stream.jsonl"
cli --json progressive stream "$M/armadillo.off" --base-faces 2000 >"$WORK/stream2.jsonl"
check "stream from a mesh: base at 2000 faces, full armadillo at the end" \
  jq -e -s '.[0].faces <= 2000 and .[0].faces >= 1990 and .[-1].vertices == 26002 and all(.manifold)' "$WORK/stream2.jsonl"
head -c 20000 "$WORK/bull.lbpm" >"$WORK/cut.lbpm"
err="$(cli progressive decode "$WORK/cut.lbpm" --out "$WORK/x.ply" 2>&1)"
check "truncated file: clear error" grep -q truncated <<<"$err"
cp "$WORK/bull.lbpm" "$WORK/bad.lbpm"
printf '\x55' | dd of="$WORK/bad.lbpm" bs=1 seek=30000 conv=notrunc status=none
err="$(cli progressive decode "$WORK/bad.lbpm" --out "$WORK/x.ply" 2>&1)"
check "corrupted file: checksum error" grep -q -E "checksum|corrupted" <<<"$err"

# ---- reconstruct ----
SCANS="$SHARED/data/scans/armadillo"
if [ ! -d "$SCANS" ]; then
  skip "no shared scans at $SCANS (set LIGHTBONE_SHARED); the other checks passed: $PASSED"
fi
log "reconstruct $SCANS"
cli --json reconstruct "$SCANS" --out "$WORK/rec.ply" >"$WORK/rec.json" 2>"$WORK/rec.err"
rc=$?
if grep -q UNIMPLEMENTED "$WORK/rec.err"; then
  skip "lightbone-reconstruct was built without common/reconstruct; the other checks passed: $PASSED"
fi
check "reconstruct exit status 0 ($(head -c 300 "$WORK/rec.err"))" test "$rc" -eq 0
check "report: 12 scans with poses and residuals" \
  jqe '(.scans | length) == 12 and all(.scans[]; (.pose | length) == 16 and .residual >= 0)' <"$WORK/rec.json"
check "merged mesh is a closed manifold" jqe '.topology.closed and .topology.manifold and .faces > 1000' <"$WORK/rec.json"
check "timings reported" jqe '(.timings_ms | length) > 0' <"$WORK/rec.json"
out="$(cli --json simplify "$WORK/rec.ply" --faces 20000 --out "$WORK/rec20k.ply")"
check "the reconstruction simplifies to a closed manifold" jqe '.topology.closed and .faces <= 20000' <<<"$out"
cli --json ingest "$WORK/rec20k.ply" --id scans/armadillo >"$WORK/ingest.json" 2>"$WORK/ingest.err"
check "the reconstructed mesh is ingested" jq -e -s 'map(select(.id == "scans/armadillo" and (.status // "OK") == "OK")) | length == 1' "$WORK/ingest.json"
hits="$(cli --json search "$WORK/rec20k.ply" -k 3)"
check_eq "searching with it finds it first" "scans/armadillo" "$(hit_id "$hits" 0)"
