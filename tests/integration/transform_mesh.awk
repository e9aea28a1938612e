# transform_mesh.awk: writes an OFF copy of an OFF or OBJ mesh, rotated, scaled and moved,
# for the integration tests (a query that should find its original).
#   awk -v ax=30 -v ay=50 -v az=70 -v s=2.5 -v tx=1 -v ty=-2 -v tz=3 -f transform_mesh.awk IN > OUT.off
# Rotation: about x by ax degrees, then y by ay, then z by az; then scale s, then translate.
# OBJ: "v" lines and "f" lines (v, v/vt, v/vt/vn, v//vn; negative indices; polygons
# fanned into triangles). OFF: the header, counts, vertices (first 3 numbers) and faces.
function rad(d) { return d * 3.14159265358979 / 180 }
function emit(x, y, z,    y1, z1, x2, z2, x3, y3) {
  y1 = y * cx - z * sx; z1 = y * sx + z * cx
  x2 = x * cy + z1 * sy; z2 = -x * sy + z1 * cy
  x3 = x2 * cz - y1 * sz; y3 = x2 * sz + y1 * cz
  nv++
  vx[nv] = s * x3 + tx; vy[nv] = s * y3 + ty; vz[nv] = s * z2 + tz
}
function idx(tok,    i) {
  split(tok, parts, "/"); i = parts[1] + 0
  return i < 0 ? nv + i + 1 : i
}
BEGIN {
  if (s == "") s = 1
  cx = cos(rad(ax)); sx = sin(rad(ax)); cy = cos(rad(ay)); sy = sin(rad(ay))
  cz = cos(rad(az)); sz = sin(rad(az))
  off = 0; state = 0; nv = 0; nf = 0
}
FNR == 1 && $1 ~ /^[CN]?OFF/ { off = 1; state = 1; if (NF >= 4) { want_v = $2; want_f = $3; state = 2 }; next }
/^[ \t]*#/ || NF == 0 { next }
off && state == 1 { want_v = $1; want_f = $2; state = 2; next }
off && state == 2 {
  if (nv < want_v) { emit($1, $2, $3); next }
  if (nf < want_f) { nf++; k = $1; line = k; for (j = 2; j <= k + 1; j++) line = line " " $j; face[nf] = line }
  next
}
!off && $1 == "v" { emit($2, $3, $4); next }
!off && $1 == "f" {
  a = idx($2)
  for (j = 3; j < NF; j++) { nf++; face[nf] = "3 " (a - 1) " " (idx($j) - 1) " " (idx($(j + 1)) - 1) }
  next
}
END {
  print "OFF"
  print nv, nf, 0
  for (i = 1; i <= nv; i++) printf "%.7g %.7g %.7g\n", vx[i], vy[i], vz[i]
  for (i = 1; i <= nf; i++) print face[i]
}
