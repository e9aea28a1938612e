// File: query_orientations_tool.cc
//
// Computes the query-side camera orientations of common/lfd/query_orientations.cc once,
// for freezing as constants. A LightField match tries the 6,000 relative rotations
//   A = { M_j g M_k^T : light fields j (query) and k (model), g one of the 60 rotations
//         of the dodecahedron }
// (M_l: orientation of light field l, cameras.h), so a query rotated by R relative to
// its original is matched at best with the rotation error min_{a in A} angle(R, a). A
// query described N times, with its camera systems turned by Q_0 = I, Q_1 .. Q_{N-1},
// is matched over the union of Q_o A. The Q_o are chosen greedily: each new one
// minimizes the mean rotation error over a fixed sample of uniformly random R (best of
// random candidates, then local refinement by small random rotations). Angles compare
// as |<q, p>| of unit quaternions, the rotation angle being 2 acos |<q, p>|.
// Prints, for every N, the mean / p95 / max error over an independent sample, and the
// matrices as C++.
// Usage: lightbone-lfd-query-orientations [max_n=8] [seed=1]
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "common/lfd/cameras.h"

namespace {

using Quat = std::array<double, 4>;  // w, x, y, z
using M3 = std::array<double, 9>;
constexpr double kPi = 3.14159265358979323846;

Quat Normalize(Quat q) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= n;
  return q;
}

Quat Mul(const Quat& a, const Quat& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

Quat Conj(const Quat& q) { return {q[0], -q[1], -q[2], -q[3]}; }

M3 ToMatrix(const Quat& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

Quat FromMatrix(const M3& m) {
  const double tr = m[0] + m[4] + m[8];
  Quat q;
  if (tr > 0) {
    const double s = std::sqrt(tr + 1.0) * 2;
    q = {0.25 * s, (m[7] - m[5]) / s, (m[2] - m[6]) / s, (m[3] - m[1]) / s};
  } else if (m[0] > m[4] && m[0] > m[8]) {
    const double s = std::sqrt(1.0 + m[0] - m[4] - m[8]) * 2;
    q = {(m[7] - m[5]) / s, 0.25 * s, (m[1] + m[3]) / s, (m[2] + m[6]) / s};
  } else if (m[4] > m[8]) {
    const double s = std::sqrt(1.0 + m[4] - m[0] - m[8]) * 2;
    q = {(m[2] - m[6]) / s, (m[1] + m[3]) / s, 0.25 * s, (m[5] + m[7]) / s};
  } else {
    const double s = std::sqrt(1.0 + m[8] - m[0] - m[4]) * 2;
    q = {(m[3] - m[1]) / s, (m[2] + m[6]) / s, (m[5] + m[7]) / s, 0.25 * s};
  }
  return Normalize(q);
}

M3 MatMul(const M3& a, const M3& b) {
  M3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}

M3 Transpose(const M3& a) { return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]}; }

Quat RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  return Normalize({n(rng), n(rng), n(rng), n(rng)});
}

Quat SmallRotation(std::mt19937_64& rng, double step) {
  std::normal_distribution<double> n(0, step);
  return Normalize({1.0, n(rng), n(rng), n(rng)});
}

// The 60 rotations of the dodecahedron as matrices, from the frames of (vertex,
// neighbour) pairs of its 20 vertices (the construction of cameras.cc).
std::vector<M3> Group() {
  const auto& views = lightbone::lfd::DodecahedronViews();
  std::vector<std::array<double, 3>> verts;
  for (const auto& v : views) {
    const double n = std::sqrt(double{v[0]} * v[0] + double{v[1]} * v[1] + double{v[2]} * v[2]);
    verts.push_back({v[0] / n, v[1] / n, v[2] / n});
  }
  for (int k = 0; k < 10; ++k) verts.push_back({-verts[k][0], -verts[k][1], -verts[k][2]});
  auto dot = [](const std::array<double, 3>& a, const std::array<double, 3>& b) {
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
  };
  auto frame = [&](const std::array<double, 3>& v, const std::array<double, 3>& n) {
    const double d = dot(v, n);
    std::array<double, 3> e2 = {n[0] - d * v[0], n[1] - d * v[1], n[2] - d * v[2]};
    const double len = std::sqrt(dot(e2, e2));
    for (double& c : e2) c /= len;
    const std::array<double, 3> e3 = {v[1] * e2[2] - v[2] * e2[1], v[2] * e2[0] - v[0] * e2[2],
                                      v[0] * e2[1] - v[1] * e2[0]};
    return M3{v[0], v[1], v[2], e2[0], e2[1], e2[2], e3[0], e3[1], e3[2]};
  };
  int n0 = -1;
  for (int j = 1; j < 20 && n0 < 0; ++j)
    if (dot(verts[0], verts[j]) > 0.7) n0 = j;
  const M3 src = frame(verts[0], verts[n0]);
  std::vector<M3> group;
  for (int t = 0; t < 20; ++t) {
    for (int j = 0; j < 20; ++j) {
      if (j == t || dot(verts[t], verts[j]) < 0.7) continue;
      group.push_back(MatMul(Transpose(frame(verts[t], verts[j])), src));
    }
  }
  return group;
}

// max over the set of |<q, a>|: the cosine of half the smallest rotation angle.
double BestCos(const std::vector<Quat>& set, const Quat& q) {
  double best = 0;
  for (const Quat& a : set) {
    const double c = std::fabs(a[0] * q[0] + a[1] * q[1] + a[2] * q[2] + a[3] * q[3]);
    best = std::max(best, c);
  }
  return best;
}

double AngleDeg(double cos_half) { return 2 * std::acos(std::min(1.0, cos_half)) * 180 / kPi; }

}  // namespace

int main(int argc, char** argv) {
  const int max_n = argc > 1 ? std::atoi(argv[1]) : 8;
  const uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  std::mt19937_64 rng(seed);
  const std::vector<M3> group = Group();
  const auto& orient = lightbone::lfd::LightFieldOrientations();
  std::vector<Quat> alignments;
  for (int j = 0; j < lightbone::lfd::kLightFields; ++j) {
    M3 mj, mk;
    for (int i = 0; i < 9; ++i) mj[i] = orient[j][i];
    for (int k = 0; k < lightbone::lfd::kLightFields; ++k) {
      for (int i = 0; i < 9; ++i) mk[i] = orient[k][i];
      for (const M3& g : group) alignments.push_back(FromMatrix(MatMul(mj, MatMul(g, Transpose(mk)))));
    }
  }
  // Optimization sample and an independent evaluation sample.
  const int kFit = 2000, kEval = 20000;
  std::vector<Quat> fit(kFit), test(kEval);
  for (Quat& q : fit) q = RandomRotation(rng);
  for (Quat& q : test) q = RandomRotation(rng);
  std::vector<double> fit_best(kFit), test_best(kEval);
  for (int i = 0; i < kFit; ++i) fit_best[i] = BestCos(alignments, fit[i]);
  for (int i = 0; i < kEval; ++i) test_best[i] = BestCos(alignments, test[i]);

  // Mean angle over the fit sample when orientation q is added: the set Q A matches R
  // as A matches Q^-1 R.
  auto mean_with = [&](const Quat& q, std::vector<double>* out) {
    const Quat qi = Conj(q);
    double sum = 0;
    for (int i = 0; i < kFit; ++i) {
      const double c = std::max(fit_best[i], BestCos(alignments, Mul(qi, fit[i])));
      if (out != nullptr) (*out)[i] = c;
      sum += AngleDeg(c);
    }
    return sum / kFit;
  };
  auto report = [&](int n) {
    std::vector<double> a(kEval);
    for (int i = 0; i < kEval; ++i) a[i] = AngleDeg(test_best[i]);
    std::sort(a.begin(), a.end());
    double mean = 0;
    for (double v : a) mean += v;
    std::printf("// N = %d: rotation error over %d random rotations: mean %.3f, p95 %.3f, max %.3f degrees\n",
                n, kEval, mean / kEval, a[kEval * 95 / 100], a.back());
  };
  std::vector<Quat> chosen = {{1, 0, 0, 0}};
  report(1);
  for (int n = 2; n <= max_n; ++n) {
    Quat best_q{};
    double best = 1e9;
    for (int c = 0; c < 300; ++c) {
      const Quat q = RandomRotation(rng);
      const double m = mean_with(q, nullptr);
      if (m < best) {
        best = m;
        best_q = q;
      }
    }
    double step = 0.05;
    for (int it = 0; it < 240; ++it) {
      const Quat q = Normalize(Mul(SmallRotation(rng, step), best_q));
      const double m = mean_with(q, nullptr);
      if (m < best) {
        best = m;
        best_q = q;
      }
      if (it % 60 == 59) step *= 0.5;
    }
    mean_with(best_q, &fit_best);
    const Quat qi = Conj(best_q);
    for (int i = 0; i < kEval; ++i) {
      test_best[i] = std::max(test_best[i], BestCos(alignments, Mul(qi, test[i])));
    }
    chosen.push_back(best_q);
    report(n);
  }
  std::printf("// seed %llu; row-major rotation matrices, orientation 0 is the identity\n",
              static_cast<unsigned long long>(seed));
  for (const Quat& q : chosen) {
    const M3 m = ToMatrix(q);
    std::printf("    {%.10f, %.10f, %.10f,\n     %.10f, %.10f, %.10f,\n     %.10f, %.10f, %.10f},\n",
                m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
  }
  return 0;
}
