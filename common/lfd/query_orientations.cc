// File: query_orientations.cc
//
// Frozen output of `lightbone-lfd-query-orientations 16 1`
// (tests/bench/lfd/query_orientations_tool.cc): greedy choice of camera-system rotations
// Q_1..Q_15 minimizing the mean rotation error of the union of the alignment sets
// Q_o A (A: the 6,000 alignments of one pair of descriptors), measured on 20,000
// independent random rotations:
// N = 1: rotation error over 20000 random rotations: mean 7.779, p95 12.469, max 16.879 degrees
// N = 2: rotation error over 20000 random rotations: mean 6.039, p95 9.535, max 13.154 degrees
// N = 3: rotation error over 20000 random rotations: mean 5.270, p95 8.427, max 13.154 degrees
// N = 4: rotation error over 20000 random rotations: mean 4.749, p95 7.650, max 11.138 degrees
// N = 5: rotation error over 20000 random rotations: mean 4.383, p95 7.036, max 10.035 degrees
// N = 6: rotation error over 20000 random rotations: mean 4.106, p95 6.537, max 9.468 degrees
// N = 7: rotation error over 20000 random rotations: mean 3.895, p95 6.204, max 8.872 degrees
// N = 8: rotation error over 20000 random rotations: mean 3.713, p95 5.906, max 8.809 degrees
// N = 9: rotation error over 20000 random rotations: mean 3.584, p95 5.723, max 8.809 degrees
// N = 10: rotation error over 20000 random rotations: mean 3.463, p95 5.544, max 7.915 degrees
// N = 11: rotation error over 20000 random rotations: mean 3.353, p95 5.366, max 7.902 degrees
// N = 12: rotation error over 20000 random rotations: mean 3.253, p95 5.220, max 7.902 degrees
// N = 13: rotation error over 20000 random rotations: mean 3.166, p95 5.084, max 7.404 degrees
// N = 14: rotation error over 20000 random rotations: mean 3.086, p95 4.942, max 7.404 degrees
// N = 15: rotation error over 20000 random rotations: mean 3.015, p95 4.822, max 6.618 degrees
// N = 16: rotation error over 20000 random rotations: mean 2.946, p95 4.712, max 6.618 degrees
#include "common/lfd/query_orientations.h"

#include <algorithm>
#include <cmath>
#include <iterator>
#include <vector>

#include "common/lfd/cameras.h"

namespace lightbone::lfd {
namespace {

constexpr double kQueryRotations[kMaxQueryOrientations][9] = {
    {1.0000000000, 0.0000000000, 0.0000000000,
     0.0000000000, 1.0000000000, 0.0000000000,
     0.0000000000, 0.0000000000, 1.0000000000},
    {0.2991964710, 0.9012917700, -0.3132963726,
     0.2506072494, 0.2425865012, 0.9372021105,
     0.9206940199, -0.3589219063, -0.1532892263},
    {0.1598160434, -0.7728256196, 0.6141656079,
     0.9736525774, 0.2259287195, 0.0309333506,
     -0.1626637352, 0.5930402814, 0.7885706905},
    {-0.3823591865, -0.8899329935, -0.2486377277,
     -0.3750578140, 0.3953964481, -0.8384469482,
     0.8444720769, -0.2273343704, -0.4849597873},
    {-0.1967129458, 0.8949127443, 0.4005436269,
     0.9351298220, 0.0484643428, 0.3509749614,
     0.2946798822, 0.4436016090, -0.8463931589},
    {0.1798183269, -0.7695207557, 0.6127831393,
     0.8069358264, -0.2408823954, -0.5392867916,
     0.5626010499, 0.5914503175, 0.5776387977},
    {-0.3403786475, -0.1605998852, 0.9264718308,
     -0.9400092134, 0.0341077860, -0.3394397408,
     0.0229140804, -0.9864300968, -0.1625749339},
    {0.9982312530, -0.0110519000, 0.0584142202,
     0.0444567997, 0.7911263622, -0.6100349761,
     -0.0394709840, 0.6115528878, 0.7902183918},
    {-0.6165514848, -0.4122266147, -0.6707708139,
     -0.5522907064, -0.3807341482, 0.7416309621,
     -0.5611053753, 0.8277141575, 0.0070732762},
    {0.5879656929, -0.7959432909, -0.1441201642,
     0.8051170601, 0.5930415547, 0.0093932967,
     0.0779927147, -0.1215565391, 0.9895156109},
    {0.8622282729, -0.3407153010, 0.3748005991,
     0.4679754918, 0.2527261876, -0.8468343481,
     0.1938074933, 0.9055620121, 0.3773540748},
    {-0.7358396212, -0.0118561168, 0.6770520544,
     0.6592394011, 0.2159320694, 0.7202615868,
     -0.1547367568, 0.9763364041, -0.1510753528},
    {-0.1030190946, 0.7354953458, -0.6696518965,
     0.0872812257, -0.6639528079, -0.7426632187,
     -0.9908425979, -0.1349565308, 0.0042048819},
    {0.0014958947, -0.3817949285, -0.9242458520,
     0.0915611000, 0.9204168345, -0.3800650152,
     0.9957983366, -0.0840564296, 0.0363344103},
    {-0.5443403230, -0.8220933401, 0.1669016267,
     0.2729408379, 0.0145645301, 0.9619205650,
     -0.7932193339, 0.5691664209, 0.2164547841},
    {0.2502632830, -0.9279353240, 0.2762323725,
     0.6657765762, 0.3720884689, 0.6467547619,
     -0.7029294700, 0.0220500732, 0.7109176847},
};

using M3 = std::array<double, 9>;

M3 MatMul(const M3& a, const M3& b) {
  M3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}

M3 Transpose(const M3& a) { return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]}; }

// The 60 rotations of the dodecahedron: a rotation is fixed by where it sends vertex 0
// and one of its neighbours (as in cameras.cc).
std::vector<M3> DodecahedronGroup() {
  using V3 = std::array<double, 3>;
  std::vector<V3> verts;
  for (const auto& v : DodecahedronViews()) {
    const double n = std::sqrt(double{v[0]} * v[0] + double{v[1]} * v[1] + double{v[2]} * v[2]);
    verts.push_back({v[0] / n, v[1] / n, v[2] / n});
  }
  for (int k = 0; k < kViews; ++k) verts.push_back({-verts[k][0], -verts[k][1], -verts[k][2]});
  auto dot = [](const V3& a, const V3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
  auto frame = [&](const V3& v, const V3& n) {
    const double d = dot(v, n);
    V3 e2 = {n[0] - d * v[0], n[1] - d * v[1], n[2] - d * v[2]};
    const double len = std::sqrt(dot(e2, e2));
    for (double& c : e2) c /= len;
    const V3 e3 = {v[1] * e2[2] - v[2] * e2[1], v[2] * e2[0] - v[0] * e2[2],
                   v[0] * e2[1] - v[1] * e2[0]};
    return M3{v[0], v[1], v[2], e2[0], e2[1], e2[2], e3[0], e3[1], e3[2]};
  };
  int n0 = 1;
  while (dot(verts[0], verts[n0]) < 0.7) ++n0;
  const M3 src = frame(verts[0], verts[n0]);
  std::vector<M3> group;
  for (size_t t = 0; t < verts.size(); ++t) {
    for (size_t j = 0; j < verts.size(); ++j) {
      if (j == t || dot(verts[t], verts[j]) < 0.7) continue;
      group.push_back(MatMul(Transpose(frame(verts[t], verts[j])), src));
    }
  }
  return group;
}

// Q_o M_j g M_k^T for every o, j, k, g, orientation major.
const std::vector<M3>& AllAlignments() {
  static const std::vector<M3>* all = [] {
    auto* out = new std::vector<M3>;
    const std::vector<M3> group = DodecahedronGroup();
    const auto& lf = LightFieldOrientations();
    for (int o = 0; o < kMaxQueryOrientations; ++o) {
      M3 q;
      std::copy(std::begin(kQueryRotations[o]), std::end(kQueryRotations[o]), q.begin());
      for (int j = 0; j < kLightFields; ++j) {
        M3 mj;
        std::copy(lf[j].begin(), lf[j].end(), mj.begin());
        const M3 qmj = MatMul(q, mj);
        for (int k = 0; k < kLightFields; ++k) {
          M3 mk;
          std::copy(lf[k].begin(), lf[k].end(), mk.begin());
          const M3 mkt = Transpose(mk);
          for (const M3& g : group) out->push_back(MatMul(qmj, MatMul(g, mkt)));
        }
      }
    }
    return out;
  }();
  return *all;
}

}  // namespace

double AlignmentErrorDegrees(const std::array<double, 9>& rotation, int orientations) {
  const int n = std::clamp(orientations, 1, kMaxQueryOrientations);
  const std::vector<M3>& all = AllAlignments();
  const size_t per = all.size() / kMaxQueryOrientations;
  double best_trace = -1;
  for (size_t i = 0; i < per * n; ++i) {
    // trace(R^T A) = sum of the elementwise products.
    double t = 0;
    for (int e = 0; e < 9; ++e) t += rotation[e] * all[i][e];
    best_trace = std::max(best_trace, t);
  }
  const double c = std::clamp((best_trace - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / 3.14159265358979323846;
}

std::array<float, 9> QueryOrientation(int o) {
  std::array<float, 9> out{};
  if (o < 0 || o >= kMaxQueryOrientations) return out;
  for (int i = 0; i < 9; ++i) out[i] = static_cast<float>(kQueryRotations[o][i]);
  return out;
}

}  // namespace lightbone::lfd
