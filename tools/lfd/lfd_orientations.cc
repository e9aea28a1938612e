// File: lfd_orientations.cc
//
// Computes the 10 light-field orientations of the LightField descriptor once (Chen et al.
// 2003, sec. 2.3: "relaxation of random points", after Turk 1991), for freezing as
// constants in common/lfd/cameras.cc. Light field 0 is the identity; the other 9
// rotations of the dodecahedral camera system are placed so that the 100 camera axes
// (each taken up to sign: opposite cameras see the same silhouette) are spread as evenly
// as possible over the sphere:
//   1. relaxation: from random rotations, each light field in turn is moved by small
//      random rotations, keeping moves that lower a repulsion energy sum exp(-angle/tau)
//      over all axis pairs of different light fields, with tau and the step shrinking;
//   2. the best of several restarts by smallest pairwise axis angle is printed as
//      row-major matrices, with its spread and the rotation error of the 6,000 alignments
//      between two models (how far a random relative rotation is from the nearest one).
// Usage: lightbone-lfd-orientations [restarts=24] [seed=1]
#include <array>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "common/lfd/cameras.h"

namespace {

using V3 = std::array<double, 3>;
using M3 = std::array<double, 9>;
using Quat = std::array<double, 4>;  // w, x, y, z

constexpr int kL = lightbone::lfd::kLightFields;
constexpr int kV = lightbone::lfd::kViews;
constexpr double kPi = 3.14159265358979323846;

M3 ToMatrix(const Quat& q) {
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
}

Quat Mul(const Quat& a, const Quat& b) {
  return {a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
          a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
          a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
          a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0]};
}

Quat Normalize(Quat q) {
  const double n = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  for (double& c : q) c /= n;
  return q;
}

V3 Apply(const M3& m, const V3& v) {
  return {m[0] * v[0] + m[1] * v[1] + m[2] * v[2], m[3] * v[0] + m[4] * v[1] + m[5] * v[2],
          m[6] * v[0] + m[7] * v[1] + m[8] * v[2]};
}

// Angle between two lines through the origin (unit directions, sign ignored).
double LineAngle(const V3& a, const V3& b) {
  const double c = std::fabs(a[0] * b[0] + a[1] * b[1] + a[2] * b[2]);
  return std::acos(std::min(1.0, c));
}

struct State {
  std::array<Quat, kL> q;
  std::array<std::array<V3, kV>, kL> axes;
};

std::array<V3, kV> BaseViews() {
  std::array<V3, kV> out;
  const auto& views = lightbone::lfd::DodecahedronViews();
  // Recompute in double from the float views (normalized again).
  for (int k = 0; k < kV; ++k) {
    V3 v = {views[k][0], views[k][1], views[k][2]};
    const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
    out[k] = {v[0] / n, v[1] / n, v[2] / n};
  }
  return out;
}

void UpdateAxes(const std::array<V3, kV>& base, int l, State* s) {
  const M3 m = ToMatrix(s->q[l]);
  for (int k = 0; k < kV; ++k) s->axes[l][k] = Apply(m, base[k]);
}

// Energy terms between light field l and all others.
double EnergyOf(const State& s, int l, double tau) {
  double e = 0;
  for (int o = 0; o < kL; ++o) {
    if (o == l) continue;
    for (int i = 0; i < kV; ++i) {
      for (int j = 0; j < kV; ++j) e += std::exp(-LineAngle(s.axes[l][i], s.axes[o][j]) / tau);
    }
  }
  return e;
}

double MinAngle(const State& s) {
  double best = kPi;
  for (int l = 0; l < kL; ++l) {
    for (int o = l; o < kL; ++o) {
      for (int i = 0; i < kV; ++i) {
        for (int j = (o == l ? i + 1 : 0); j < kV; ++j) {
          best = std::min(best, LineAngle(s.axes[l][i], s.axes[o][j]));
        }
      }
    }
  }
  return best;
}

Quat RandomRotation(std::mt19937_64& rng) {
  std::normal_distribution<double> n(0, 1);
  return Normalize({n(rng), n(rng), n(rng), n(rng)});
}

Quat SmallRotation(std::mt19937_64& rng, double step) {
  std::normal_distribution<double> n(0, step);
  return Normalize({1.0, n(rng), n(rng), n(rng)});
}

// Rotation angle of a rotation matrix.
double RotationAngle(const M3& m) {
  const double c = (m[0] + m[4] + m[8] - 1) / 2;
  return std::acos(std::max(-1.0, std::min(1.0, c)));
}

M3 MatMul(const M3& a, const M3& b) {
  M3 r{};
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) r[3 * i + j] += a[3 * i + k] * b[3 * k + j];
  return r;
}

M3 Transpose(const M3& a) {
  return {a[0], a[3], a[6], a[1], a[4], a[7], a[2], a[5], a[8]};
}

}  // namespace

int main(int argc, char** argv) {
  const int restarts = argc > 1 ? std::atoi(argv[1]) : 24;
  const uint64_t seed = argc > 2 ? std::strtoull(argv[2], nullptr, 10) : 1;
  std::mt19937_64 rng(seed);
  const std::array<V3, kV> base = BaseViews();

  State best{};
  double best_min = -1;
  for (int r = 0; r < restarts; ++r) {
    State s{};
    s.q[0] = {1, 0, 0, 0};
    for (int l = 1; l < kL; ++l) s.q[l] = RandomRotation(rng);
    for (int l = 0; l < kL; ++l) UpdateAxes(base, l, &s);
    // Relaxation with a shrinking repulsion range and step.
    const int rounds = 60;
    for (int round = 0; round < rounds; ++round) {
      const double t = static_cast<double>(round) / (rounds - 1);
      const double tau = (4.0 - 3.7 * t) * kPi / 180;  // 4 -> 0.3 degrees
      const double step = (0.08 - 0.077 * t);          // radians-ish, 4.6 -> 0.17 degrees
      for (int it = 0; it < 400; ++it) {
        const int l = 1 + static_cast<int>(rng() % (kL - 1));
        const double before = EnergyOf(s, l, tau);
        const Quat old = s.q[l];
        s.q[l] = Normalize(Mul(SmallRotation(rng, step), old));
        UpdateAxes(base, l, &s);
        if (EnergyOf(s, l, tau) >= before) {
          s.q[l] = old;
          UpdateAxes(base, l, &s);
        }
      }
    }
    const double m = MinAngle(s);
    std::fprintf(stderr, "restart %d: min axis angle %.4f deg\n", r, m * 180 / kPi);
    if (m > best_min) {
      best_min = m;
      best = s;
    }
  }

  // Rotation error of the alignments R_j^T G R_k: for random relative rotations, the
  // angle to the nearest alignment.
  std::vector<M3> group;
  {
    const auto& views = lightbone::lfd::DodecahedronViews();
    (void)views;
  }
  std::array<M3, kL> rots;
  for (int l = 0; l < kL; ++l) rots[l] = ToMatrix(best.q[l]);
  // The 60 rotations as matrices: recovered from the permutation table by matching the
  // images of two views (with sign from the dodecahedron's 20 vertices).
  std::vector<V3> verts;
  for (const V3& v : base) verts.push_back(v);
  for (const V3& v : base) verts.push_back({-v[0], -v[1], -v[2]});
  // Build the group directly: frames of (vertex, neighbour) pairs.
  auto frame = [](const V3& v, const V3& n) {
    const double d = v[0] * n[0] + v[1] * n[1] + v[2] * n[2];
    V3 e2 = {n[0] - d * v[0], n[1] - d * v[1], n[2] - d * v[2]};
    const double len = std::sqrt(e2[0] * e2[0] + e2[1] * e2[1] + e2[2] * e2[2]);
    for (double& c : e2) c /= len;
    const V3 e3 = {v[1] * e2[2] - v[2] * e2[1], v[2] * e2[0] - v[0] * e2[2],
                   v[0] * e2[1] - v[1] * e2[0]};
    return M3{v[0], v[1], v[2], e2[0], e2[1], e2[2], e3[0], e3[1], e3[2]};
  };
  int n0 = -1;
  for (int j = 1; j < 20 && n0 < 0; ++j) {
    const double c = verts[0][0] * verts[j][0] + verts[0][1] * verts[j][1] + verts[0][2] * verts[j][2];
    if (c > 0.7) n0 = j;
  }
  const M3 src = frame(verts[0], verts[n0]);
  for (int t = 0; t < 20; ++t) {
    for (int j = 0; j < 20; ++j) {
      const double c = verts[t][0] * verts[j][0] + verts[t][1] * verts[j][1] + verts[t][2] * verts[j][2];
      if (j == t || c < 0.7) continue;
      group.push_back(MatMul(Transpose(frame(verts[t], verts[j])), src));
    }
  }
  std::vector<M3> alignments;
  for (int j = 0; j < kL; ++j)
    for (int k = 0; k < kL; ++k)
      for (const M3& g : group) alignments.push_back(MatMul(Transpose(rots[j]), MatMul(g, rots[k])));
  double sum_err = 0, max_err = 0;
  const int samples = 20000;
  for (int i = 0; i < samples; ++i) {
    const M3 q = ToMatrix(RandomRotation(rng));
    double e = kPi;
    for (const M3& a : alignments) e = std::min(e, RotationAngle(MatMul(Transpose(q), a)));
    sum_err += e;
    max_err = std::max(max_err, e);
  }

  std::printf("// %d restarts, seed %llu: smallest angle between camera axes %.4f degrees;\n",
              restarts, static_cast<unsigned long long>(seed), best_min * 180 / kPi);
  std::printf("// rotation error to the nearest of the %zu alignments over %d random relative\n"
              "// rotations: mean %.3f, max %.3f degrees.\n",
              alignments.size(), samples, sum_err / samples * 180 / kPi, max_err * 180 / kPi);
  for (int l = 0; l < kL; ++l) {
    const M3& m = rots[l];
    std::printf("    {%.10f, %.10f, %.10f,\n     %.10f, %.10f, %.10f,\n     %.10f, %.10f, %.10f},\n",
                m[0], m[1], m[2], m[3], m[4], m[5], m[6], m[7], m[8]);
  }
  return 0;
}
