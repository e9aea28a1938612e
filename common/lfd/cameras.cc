// File: cameras.cc
//
// Camera systems of the LightField descriptor (Chen, Tian, Shen, Ouhyoung 2003, sec. 2.2
// and 2.3). The 20 vertices of a regular dodecahedron are
//   (+-1, +-1, +-1), (0, +-1/phi, +-phi), (+-1/phi, +-phi, 0), (+-phi, 0, +-1/phi);
// opposite vertices give the same orthographic silhouette, so one view is kept per
// antipodal pair (the one whose first nonzero coordinate is positive). The 60 rotations
// of the dodecahedron are built from the geometry: a rotation is fixed by where it sends
// one vertex and one of its three neighbours, and each candidate is kept only if it maps
// the vertex set onto itself. The 10 light-field orientations were computed once by
// tools/lfd/lfd_orientations.cc (repulsion of the 100 camera axes, then maximizing
// their smallest pairwise angle) and are frozen below.
#include "common/lfd/cameras.h"

#include <cassert>
#include <cmath>

namespace lightbone::lfd {
namespace {

using Mat3 = std::array<double, 9>;
using V3 = std::array<double, 3>;

V3 Normalized(const V3& v) {
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  return {v[0] / n, v[1] / n, v[2] / n};
}
double Dot(const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
V3 Cross(const V3& a, const V3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
V3 Apply(const Mat3& m, const V3& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}

// The 20 unit vertices: the 10 kept views first (in storage order), then their opposites
// in the same order, so vertex k + 10 is -vertex k.
std::array<V3, 20> Vertices() {
  const double phi = (1.0 + std::sqrt(5.0)) / 2.0;
  const double iphi = 1.0 / phi;
  const V3 kept[10] = {
      {1, 1, 1},      {1, 1, -1},     {1, -1, 1},    {1, -1, -1},  {0, iphi, phi},
      {0, iphi, -phi}, {iphi, phi, 0}, {iphi, -phi, 0}, {phi, 0, iphi}, {phi, 0, -iphi},
  };
  std::array<V3, 20> v;
  for (int k = 0; k < 10; ++k) {
    v[k] = Normalized(kept[k]);
    v[k + 10] = {-v[k][0], -v[k][1], -v[k][2]};
  }
  return v;
}

// Orthonormal frame (rows) from a vertex and one of its neighbours.
Mat3 Frame(const V3& v, const V3& n) {
  const double d = Dot(n, v);
  const V3 e2 = Normalized({n[0] - d * v[0], n[1] - d * v[1], n[2] - d * v[2]});
  const V3 e3 = Cross(v, e2);
  return {v[0], v[1], v[2], e2[0], e2[1], e2[2], e3[0], e3[1], e3[2]};
}

// Index of the vertex equal to `p`, or -1.
int FindVertex(const std::array<V3, 20>& verts, const V3& p) {
  for (int i = 0; i < 20; ++i) {
    const double dx = verts[i][0] - p[0], dy = verts[i][1] - p[1], dz = verts[i][2] - p[2];
    if (dx * dx + dy * dy + dz * dz < 1e-12) return i;
  }
  return -1;
}

std::array<std::array<uint8_t, kViews>, kRotations> BuildPermutations() {
  const std::array<V3, 20> verts = Vertices();
  // Neighbours of a vertex: the 3 closest other vertices (edge angle ~41.8 degrees,
  // cosine sqrt(5)/3 ~ 0.745; the next ring is at cosine 1/3).
  auto neighbours = [&](int i) {
    std::array<int, 3> out{};
    int n = 0;
    for (int j = 0; j < 20; ++j) {
      if (j != i && Dot(verts[i], verts[j]) > 0.7) out[n++] = j;
    }
    assert(n == 3);
    return out;
  };
  const int v0 = 0;
  const int n0 = neighbours(v0)[0];
  const Mat3 src = Frame(verts[v0], verts[n0]);
  std::array<std::array<uint8_t, kViews>, kRotations> perms{};
  int count = 0;
  for (int target = 0; target < 20; ++target) {
    for (int nb : neighbours(target)) {
      const Mat3 dst = Frame(verts[target], verts[nb]);
      // R = dst^T * src: sends the source frame rows onto the destination frame rows.
      Mat3 r{};
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          r[3 * i + j] = dst[i] * src[j] + dst[3 + i] * src[3 + j] + dst[6 + i] * src[6 + j];
        }
      }
      std::array<uint8_t, kViews> perm{};
      bool ok = true;
      for (int k = 0; k < kViews && ok; ++k) {
        const int image = FindVertex(verts, Apply(r, verts[k]));
        ok = image >= 0;
        perm[k] = static_cast<uint8_t>(image % 10);  // an axis, up to sign
      }
      if (!ok) continue;
      assert(count < kRotations);
      perms[count++] = perm;
    }
  }
  assert(count == kRotations);
  // Enumeration starts with target 0 and neighbour n0 (the identity), so row 0 is it.
  return perms;
}

// Frozen output of `lightbone-lfd-orientations 30 7` (tools/lfd/lfd_orientations.cc);
// row-major rotation matrices; row 0 is the identity.
// 30 restarts, seed 7: smallest angle between camera axes 9.7579 degrees;
// rotation error to the nearest of the 6000 alignments over 20000 random relative
// rotations: mean 7.641, max 17.777 degrees.
constexpr std::array<std::array<double, 9>, kLightFields> kOrientations = {{
    {1.0000000000, 0.0000000000, 0.0000000000,
     0.0000000000, 1.0000000000, 0.0000000000,
     0.0000000000, 0.0000000000, 1.0000000000},
    {0.7683116888, 0.6274504330, -0.1265033716,
     0.5174975376, -0.4926118868, 0.6996640819,
     0.3766874666, -0.6030252757, -0.7031835247},
    {0.8981065973, -0.2159691205, -0.3830951303,
     -0.1231656753, 0.7127285620, -0.6905419707,
     0.4221785834, 0.6673644700, 0.6135062411},
    {-0.5644203649, 0.4164668440, -0.7127306781,
     0.0399585711, 0.8761775168, 0.4803293367,
     0.8245198386, 0.2426279601, -0.5111738537},
    {0.7214778715, -0.5355826136, 0.4388860273,
     -0.4867768787, -0.8430778036, -0.2286221501,
     0.4924611166, -0.0486937482, -0.8689712122},
    {0.6775492396, -0.7284176812, -0.1016597737,
     0.3413268611, 0.4338609714, -0.8338229017,
     0.6514775528, 0.5302568616, 0.5425906919},
    {-0.2627892093, -0.2766323792, -0.9243464493,
     -0.8750385089, 0.4719594650, 0.1075261426,
     0.4065088430, 0.8370954487, -0.3660898392},
    {-0.2513886462, 0.9663365346, 0.0547489769,
     0.6595305165, 0.1296250572, 0.7404166681,
     0.7083948379, 0.2222409648, -0.6699147014},
    {-0.1346236122, -0.0720860081, -0.9882712636,
     0.4203348514, 0.8990163378, -0.1228341849,
     0.8973266383, -0.4319412364, -0.0907285653},
    {-0.8106336583, 0.5713799314, -0.1280548554,
     0.3353307572, 0.6322697762, 0.6984183656,
     0.4800274526, 0.5232207031, -0.7041404268},
}};

}  // namespace

const std::array<mesh::Vec3, kViews>& DodecahedronViews() {
  static const std::array<mesh::Vec3, kViews> views = [] {
    const std::array<V3, 20> verts = Vertices();
    std::array<mesh::Vec3, kViews> out;
    for (int k = 0; k < kViews; ++k) {
      out[k] = {static_cast<float>(verts[k][0]), static_cast<float>(verts[k][1]),
                static_cast<float>(verts[k][2])};
    }
    return out;
  }();
  return views;
}

const std::array<std::array<uint8_t, kViews>, kRotations>& RotationPermutations() {
  static const std::array<std::array<uint8_t, kViews>, kRotations> perms = BuildPermutations();
  return perms;
}

const std::array<std::array<float, 9>, kLightFields>& LightFieldOrientations() {
  static const std::array<std::array<float, 9>, kLightFields> rots = [] {
    std::array<std::array<float, 9>, kLightFields> out;
    for (int l = 0; l < kLightFields; ++l) {
      for (int i = 0; i < 9; ++i) out[l][i] = static_cast<float>(kOrientations[l][i]);
    }
    return out;
  }();
  return rots;
}

std::vector<mesh::Vec3> AllViewDirections() {
  const std::array<V3, 20> verts = Vertices();
  std::vector<mesh::Vec3> out;
  out.reserve(kImages);
  for (int l = 0; l < kLightFields; ++l) {
    const Mat3& m = kOrientations[l];
    for (int k = 0; k < kViews; ++k) {
      const V3 d = Normalized(Apply(m, verts[k]));
      out.push_back({static_cast<float>(d[0]), static_cast<float>(d[1]),
                     static_cast<float>(d[2])});
    }
  }
  return out;
}

}  // namespace lightbone::lfd
