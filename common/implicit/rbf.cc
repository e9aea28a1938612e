// File: rbf.cc
//
// RBF implicit surfaces: constraint set-up (frame, normals, deduplication, subsampling),
// the paper's dense solve and the partition-of-unity solver (see rbf.h).
#include "common/implicit/rbf.h"

#include <immintrin.h>
#include <stdlib.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <ctime>
#include <limits>
#include <memory>
#include <new>
#include <thread>
#include <unordered_map>

#include <Eigen/Dense>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "common/base/huge_pages.h"
#include "common/implicit/cholesky_avx2.h"
#include "common/implicit/parallel.h"
#include "common/mesh/topology.h"

namespace lightbone::implicit {

bool CpuHasAvx2Fma() {
  static const bool have = __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma");
  return have;
}

bool CpuHasAvx512() {
  static const bool have = CpuHasAvx2Fma() && __builtin_cpu_supports("avx512f") &&
                           __builtin_cpu_supports("avx512vl") &&
                           __builtin_cpu_supports("avx512dq") &&
                           __builtin_cpu_supports("avx512bw") &&
                           getenv("LIGHTBONE_NO_AVX512") == nullptr;
  return have;
}

namespace {

using Eigen::Vector3d;


// ---------------------------------------------------------------------------------------
// Basis functions of s = r^2 (frame units). Phi returns w; DPhi returns dw/ds * 2, so that
// grad_x w(|x - c|) = DPhi * (x - c).
struct Kernel {
  RbfBasis basis;
  double c2;      // c^2 (IMQ), 1/c^2 (Gaussian)
  double Phi(double s) const {
    switch (basis) {
      case RbfBasis::kInverseMultiquadric:
        return 1.0 / std::sqrt(s + c2);
      case RbfBasis::kGaussian:
        return std::exp(-s * c2);
      case RbfBasis::kThinPlate:
        return s > 0 ? 0.5 * s * std::log(s) : 0.0;
    }
    return 0;
  }
};

Kernel MakeKernel(RbfBasis basis, double c) {
  Kernel k{basis, 0};
  if (basis == RbfBasis::kInverseMultiquadric) k.c2 = c * c;
  if (basis == RbfBasis::kGaussian) k.c2 = 1.0 / (c * c);
  return k;
}

// The IMQ sum of d_j (|x - c_j|^2 + c^2)^-1/2 over n centres and its gradient (when
// `grad`), scalar; it adds to *f and *g. Also the tail of the AVX2 loop below.
void AddImqScalar(double c2, const double* cx, const double* cy, const double* cz,
                  const double* d, size_t n, const Vector3d& x, bool grad, double* f,
                  double g[3]) {
  const double px = x.x(), py = x.y(), pz = x.z();
  if (!grad) {
    for (size_t j = 0; j < n; ++j) {
      const double dx = px - cx[j], dy = py - cy[j], dz = pz - cz[j];
      *f += d[j] / std::sqrt(dx * dx + dy * dy + dz * dz + c2);
    }
    return;
  }
  for (size_t j = 0; j < n; ++j) {
    const double dx = px - cx[j], dy = py - cy[j], dz = pz - cz[j];
    const double inv = 1.0 / std::sqrt(dx * dx + dy * dy + dz * dz + c2);
    const double w = d[j] * inv;
    const double gw = -w * inv * inv;
    *f += w;
    g[0] += gw * dx;
    g[1] += gw * dy;
    g[2] += gw * dz;
  }
}

// The IMQ sums with AVX2 + FMA, four centres per step (exact sqrt and division, so the
// results differ from the scalar loop only by summation order). The scalar loops below
// cannot vectorize their reductions without -ffast-math, and the IMQ sum is the hot loop
// of the skeleton's ascent and snakes. Chosen at run time (__builtin_cpu_supports).
//
// Both sums end with an explicit vzeroupper (_mm256_zeroupper) once their wide registers
// are reduced: GCC inserts none in these target("avx...") functions of a baseline
// translation unit (objdump shows them returning with dirty upper halves), and every SSE
// instruction the caller runs afterwards then pays for it. Measured on this machine (AMD
// EPYC, AVX-512): the skeleton's mean-shift contraction, plain SSE2 code run after the
// ascent's sums, took 1.6-1.8 ms per step with the upper halves dirty and 0.7-0.9 ms
// after a vzeroupper.
__attribute__((target("avx2,fma"))) inline double HorizontalSum(__m256d v) {
  const __m128d lo = _mm_add_pd(_mm256_castpd256_pd128(v), _mm256_extractf128_pd(v, 1));
  return _mm_cvtsd_f64(_mm_add_sd(lo, _mm_unpackhi_pd(lo, lo)));
}

// For 4 centres from c: x - c per axis and |x - c|^2 + c^2 (the IMQ's radicand).
__attribute__((target("avx2,fma"))) inline __m256d ImqSquare(__m256d px, __m256d py, __m256d pz,
                                                             __m256d vc2, const double* cx,
                                                             const double* cy, const double* cz,
                                                             __m256d* dx, __m256d* dy,
                                                             __m256d* dz) {
  *dx = _mm256_sub_pd(px, _mm256_loadu_pd(cx));
  *dy = _mm256_sub_pd(py, _mm256_loadu_pd(cy));
  *dz = _mm256_sub_pd(pz, _mm256_loadu_pd(cz));
  return _mm256_fmadd_pd(*dx, *dx, _mm256_fmadd_pd(*dy, *dy, _mm256_fmadd_pd(*dz, *dz, vc2)));
}

// ImqSquare on 8-wide vectors.
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq"))) inline __m512d ImqSquare512(
    __m512d px, __m512d py, __m512d pz, __m512d vc2, const double* cx, const double* cy,
    const double* cz, __m512d* dx, __m512d* dy, __m512d* dz) {
  *dx = _mm512_sub_pd(px, _mm512_loadu_pd(cx));
  *dy = _mm512_sub_pd(py, _mm512_loadu_pd(cy));
  *dz = _mm512_sub_pd(pz, _mm512_loadu_pd(cz));
  return _mm512_fmadd_pd(*dx, *dx, _mm512_fmadd_pd(*dy, *dy, _mm512_fmadd_pd(*dz, *dz, vc2)));
}

__attribute__((target("avx2,fma"))) double SumImqAvx2(double c2, const double* cx,
                                                      const double* cy, const double* cz,
                                                      const double* d, size_t n,
                                                      const Vector3d& x, Vector3d* grad) {
  const __m256d px = _mm256_set1_pd(x.x()), py = _mm256_set1_pd(x.y()), pz = _mm256_set1_pd(x.z());
  const __m256d vc2 = _mm256_set1_pd(c2), one = _mm256_set1_pd(1.0);
  __m256d f = _mm256_setzero_pd(), gx = f, gy = f, gz = f;
  size_t j = 0;
  for (; j + 4 <= n; j += 4) {
    __m256d dx, dy, dz;
    const __m256d s = ImqSquare(px, py, pz, vc2, cx + j, cy + j, cz + j, &dx, &dy, &dz);
    const __m256d inv = _mm256_div_pd(one, _mm256_sqrt_pd(s));
    const __m256d w = _mm256_mul_pd(_mm256_loadu_pd(d + j), inv);
    f = _mm256_add_pd(f, w);
    if (grad != nullptr) {
      const __m256d g = _mm256_mul_pd(w, _mm256_mul_pd(inv, inv));  // -dw/dx / (x - c)
      gx = _mm256_fnmadd_pd(g, dx, gx);
      gy = _mm256_fnmadd_pd(g, dy, gy);
      gz = _mm256_fnmadd_pd(g, dz, gz);
    }
  }
  double fs = HorizontalSum(f);
  double gs[3] = {HorizontalSum(gx), HorizontalSum(gy), HorizontalSum(gz)};
  _mm256_zeroupper();  // see the note above HorizontalSum
  AddImqScalar(c2, cx + j, cy + j, cz + j, d + j, n - j, x, grad != nullptr, &fs, gs);
  if (grad != nullptr) *grad = Vector3d(gs[0], gs[1], gs[2]);
  return fs;
}

// 1 / sqrt(s) for s > 0 without the divider: vrsqrt14pd (relative error < 2^-14) and two
// Newton steps in correction form, y += y (1/2 - s y^2 / 2) (the second's own error is
// ~1e-17, so the result is within an ulp or two of 1 / sqrt(s) rounded twice, as the
// sqrt + division path gives). Eight terms per step: 0.37 ns per term with the gradient
// against 0.74 for the same on 4-wide vectors and 0.9-1.6 for the AVX2 sqrt + division
// (this machine's divider takes ~14 cycles per 4 square roots and 4 divisions).
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq"))) inline __m512d InvSqrtRsqrt14(
    __m512d s) {
  const __m512d half = _mm512_set1_pd(0.5);
  const __m512d hs = _mm512_mul_pd(half, s);
  __m512d y = _mm512_rsqrt14_pd(s);
  y = _mm512_fmadd_pd(y, _mm512_fnmadd_pd(hs, _mm512_mul_pd(y, y), half), y);
  y = _mm512_fmadd_pd(y, _mm512_fnmadd_pd(hs, _mm512_mul_pd(y, y), half), y);
  return y;
}

// SumImqAvx2 on 8-wide vectors with InvSqrtRsqrt14 for the square root and division.
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq"))) double SumImqAvx512(
    double c2, const double* cx, const double* cy, const double* cz, const double* d, size_t n,
    const Vector3d& x, Vector3d* grad) {
  const __m512d px = _mm512_set1_pd(x.x()), py = _mm512_set1_pd(x.y()), pz = _mm512_set1_pd(x.z());
  const __m512d vc2 = _mm512_set1_pd(c2);
  __m512d f = _mm512_setzero_pd(), gx = f, gy = f, gz = f;
  size_t j = 0;
  for (; j + 8 <= n; j += 8) {
    __m512d dx, dy, dz;
    const __m512d s = ImqSquare512(px, py, pz, vc2, cx + j, cy + j, cz + j, &dx, &dy, &dz);
    const __m512d inv = InvSqrtRsqrt14(s);
    const __m512d w = _mm512_mul_pd(_mm512_loadu_pd(d + j), inv);
    f = _mm512_add_pd(f, w);
    if (grad != nullptr) {
      const __m512d g = _mm512_mul_pd(w, _mm512_mul_pd(inv, inv));
      gx = _mm512_fnmadd_pd(g, dx, gx);
      gy = _mm512_fnmadd_pd(g, dy, gy);
      gz = _mm512_fnmadd_pd(g, dz, gz);
    }
  }
  double fs = _mm512_reduce_add_pd(f);
  double gs[3] = {_mm512_reduce_add_pd(gx), _mm512_reduce_add_pd(gy), _mm512_reduce_add_pd(gz)};
  _mm256_zeroupper();  // see the note above HorizontalSum
  AddImqScalar(c2, cx + j, cy + j, cz + j, d + j, n - j, x, grad != nullptr, &fs, gs);
  if (grad != nullptr) *grad = Vector3d(gs[0], gs[1], gs[2]);
  return fs;
}

// out[j] = w(|x - c_j|) for j < n (one column of the RBF matrix).
__attribute__((target("avx2,fma"))) void ImqColumnAvx2(double c2, const double* cx,
                                                       const double* cy, const double* cz,
                                                       size_t n, const Vector3d& x, double* out) {
  const __m256d px = _mm256_set1_pd(x.x()), py = _mm256_set1_pd(x.y()), pz = _mm256_set1_pd(x.z());
  const __m256d vc2 = _mm256_set1_pd(c2), one = _mm256_set1_pd(1.0);
  size_t j = 0;
  for (; j + 4 <= n; j += 4) {
    __m256d dx, dy, dz;
    const __m256d s = ImqSquare(px, py, pz, vc2, cx + j, cy + j, cz + j, &dx, &dy, &dz);
    _mm256_storeu_pd(out + j, _mm256_div_pd(one, _mm256_sqrt_pd(s)));
  }
  for (; j < n; ++j) {
    const double dx = x.x() - cx[j], dy = x.y() - cy[j], dz = x.z() - cz[j];
    out[j] = 1.0 / std::sqrt(dx * dx + dy * dy + dz * dz + c2);
  }
}

// ImqColumnAvx2 eight rows per step (exact square root and division as there, and the
// same fused radicand, so the column is the same to the last bit: the rows past the last
// multiple of 4 take the scalar formula in both).
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq"))) void ImqColumnAvx512(
    double c2, const double* cx, const double* cy, const double* cz, size_t n, const Vector3d& x,
    double* out) {
  const __m512d px = _mm512_set1_pd(x.x()), py = _mm512_set1_pd(x.y()), pz = _mm512_set1_pd(x.z());
  const __m512d vc2 = _mm512_set1_pd(c2), one = _mm512_set1_pd(1.0);
  size_t j = 0;
  for (; j + 8 <= n; j += 8) {
    __m512d dx, dy, dz;
    const __m512d s = ImqSquare512(px, py, pz, vc2, cx + j, cy + j, cz + j, &dx, &dy, &dz);
    _mm512_storeu_pd(out + j, _mm512_div_pd(one, _mm512_sqrt_pd(s)));
  }
  if (j + 4 <= n) {
    __m256d dx, dy, dz;
    const __m256d s = ImqSquare(_mm256_set1_pd(x.x()), _mm256_set1_pd(x.y()),
                                _mm256_set1_pd(x.z()), _mm256_set1_pd(c2), cx + j, cy + j, cz + j,
                                &dx, &dy, &dz);
    _mm256_storeu_pd(out + j, _mm256_div_pd(_mm256_set1_pd(1.0), _mm256_sqrt_pd(s)));
    j += 4;
  }
  _mm256_zeroupper();  // see the note above HorizontalSum
  for (; j < n; ++j) {
    const double dx = x.x() - cx[j], dy = x.y() - cy[j], dz = x.z() - cz[j];
    out[j] = 1.0 / std::sqrt(dx * dx + dy * dy + dz * dz + c2);
  }
}

// r -= (W + Lambda) x for the IMQ system of centres (cx, cy, cz) (n of them, diagonal
// lambda), one column at a time, 8 rows per step with InvSqrtRsqrt14 (within an ulp or two
// of the exact kernel values ImqColumnAvx512 stores: the refinement's residual, not the
// factor, so it defines the double system solved, as accurately as the stored one did).
// Below the diagonal: y_i += sum_j W_ji x_j and y_j += W_ji x_i.
__attribute__((target("avx2,fma,avx512f,avx512vl,avx512dq"))) void ImqSubtractProductAvx512(
    double c2, const double* cx, const double* cy, const double* cz, const double* lambda,
    size_t n, const double* x, double* y, double* r) {
  const __m512d vc2 = _mm512_set1_pd(c2);
  const double diag = 1.0 / std::sqrt(c2);
  for (size_t i = 0; i < n; ++i) y[i] = 0;
  for (size_t i = 0; i < n; ++i) {
    const __m512d px = _mm512_set1_pd(cx[i]), py = _mm512_set1_pd(cy[i]),
                  pz = _mm512_set1_pd(cz[i]), xi = _mm512_set1_pd(x[i]);
    __m512d acc = _mm512_setzero_pd();
    size_t j = i + 1;
    for (; j + 8 <= n; j += 8) {
      __m512d dx, dy, dz;
      const __m512d s = ImqSquare512(px, py, pz, vc2, cx + j, cy + j, cz + j, &dx, &dy, &dz);
      const __m512d w = InvSqrtRsqrt14(s);
      acc = _mm512_fmadd_pd(w, _mm512_loadu_pd(x + j), acc);
      _mm512_storeu_pd(y + j, _mm512_fmadd_pd(w, xi, _mm512_loadu_pd(y + j)));
    }
    double dot = _mm512_reduce_add_pd(acc);
    for (; j < n; ++j) {
      const double dx = cx[i] - cx[j], dy = cy[i] - cy[j], dz = cz[i] - cz[j];
      const double w = 1.0 / std::sqrt(dx * dx + dy * dy + dz * dz + c2);
      dot += w * x[j];
      y[j] += w * x[i];
    }
    y[i] += (diag + lambda[i]) * x[i] + dot;
  }
  _mm256_zeroupper();  // see the note above HorizontalSum
  for (size_t i = 0; i < n; ++i) r[i] -= y[i];
}

// dot(col, x) over j < n, and y[j] += col[j] * xi (one column's share of a symmetric
// product), 4 wide.
__attribute__((target("avx2,fma"))) double ColumnProductAvx2(const double* col, const double* x,
                                                             double xi, size_t n, double* y) {
  const __m256d vxi = _mm256_set1_pd(xi);
  __m256d acc = _mm256_setzero_pd();
  size_t j = 0;
  for (; j + 4 <= n; j += 4) {
    const __m256d c = _mm256_loadu_pd(col + j);
    acc = _mm256_fmadd_pd(c, _mm256_loadu_pd(x + j), acc);
    _mm256_storeu_pd(y + j, _mm256_fmadd_pd(c, vxi, _mm256_loadu_pd(y + j)));
  }
  double dot = HorizontalSum(acc);
  _mm256_zeroupper();  // see the note above HorizontalSum
  for (; j < n; ++j) {
    dot += col[j] * x[j];
    y[j] += col[j] * xi;
  }
  return dot;
}

// Sum of d_j w(|x - c_j|) and its gradient over one set of centres (SoA, frame units).
// Written per basis so that the inner loops vectorize.
double SumKernels(const Kernel& k, const double* cx, const double* cy, const double* cz,
                  const double* d, size_t n, const Vector3d& x, Vector3d* grad) {
  double f = 0, gx = 0, gy = 0, gz = 0;
  const double px = x.x(), py = x.y(), pz = x.z();
  switch (k.basis) {
    case RbfBasis::kInverseMultiquadric: {
      const double c2 = k.c2;
      if (CpuHasAvx512()) return SumImqAvx512(c2, cx, cy, cz, d, n, x, grad);
      if (CpuHasAvx2Fma()) return SumImqAvx2(c2, cx, cy, cz, d, n, x, grad);
      double g[3] = {0, 0, 0};
      AddImqScalar(c2, cx, cy, cz, d, n, x, grad != nullptr, &f, g);
      gx = g[0], gy = g[1], gz = g[2];
      break;
    }
    case RbfBasis::kGaussian: {
      const double a = k.c2;
      for (size_t j = 0; j < n; ++j) {
        const double dx = px - cx[j], dy = py - cy[j], dz = pz - cz[j];
        const double w = d[j] * std::exp(-a * (dx * dx + dy * dy + dz * dz));
        const double g = -2 * a * w;
        f += w;
        gx += g * dx;
        gy += g * dy;
        gz += g * dz;
      }
      break;
    }
    case RbfBasis::kThinPlate: {
      for (size_t j = 0; j < n; ++j) {
        const double dx = px - cx[j], dy = py - cy[j], dz = pz - cz[j];
        const double s = dx * dx + dy * dy + dz * dz;
        if (s <= 0) continue;
        const double ls = std::log(s);
        f += d[j] * 0.5 * s * ls;
        const double g = d[j] * (ls + 1);
        gx += g * dx;
        gy += g * dy;
        gz += g * dz;
      }
      break;
    }
  }
  if (grad != nullptr) *grad = Vector3d(gx, gy, gz);
  return f;
}

// One RBF fit: centres, weights and the linear polynomial p0 + p . (x - origin) * pscale.
struct LocalFit {
  size_t offset = 0, count = 0;  // into Impl's centre arrays
  Kernel kernel{RbfBasis::kInverseMultiquadric, 0};
  Vector3d origin = Vector3d::Zero();
  double pscale = 1;
  std::array<double, 4> poly{0, 0, 0, 0};
  // Partition of unity: the support ball.
  Vector3d ball_centre = Vector3d::Zero();
  double radius = 0;
};

struct Constraint {
  Vector3d p;
  double h;
  double lambda;
};

// Octree node of the partition-of-unity solver.
struct Node {
  Eigen::Vector3f box_min = Eigen::Vector3f::Zero(), box_max = Eigen::Vector3f::Zero();  // bounds of the support balls below this node
  Vector3d centre = Vector3d::Zero();
  double half = 0;
  int first_child = -1;  // child_count consecutive children, or -1
  int child_count = 0;
  int leaf = -1;         // index into fits (leaves only)
};

// One partition-of-unity level: an octree whose leaves carry local residual fits.
struct PuLevel {
  std::vector<Node> nodes;      // nodes[0] = root
  std::vector<LocalFit> fits;   // one per leaf
};

// A leaf's ball may hold at most this many times max(pu_max_points, pu_min_points)
// constraints; a cell whose ball would hold more is split.
constexpr size_t kMaxBallFactor = 4;

double CpuSeconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

}  // namespace

struct RbfImplicit::Impl {
  RbfOptions options;
  RbfFrame frame;
  RbfFitStats stats;
  bool pu = false;
  std::vector<double> cx, cy, cz, d;  // all centres and weights (frame units)
  std::vector<LocalFit> fits;         // dense: the one fit
  LocalFit coarse;                    // PU: the global fit on a vertex subset
  std::vector<PuLevel> levels;        // PU: residual levels, coarse to fine

  double EvalFit(const LocalFit& fit, const Vector3d& x, Vector3d* grad) const {
    Vector3d g;
    double f = SumKernels(fit.kernel, cx.data() + fit.offset, cy.data() + fit.offset,
                          cz.data() + fit.offset, d.data() + fit.offset, fit.count, x,
                          grad ? &g : nullptr);
    const Vector3d q = (x - fit.origin) * fit.pscale;
    f += fit.poly[0] + fit.poly[1] * q.x() + fit.poly[2] * q.y() + fit.poly[3] * q.z();
    if (grad) *grad = g + Vector3d(fit.poly[1], fit.poly[2], fit.poly[3]) * fit.pscale;
    return f;
  }

  // The blend of one level's local fits at x, added to *f (and its gradient to *grad).
  // It divides by g(S), S the weight sum: g(S) = S where S >= tau (an exact partition of
  // unity), and a smooth (C2) positive floor below, so that the correction fades to 0
  // where the support balls end.
  void AddBlend(const PuLevel& level, const Vector3d& x, double* f, Vector3d* grad) const {
    if (level.nodes.empty()) return;
    double sw = 0, swr = 0;
    Vector3d sgw = Vector3d::Zero(), sgwr = Vector3d::Zero(), swgr = Vector3d::Zero();
    const Eigen::Vector3f xf = x.cast<float>();
    int stack[512];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& node = level.nodes[stack[--top]];
      if ((xf.array() < node.box_min.array()).any() || (xf.array() > node.box_max.array()).any())
        continue;
      if (node.first_child >= 0) {
        for (int c = 0; c < node.child_count && top < 512; ++c) stack[top++] = node.first_child + c;
        continue;
      }
      if (node.leaf < 0) continue;
      const LocalFit& fit = level.fits[node.leaf];
      const Vector3d r = x - fit.ball_centre;
      const double dist2 = r.squaredNorm();
      const double R2 = fit.radius * fit.radius;
      if (dist2 >= R2) continue;
      const double t = std::sqrt(dist2) / fit.radius;
      const double om = 1 - t;
      const double om3 = om * om * om;
      const double w = om3 * om * (4 * t + 1);
      Vector3d gr;
      const double res = EvalFit(fit, x, grad ? &gr : nullptr);
      sw += w;
      swr += w * res;
      if (grad) {
        const Vector3d gw = (-20.0 * om3 / R2) * r;
        sgw += gw;
        sgwr += gw * res;
        swgr += w * gr;
      }
    }
    if (sw > 0) {
      constexpr double kTau = 0.02;
      double gs = sw, dgs = 1;
      if (sw < kTau) {
        const double dd = kTau - sw;
        gs = sw + dd * dd * dd / (kTau * kTau);
        dgs = 1 - 3 * dd * dd / (kTau * kTau);
      }
      *f += swr / gs;
      if (grad) *grad += ((sgwr + swgr) * gs - swr * dgs * sgw) / (gs * gs);
    }
  }

  // f and frame gradient at a frame point (PU: the coarse fit and the first `level_count`
  // levels; all of them when < 0).
  double EvalFrame(const Vector3d& x, Vector3d* grad, int level_count = -1) const {
    if (!pu) {
      if (fits.empty()) {
        if (grad) grad->setZero();
        return 0;
      }
      return EvalFit(fits[0], x, grad);
    }
    // PU: coarse global fit + the blended local residual fits of every level.
    Vector3d g0;
    double f = EvalFit(coarse, x, grad ? &g0 : nullptr);
    const size_t n = level_count < 0 ? levels.size()
                                     : std::min(levels.size(), static_cast<size_t>(level_count));
    for (size_t l = 0; l < n; ++l) AddBlend(levels[l], x, &f, grad ? &g0 : nullptr);
    if (grad) *grad = g0;
    return f;
  }
};

namespace {

// Storage for a dense matrix of `count` doubles, in huge pages when large
// (common/base/huge_pages.h: a fresh 7-32 MB matrix otherwise takes 2,000-8,000 page
// faults, and in this virtual machine those cost as much as the whole factorization of a
// 1,000-constraint system).
class MatrixBuffer {
 public:
  explicit MatrixBuffer(size_t count)
      : data_(static_cast<double*>(AllocateLarge(std::max<size_t>(count, 1) * sizeof(double)))) {}
  ~MatrixBuffer() { FreeLarge(data_); }
  MatrixBuffer(const MatrixBuffer&) = delete;
  MatrixBuffer& operator=(const MatrixBuffer&) = delete;
  double* data() { return data_; }

 private:
  double* data_ = nullptr;
};

// The lower triangle of W + Lambda into the column-major n x n matrix at `w` (column i
// holds rows i..n-1), one IMQ column per constraint with AVX2 (AVX-512 where the CPU has
// it: the same values), on `threads` threads.
void FillLowerTriangle(const std::vector<Constraint>& cons, const Kernel& kernel, int threads,
                       double* w) {
  const size_t n = cons.size();
  std::vector<double> px(n), py(n), pz(n);
  for (size_t i = 0; i < n; ++i) {
    px[i] = cons[i].p.x();
    py[i] = cons[i].p.y();
    pz[i] = cons[i].p.z();
  }
  const bool imq_avx2 = kernel.basis == RbfBasis::kInverseMultiquadric && CpuHasAvx2Fma();
  const bool imq_avx512 = imq_avx2 && CpuHasAvx512();
  ParallelFor(n, threads, 64, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      double* col = w + i * n;
      if (imq_avx512) {
        ImqColumnAvx512(kernel.c2, px.data() + i, py.data() + i, pz.data() + i, n - i,
                        cons[i].p, col + i);
      } else if (imq_avx2) {
        ImqColumnAvx2(kernel.c2, px.data() + i, py.data() + i, pz.data() + i, n - i, cons[i].p,
                      col + i);
      } else {
        for (size_t j = i; j < n; ++j) col[j] = kernel.Phi((cons[i].p - cons[j].p).squaredNorm());
      }
      col[i] += cons[i].lambda;
    }
  });
}

// The IMQ system W + Lambda of the dense fit without storing it: the float factor's
// columns from ImqColumnAvx512 / ImqColumnAvx2 (the values FillLowerTriangle stores),
// the refinement's products recomputed (ImqSubtractProductAvx512 on AVX-512 CPUs, else
// the AVX2 columns again).
struct ImqSystem {
  std::vector<double> px, py, pz, lambda;
  double c2 = 0;
  bool avx512 = false;

  explicit ImqSystem(const std::vector<Constraint>& cons, double c2_in)
      : px(cons.size()), py(cons.size()), pz(cons.size()), lambda(cons.size()), c2(c2_in),
        avx512(CpuHasAvx512()) {
    for (size_t i = 0; i < cons.size(); ++i) {
      px[i] = cons[i].p.x();
      py[i] = cons[i].p.y();
      pz[i] = cons[i].p.z();
      lambda[i] = cons[i].lambda;
    }
  }
  size_t size() const { return px.size(); }

  // Rows i..n-1 of column i of W + Lambda into col[0 .. n - i).
  void Column(size_t i, double* col) const {
    const size_t n = size();
    const Vector3d x(px[i], py[i], pz[i]);
    if (avx512) {
      ImqColumnAvx512(c2, px.data() + i, py.data() + i, pz.data() + i, n - i, x, col);
    } else {
      ImqColumnAvx2(c2, px.data() + i, py.data() + i, pz.data() + i, n - i, x, col);
    }
    col[0] += lambda[i];
  }

  // The lower triangle rounded to float into the column-major n x n matrix at `f` (only
  // rows i..n-1 of column i are written), on `threads` threads.
  void FillFloat(int threads, float* f) const {
    const size_t n = size();
    ParallelFor(n, threads, 64, [&](size_t begin, size_t end) {
      std::vector<double> col(n);
      for (size_t i = begin; i < end; ++i) {
        Column(i, col.data());
        float* out = f + i * n + i;
        for (size_t j = 0; j < n - i; ++j) out[j] = static_cast<float>(col[j]);
      }
    });
  }

  // r -= (W + Lambda) x, one recomputed column at a time (SubtractProductFn).
  static void SubtractProduct(const void* context, const double* x, double* r) {
    const ImqSystem& sys = *static_cast<const ImqSystem*>(context);
    const size_t n = sys.size();
    std::vector<double> y(n, 0.0);
    if (sys.avx512) {
      ImqSubtractProductAvx512(sys.c2, sys.px.data(), sys.py.data(), sys.pz.data(),
                               sys.lambda.data(), n, x, y.data(), r);
      return;
    }
    std::vector<double> col(n);
    for (size_t i = 0; i < n; ++i) {
      sys.Column(i, col.data());
      // Below the diagonal: y_i += sum_j W_ji x_j and y_j += W_ji x_i.
      const double dot =
          ColumnProductAvx2(col.data() + 1, x + i + 1, x[i], n - i - 1, y.data() + i + 1);
      y[i] += col[0] * x[i] + dot;
    }
    for (size_t i = 0; i < n; ++i) r[i] -= y[i];
  }
};

// The (n + 4) system with a positive definite basis (IMQ, Gaussian; W + Lambda is then
// positive definite): Cholesky of W and the 4x4 Schur complement of the polynomial block (half the flops of
// LU on the whole system): s = (P^T W^-1 P)^-1 P^T W^-1 h, d = W^-1 (h - P s). Only W's
// lower triangle is filled, and it is factored in place: one n x n buffer (page faults on
// fresh buffers cost as much as the fill here). With `mixed` on an AVX2 + FMA CPU the
// whole system is solved by a float factor of W refined against the double W
// (SaddleSolveMixedAvx2; the same buffer holds the float copy; for the IMQ basis the
// double W is not stored at all: only the float factor, and the refinement recomputes
// W's columns, SaddleSolveMixedOpAvx2), and in double as above only where that does not
// converge. False when W is not numerically positive definite (the caller then falls back
// to LU on the whole system).
bool SolveCholeskySchur(const std::vector<Constraint>& cons, const Kernel& kernel,
                        const Vector3d& origin, double pscale, int threads, bool mixed,
                        RbfFitStats* stats, Eigen::VectorXd* x) {
  const size_t n = cons.size();
  const bool mixed_avx2 = mixed && CpuHasAvx2Fma();
  Eigen::MatrixXd P(n, 4);
  Eigen::VectorXd h(n);
  for (size_t i = 0; i < n; ++i) {
    const Vector3d q = (cons[i].p - origin) * pscale;
    P.row(i) << 1, q.x(), q.y(), q.z();
    h(i) = cons[i].h;
  }
  stats->mixed_precision_solve = false;
  stats->refinement_steps = 0;
  const bool imq = kernel.basis == RbfBasis::kInverseMultiquadric;
  if (mixed_avx2 && imq) {
    // The IMQ system in mixed precision without the double matrix: only the float
    // factor's lower triangle is stored, in ordinary pages (those of the upper triangle
    // are never touched), and the refinement recomputes W's columns. A fresh 48 MB of
    // huge pages (W and its float copy at 2,000 constraints) cost 1.5 ms when the kernel
    // had them at hand and up to 0.1 s when this virtual machine's host had to supply
    // them (the first dense fit of a process, one run in two or three here); 8 MB of
    // ordinary pages cost ~3.5 ms, every time.
    const ImqSystem sys(cons, kernel.c2);
    std::unique_ptr<float[]> work(new float[n * n]);
    sys.FillFloat(threads, work.get());
    MixedSolveReport report;
    x->resize(n + 4);
    const bool solved =
        CpuHasAvx512()
            ? SaddleSolveMixedOpAvx512(&ImqSystem::SubtractProduct, &sys, static_cast<long>(n),
                                       P.data(), h.data(), work.get(), x->data(),
                                       x->data() + n, &report)
            : SaddleSolveMixedOpAvx2(&ImqSystem::SubtractProduct, &sys, static_cast<long>(n),
                                     P.data(), h.data(), work.get(), x->data(), x->data() + n,
                                     &report);
    if (solved) {
      stats->mixed_precision_solve = true;
      stats->refinement_steps = report.refinements;
      return true;
    }
    // Not converged in float: the double factorization below.
  }
  // W, then (mixed precision, other bases) room for its float factor: one allocation, so
  // that both are in huge pages.
  const bool mixed_stored = mixed_avx2 && !imq;
  MatrixBuffer buffer(n * n + (mixed_stored ? (n * n + 1) / 2 : 0));
  Eigen::Map<Eigen::MatrixXd> W(buffer.data(), n, n);
  FillLowerTriangle(cons, kernel, threads, W.data());
  if (mixed_stored) {
    MixedSolveReport report;
    x->resize(n + 4);
    float* work = reinterpret_cast<float*>(buffer.data() + n * n);
    const bool solved =
        CpuHasAvx512()
            ? SaddleSolveMixedAvx512(W.data(), static_cast<long>(n), P.data(), h.data(), work,
                                     x->data(), x->data() + n, &report)
            : SaddleSolveMixedAvx2(W.data(), static_cast<long>(n), P.data(), h.data(), work,
                                   x->data(), x->data() + n, &report);
    if (solved) {
      stats->mixed_precision_solve = true;
      stats->refinement_steps = report.refinements;
      return true;
    }
    // Not converged in float (W is untouched): the double factorization below.
  }
  // [Y z] = W^-1 [P h].
  Eigen::MatrixXd Yz(n, 5);
  Yz.leftCols<4>() = P;
  Yz.col(4) = h;
  if (CpuHasAvx512()) {
    if (!CholeskySolveAvx512(W.data(), static_cast<long>(n), Yz.data(), 5)) return false;
  } else if (CpuHasAvx2Fma()) {
    if (!CholeskySolveAvx2(W.data(), static_cast<long>(n), Yz.data(), 5)) return false;
  } else {
    Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(W);
    if (llt.info() != Eigen::Success) return false;
    llt.solveInPlace(Yz);
  }
  const auto Y = Yz.leftCols<4>();
  const auto z = Yz.col(4);
  const Eigen::Matrix4d S = P.transpose() * Y;
  const Eigen::Vector4d sp = S.fullPivLu().solve(P.transpose() * z);
  x->resize(n + 4);
  x->head(n) = z - Y * sp;
  x->tail<4>() = sp;
  return true;
}

// The n x n system without a polynomial (the partition of unity's small residual fits)
// with a positive definite basis: only the lower triangle of W + Lambda is filled (one IMQ
// column per constraint with AVX2) and factored by Cholesky. False when W is not
// numerically positive definite (the caller then falls back to LU).
bool SolveCholeskyNoPoly(const std::vector<Constraint>& cons, const Kernel& kernel,
                         Eigen::VectorXd* x) {
  const size_t n = cons.size();
  Eigen::MatrixXd W(n, n);
  FillLowerTriangle(cons, kernel, 1, W.data());
  Eigen::VectorXd h(n);
  for (size_t i = 0; i < n; ++i) h(i) = cons[i].h;
  Eigen::LLT<Eigen::Ref<Eigen::MatrixXd>, Eigen::Lower> llt(W);
  if (llt.info() != Eigen::Success) return false;
  *x = llt.solve(h);
  return true;
}

// The whole (n + 4) system (n without the polynomial): LU, Cholesky without the
// polynomial, or QR when `lu` is false.
Eigen::VectorXd SolveFull(const std::vector<Constraint>& cons, const Kernel& kernel,
                          const Vector3d& origin, double pscale, int threads, bool lu,
                          bool with_poly) {
  const size_t n = cons.size();
  const size_t m = with_poly ? n + 4 : n;
  Eigen::MatrixXd A(m, m);
  Eigen::VectorXd b(m);
  ParallelFor(n, threads, 64, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      for (size_t j = 0; j < n; ++j) {
        A(j, i) = kernel.Phi((cons[i].p - cons[j].p).squaredNorm());
      }
      A(i, i) += cons[i].lambda;
      b(i) = cons[i].h;
      if (!with_poly) continue;
      const Vector3d q = (cons[i].p - origin) * pscale;
      A(n, i) = 1;
      A(n + 1, i) = q.x();
      A(n + 2, i) = q.y();
      A(n + 3, i) = q.z();
      A(i, n) = 1;
      A(i, n + 1) = q.x();
      A(i, n + 2) = q.y();
      A(i, n + 3) = q.z();
    }
  });
  if (with_poly) {
    A.bottomRightCorner<4, 4>().setZero();
    b.tail<4>().setZero();
  }
  if (!with_poly && lu) {
    // Positive definite kernels (IMQ, Gaussian) + lambda: Cholesky, LU if that fails.
    Eigen::LLT<Eigen::MatrixXd> llt(A);
    if (llt.info() == Eigen::Success) return llt.solve(b);
    return A.partialPivLu().solve(b);
  }
  if (lu) return A.partialPivLu().solve(b);
  return A.fullPivHouseholderQr().solve(b);
}

// Solves the (n + 4) RBF system for `cons` with `kernel`; the polynomial is in
// (x - origin) * pscale. Writes weights into d[offset ..].
absl::Status SolveDense(const std::vector<Constraint>& cons, const Kernel& kernel,
                        const Vector3d& origin, double pscale, int threads, bool lu,
                        RbfImplicit::Impl* impl, LocalFit* fit, bool with_poly = true) {
  const size_t n = cons.size();
  Eigen::VectorXd x;
  const bool positive_definite = kernel.basis != RbfBasis::kThinPlate;
  const bool solved =
      lu && positive_definite &&
      (with_poly ? SolveCholeskySchur(cons, kernel, origin, pscale, threads,
                                      impl->options.mixed_precision, &impl->stats, &x)
                 : SolveCholeskyNoPoly(cons, kernel, &x));
  if (!solved) {
    x = SolveFull(cons, kernel, origin, pscale, threads, lu, with_poly);
  }
  if (!x.allFinite()) return absl::InternalError("RBF system is singular");
  fit->offset = impl->cx.size();
  fit->count = n;
  fit->kernel = kernel;
  fit->origin = origin;
  fit->pscale = pscale;
  for (size_t i = 0; i < n; ++i) {
    impl->cx.push_back(cons[i].p.x());
    impl->cy.push_back(cons[i].p.y());
    impl->cz.push_back(cons[i].p.z());
    impl->d.push_back(x(i));
  }
  for (int k = 0; k < 4; ++k) fit->poly[k] = with_poly ? x(n + k) : 0.0;
  return absl::OkStatus();
}

// Uniform grid over the constraint points for ball queries.
class PointGrid {
 public:
  PointGrid(const std::vector<Constraint>& cons, double lo, double hi, int res)
      : cons_(cons), lo_(lo), res_(res), cell_((hi - lo) / res) {
    std::vector<size_t> cell_of(cons.size());
    start_.assign(static_cast<size_t>(res) * res * res + 1, 0);
    for (size_t i = 0; i < cons.size(); ++i) {
      cell_of[i] = Index(Cell(cons[i].p.x()), Cell(cons[i].p.y()), Cell(cons[i].p.z()));
      ++start_[cell_of[i] + 1];
    }
    for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
    items_.resize(cons.size());
    std::vector<size_t> fill(start_.begin(), start_.end() - 1);
    for (size_t i = 0; i < cons.size(); ++i) items_[fill[cell_of[i]]++] = static_cast<uint32_t>(i);
  }
  // Indices of points within distance r of c (appended to out; cleared first).
  void Query(const Vector3d& c, double r, std::vector<uint32_t>* out) const {
    out->clear();
    const double r2 = r * r;
    int lo[3], hi[3];
    for (int a = 0; a < 3; ++a) {
      lo[a] = Cell(c[a] - r);
      hi[a] = Cell(c[a] + r);
    }
    for (int z = lo[2]; z <= hi[2]; ++z)
      for (int y = lo[1]; y <= hi[1]; ++y)
        for (int x = lo[0]; x <= hi[0]; ++x) {
          const size_t id = Index(x, y, z);
          for (size_t k = start_[id]; k < start_[id + 1]; ++k) {
            const uint32_t i = items_[k];
            if ((cons_[i].p - c).squaredNorm() <= r2) out->push_back(i);
          }
        }
  }

 private:
  int Cell(double v) const {
    const int i = static_cast<int>(std::floor((v - lo_) / cell_));
    return std::clamp(i, 0, res_ - 1);
  }
  size_t Index(int x, int y, int z) const {
    return (static_cast<size_t>(z) * res_ + y) * res_ + x;
  }
  const std::vector<Constraint>& cons_;
  double lo_;
  int res_;
  double cell_;
  std::vector<size_t> start_;
  std::vector<uint32_t> items_;
};

absl::Status ValidateOptions(const RbfOptions& o) {
  auto finite_nonneg = [](double v) { return std::isfinite(v) && v >= 0; };
  if (!finite_nonneg(o.control_radius) || o.control_radius > 100)
    return absl::InvalidArgumentError(
        absl::StrCat("control_radius must be in [0, 100] (0 = auto), got ", o.control_radius));
  if (!finite_nonneg(o.lambda) || o.lambda > 1e6)
    return absl::InvalidArgumentError(absl::StrCat("lambda must be in [0, 1e6], got ", o.lambda));
  if (!std::isfinite(o.lambda_normal) || o.lambda_normal > 1e6)
    return absl::InvalidArgumentError(
        absl::StrCat("lambda_normal must be finite and <= 1e6, got ", o.lambda_normal));
  if (!std::isfinite(o.normal_offset) || o.normal_offset <= 0 || o.normal_offset > 0.5)
    return absl::InvalidArgumentError(
        absl::StrCat("normal_offset must be in (0, 0.5], got ", o.normal_offset));
  if (o.pu_max_points < 4 || o.pu_max_points > 2000)
    return absl::InvalidArgumentError(
        absl::StrCat("pu_max_points must be in [4, 2000], got ", o.pu_max_points));
  if (o.pu_min_points < 4 || o.pu_min_points > 2000)
    return absl::InvalidArgumentError(
        absl::StrCat("pu_min_points must be in [4, 2000], got ", o.pu_min_points));
  if (o.pu_coarse_vertices < 4 || o.pu_coarse_vertices > 20000)
    return absl::InvalidArgumentError(absl::StrCat(
        "pu_coarse_vertices must be in [4, 20000], got ", o.pu_coarse_vertices));
  if (!std::isfinite(o.pu_overlap) || o.pu_overlap < 0.6 || o.pu_overlap > 4)
    return absl::InvalidArgumentError(
        absl::StrCat("pu_overlap must be in [0.6, 4], got ", o.pu_overlap));
  if (!std::isfinite(o.pu_level_ratio) || o.pu_level_ratio < 2 || o.pu_level_ratio > 1e9)
    return absl::InvalidArgumentError(
        absl::StrCat("pu_level_ratio must be in [2, 1e9], got ", o.pu_level_ratio));
  if (o.pu_far_probes != 0 && (o.pu_far_probes < 2 || o.pu_far_probes > 64))
    return absl::InvalidArgumentError(
        absl::StrCat("pu_far_probes must be 0 (off) or in [2, 64], got ", o.pu_far_probes));
  if (!std::isfinite(o.pu_far_distance) || o.pu_far_distance < 0.01 || o.pu_far_distance > 1)
    return absl::InvalidArgumentError(
        absl::StrCat("pu_far_distance must be in [0.01, 1], got ", o.pu_far_distance));
  if (!finite_nonneg(o.pu_far_margin) || o.pu_far_margin > 100)
    return absl::InvalidArgumentError(
        absl::StrCat("pu_far_margin must be in [0, 100], got ", o.pu_far_margin));
  if (!std::isfinite(o.pu_far_value) || o.pu_far_value <= 0 || o.pu_far_value > 100)
    return absl::InvalidArgumentError(
        absl::StrCat("pu_far_value must be in (0, 100], got ", o.pu_far_value));
  if (o.pu_max_depth < 1 || o.pu_max_depth > 16)
    return absl::InvalidArgumentError(
        absl::StrCat("pu_max_depth must be in [1, 16], got ", o.pu_max_depth));
  if (o.threads < 0 || o.threads > 1024)
    return absl::InvalidArgumentError(absl::StrCat("threads must be in [0, 1024], got ", o.threads));
  if (o.max_dense_constraints > 100000)
    return absl::InvalidArgumentError("max_dense_constraints must be <= 100000");
  return absl::OkStatus();
}

struct Centre {
  Vector3d p;
  Vector3d n;  // area-weighted, not normalized
};

// The constraints of a fit: f = 0 at every centre and f = 1 at p - k n (Turk & O'Brien)
// for every centre with a usable normal. (Validating each offset point as Carr et al. do,
// halving k where the part is thinner, was tried: it made the pig's dense fit worse, max
// |f| at the vertices 0.05 -> 0.2, and did not repair dino's.)
std::vector<Constraint> BuildConstraints(const std::vector<Centre>& centres, double offset,
                                         double lambda_s, double lambda_n, size_t* normals) {
  std::vector<Constraint> cons;
  cons.reserve(2 * centres.size());
  for (const Centre& c : centres) cons.push_back({c.p, 0.0, lambda_s});
  *normals = 0;
  for (const Centre& c : centres) {
    const double len = c.n.norm();
    if (!(len > 1e-300) || !std::isfinite(len)) continue;
    cons.push_back({c.p - offset * (c.n / len), 1.0, lambda_n});
    ++*normals;
  }
  return cons;
}

// Voxel-grid decimation of `out` to at most max_vertices centres.
void DecimateCentres(size_t max_vertices, std::vector<Centre>* out) {
    // Voxel-grid decimation: the smallest voxel (bisection on its size) that leaves at most
    // max_vertices occupied voxels; per voxel the vertex nearest its centre (deterministic).
    // The voxels are keyed in an open-addressing table (linear probing, at most half
    // full) reused by the 40 bisection steps: a node-based map allocated a node per
    // vertex and step, most of the fit's time outside the solve on a 1,000-centre mesh.
    size_t slots = 16;
    while (slots < 2 * out->size()) slots *= 2;
    const int shift = 64 - __builtin_ctzll(slots);
    std::vector<uint64_t> slot_key(slots);
    std::vector<size_t> slot_pick(slots);
    std::vector<char> slot_used(slots);
    auto decimate = [&](double cell, std::vector<size_t>* keep) {
      std::fill(slot_used.begin(), slot_used.end(), 0);
      size_t count = 0;
      for (size_t i = 0; i < out->size(); ++i) {
        const Eigen::Array3d q = (((*out)[i].p.array() + 2.0) / cell).floor();
        const Vector3d c = ((q + 0.5) * cell - 2.0).matrix();
        const uint64_t k = (static_cast<uint64_t>(q.x()) << 42) ^
                           (static_cast<uint64_t>(q.y()) << 21) ^ static_cast<uint64_t>(q.z());
        size_t h = static_cast<size_t>((k * 0x9E3779B97F4A7C15ull) >> shift);
        while (slot_used[h] && slot_key[h] != k) h = (h + 1) & (slots - 1);
        if (!slot_used[h]) {
          slot_used[h] = 1;
          slot_key[h] = k;
          slot_pick[h] = i;
          ++count;
        } else if (((*out)[i].p - c).squaredNorm() < ((*out)[slot_pick[h]].p - c).squaredNorm()) {
          slot_pick[h] = i;
        }
      }
      if (keep != nullptr) {
        keep->clear();
        for (size_t h = 0; h < slots; ++h)
          if (slot_used[h]) keep->push_back(slot_pick[h]);
        std::sort(keep->begin(), keep->end());
      }
      return count;
    };
    double lo_cell = 1e-6, hi_cell = 4.0;  // hi: one voxel holds everything
    for (int iter = 0; iter < 40; ++iter) {
      const double mid = std::sqrt(lo_cell * hi_cell);
      if (decimate(mid, nullptr) <= max_vertices) hi_cell = mid; else lo_cell = mid;
    }
    std::vector<size_t> keep;
    decimate(hi_cell, &keep);
    std::vector<Centre> sub;
    sub.reserve(keep.size());
    for (size_t i : keep) sub.push_back((*out)[i]);
    out->swap(sub);
}

// Referenced, deduplicated vertices in frame coordinates with outward normals.
absl::Status PrepareCentres(const mesh::TriangleMesh& mesh, const RbfOptions& o,
                            RbfFrame* frame, std::vector<Centre>* out) {
  const mesh::Bounds b = mesh::ComputeBounds(mesh);
  Vector3d lo(b.min[0], b.min[1], b.min[2]), hi(b.max[0], b.max[1], b.max[2]);
  const double half = 0.5 * (hi - lo).maxCoeff();
  if (!(half > 0) || !std::isfinite(half))
    return absl::InvalidArgumentError("mesh has no extent (all vertices coincide)");
  frame->centre = 0.5 * (lo + hi);
  frame->scale = 1.0 / half;

  const size_t nv = mesh.vertices.size();
  std::vector<Vector3d> normal(nv, Vector3d::Zero());
  std::vector<char> used(nv, 0);
  double volume = 0;
  auto V = [&](uint32_t i) {
    return frame->ToFrame(Vector3d(mesh.vertices[i][0], mesh.vertices[i][1], mesh.vertices[i][2]));
  };
  for (const auto& f : mesh.faces) {
    const Vector3d a = V(f[0]), bb = V(f[1]), c = V(f[2]);
    const Vector3d cr = (bb - a).cross(c - a);
    volume += a.dot(bb.cross(c));
    for (uint32_t i : f) {
      normal[i] += cr;
      used[i] = 1;
    }
  }
  const double sign = volume < 0 ? -1.0 : 1.0;
  // Merge coincident vertices (seams, duplicated OFF vertices).
  std::unordered_map<uint64_t, std::vector<size_t>> buckets;
  auto key = [](const mesh::Vec3& v) {
    uint64_t h = 1469598103934665603ull;
    for (float x : v) {
      uint32_t bits;
      const float y = x == 0.0f ? 0.0f : x;  // -0 == 0
      std::memcpy(&bits, &y, 4);
      h = (h ^ bits) * 1099511628211ull;
    }
    return h;
  };
  out->clear();
  for (size_t i = 0; i < nv; ++i) {
    if (!used[i]) continue;
    auto& bucket = buckets[key(mesh.vertices[i])];
    bool merged = false;
    for (size_t k : bucket) {
      if ((*out)[k].p == V(static_cast<uint32_t>(i))) {
        (*out)[k].n += sign * normal[i];
        merged = true;
        break;
      }
    }
    if (merged) continue;
    bucket.push_back(out->size());
    out->push_back({V(static_cast<uint32_t>(i)), sign * normal[i]});
  }
  if (o.max_vertices > 0 && out->size() > o.max_vertices) DecimateCentres(o.max_vertices, out);
  if (out->size() < 4)
    return absl::InvalidArgumentError(
        absl::StrCat("mesh has ", out->size(), " distinct vertices; an RBF fit needs at least 4"));
  return absl::OkStatus();
}

// True when every edge of `mesh` (vertices identified by position, so that seams count
// as joined) is shared by at least two faces: a closed surface, whose winding number is 0
// or 1 away from it.
bool IsClosed(const mesh::TriangleMesh& mesh) {
  const mesh::SurfaceTopology t = mesh::ComputeSurfaceTopology(mesh, mesh::VertexIdentity::kPosition);
  return t.faces > 0 && t.boundary_loops == 0;
}

// A point far from the data whose side (inside / outside) the winding number tells.
struct FarProbe {
  Vector3d p;
  bool inside;
};

// Lattice points over the frame box [-1.2, 1.2]^3 (`per_axis` per axis) at least `distance`
// (frame units) from every centre, with their side by the generalized winding number of
// the oriented centres: the centres are summed into voxels of a third of `distance` (area
// vector and area-weighted position; each centre's n is 6x its share of the surface's area
// vector), and each voxel acts as one dipole, accurate at three voxels and more. Probes
// whose winding number is between 0.2 and 0.8 (open meshes, near holes) are not used.
std::vector<FarProbe> FarFieldProbes(const std::vector<Centre>& centres, int per_axis,
                                     double distance) {
  const double cell = distance / 3;
  struct Cell {
    Vector3d area = Vector3d::Zero();  // sum of the centres' area vectors
    Vector3d sum_p = Vector3d::Zero();
    size_t count = 0;
  };
  std::unordered_map<uint64_t, Cell> cells;
  for (const Centre& c : centres) {
    const Eigen::Array3d q = ((c.p.array() + 2.0) / cell).floor();
    const uint64_t k = (static_cast<uint64_t>(q.x()) << 42) ^ (static_cast<uint64_t>(q.y()) << 21) ^
                       static_cast<uint64_t>(q.z());
    Cell& cl = cells[k];
    cl.area += c.n / 6.0;
    cl.sum_p += c.p;
    ++cl.count;
  }
  std::vector<Vector3d> cp, ca;
  cp.reserve(cells.size());
  ca.reserve(cells.size());
  for (const auto& [k, cl] : cells) {
    cp.push_back(cl.sum_p / static_cast<double>(cl.count));
    ca.push_back(cl.area);
  }
  // A cell's mean lies in the cell, so a probe `distance` from every mean is at least
  // distance - sqrt(3) cell = 0.42 distance from every centre.
  std::vector<FarProbe> out;
  const double lo = -1.2, step = 2.4 / (per_axis - 1);
  const double d2 = distance * distance;
  for (int z = 0; z < per_axis; ++z)
    for (int y = 0; y < per_axis; ++y)
      for (int x = 0; x < per_axis; ++x) {
        const Vector3d q(lo + x * step, lo + y * step, lo + z * step);
        double w = 0;
        bool near = false;
        for (size_t i = 0; i < cp.size() && !near; ++i) {
          const Vector3d r = cp[i] - q;
          const double r2 = r.squaredNorm();
          near = r2 < d2;
          w += ca[i].dot(r) / (r2 * std::sqrt(r2));
        }
        if (near) continue;
        w /= 4 * M_PI;
        if (w > 0.2 && w < 0.8) continue;
        out.push_back({q, w >= 0.8});
      }
  return out;
}

// One partition-of-unity level fitted to the residuals cons[i].h: an octree split until no
// cell holds more than pu_max_points constraints (empty children are not created); every
// leaf's support ball gets a local fit. The local fits' centres are appended to impl's
// arrays. Progress runs from p0 to p1.
absl::Status FitPuLevel(const std::vector<Constraint>& cons, const RbfOptions& options,
                        double c_user, int threads, const ProgressFn& progress, double p0,
                        double p1, RbfImplicit::Impl* impl, PuLevel* level, size_t* total_out,
                        size_t* max_block) {
  const int grid_res = std::clamp(static_cast<int>(std::cbrt(cons.size() / 4.0)), 4, 160);
  PointGrid grid(cons, -1.0 - 2 * options.normal_offset, 1.0 + 2 * options.normal_offset, grid_res);
  struct Pending {
    int node;
    int depth;
    std::vector<uint32_t> idx;
  };
  std::vector<Pending> stack;
  {
    Pending root{0, 0, {}};
    root.idx.resize(cons.size());
    for (size_t i = 0; i < cons.size(); ++i) root.idx[i] = static_cast<uint32_t>(i);
    stack.push_back(std::move(root));
  }
  level->nodes.push_back(Node{});
  level->nodes[0].half = 1.5;
  std::vector<std::vector<uint32_t>> leaf_points;
  std::vector<double> leaf_radius;
  std::vector<int> leaf_node;
  std::vector<uint32_t> buf;
  while (!stack.empty()) {
    Pending pnd = std::move(stack.back());
    stack.pop_back();
    const Vector3d centre = level->nodes[pnd.node].centre;
    const double half = level->nodes[pnd.node].half;
    // A cell with few enough constraints becomes a leaf. Its ball hugs the cell's data:
    // centred at its constraints' centroid, radius pu_overlap x their spread (at least a
    // tenth of the cell), grown to pu_min_points. A cell whose few constraints are spread
    // apart (e.g. on two sides of an empty region) would get a ball holding far more
    // constraints than the leaves around it: an ill-conditioned local system that
    // extrapolates wildly towards its rim, and an O(n^3) solve that dominated the fit
    // (one 4,872-constraint ball on the subdivided armadillo). Such a cell is split.
    bool split = static_cast<int>(pnd.idx.size()) > options.pu_max_points;
    Vector3d ctr = Vector3d::Zero();
    double radius = 0;
    // The ball around the cell's constraints (centroid, pu_overlap x their spread, at
    // least a tenth of the cell) and the constraints it holds, into `buf`.
    const auto data_ball = [&] {
      ctr.setZero();
      for (uint32_t i : pnd.idx) ctr += cons[i].p;
      ctr /= static_cast<double>(pnd.idx.size());
      double spread = 0.1 * half;
      for (uint32_t i : pnd.idx) spread = std::max(spread, (cons[i].p - ctr).norm());
      radius = options.pu_overlap * spread;
      grid.Query(ctr, radius, &buf);
    };
    if (!split) {
      data_ball();
      for (int grow = 0; static_cast<int>(buf.size()) < options.pu_min_points &&
                         buf.size() < cons.size() && grow < 60;
           ++grow) {
        radius *= 1.2;
        grid.Query(ctr, radius, &buf);
      }
      split = pnd.idx.size() > 1 && buf.size() > kMaxBallFactor * std::max(options.pu_max_points,
                                                                           options.pu_min_points);
    }
    if (split && pnd.depth < options.pu_max_depth) {
      std::array<std::vector<uint32_t>, 8> parts;
      for (uint32_t i : pnd.idx) {
        const Vector3d& p = cons[i].p;
        const int oct = (p.x() > centre.x() ? 1 : 0) | (p.y() > centre.y() ? 2 : 0) |
                        (p.z() > centre.z() ? 4 : 0);
        parts[oct].push_back(i);
      }
      const int first = static_cast<int>(level->nodes.size());
      int count = 0;
      for (int c = 0; c < 8; ++c) {
        if (parts[c].empty()) continue;
        Node child;
        child.half = half / 2;
        child.centre = centre + Vector3d((c & 1) ? half / 2 : -half / 2,
                                         (c & 2) ? half / 2 : -half / 2,
                                         (c & 4) ? half / 2 : -half / 2);
        level->nodes.push_back(child);
        stack.push_back({first + count, pnd.depth + 1, std::move(parts[c])});
        ++count;
      }
      level->nodes[pnd.node].first_child = first;
      level->nodes[pnd.node].child_count = count;
      continue;
    }
    if (split) data_ball();  // at pu_max_depth: the ball of all the cell's constraints
    level->nodes[pnd.node].centre = ctr;
    level->nodes[pnd.node].leaf = static_cast<int>(leaf_points.size());
    leaf_points.push_back(buf);
    leaf_radius.push_back(radius);
    leaf_node.push_back(pnd.node);
  }
  if (absl::Status s = ReportProgress(progress, p0, "rbf: local fits"); !s.ok()) return s;
  const size_t leaves = leaf_points.size();
  // Residual fits of the decaying bases carry no polynomial (it would extrapolate the
  // residual's slope deep into the ball); thin plate splines need theirs.
  const bool local_poly = options.basis == RbfBasis::kThinPlate;
  std::vector<RbfImplicit::Impl> parts(leaves);  // per-leaf centre storage, merged below
  std::vector<LocalFit> fits(leaves);
  std::atomic<size_t> done{0};
  std::atomic<bool> cancel{false};
  std::atomic<bool> failed{false};
  const int t = ResolveThreads(threads);
  std::atomic<bool> finished{false};
  std::thread runner([&] {
    ParallelFor(leaves, t, 16, [&](size_t begin, size_t end) {
      std::vector<Constraint> local;
      for (size_t l = begin; l < end; ++l) {
        if (cancel.load() || failed.load()) return;
        local.clear();
        for (uint32_t i : leaf_points[l]) local.push_back(cons[i]);
        const Vector3d bc = level->nodes[leaf_node[l]].centre;
        const double R = leaf_radius[l];
        const double c = options.control_radius > 0 ? options.control_radius
                                                     : std::min(c_user, 0.5 * R);
        Kernel kernel = MakeKernel(options.basis, c);
        absl::Status s = SolveDense(local, kernel, bc, 1.0 / R, 1, true, &parts[l], &fits[l], local_poly);
        if (!s.ok()) {
          // Retry with a stronger regularization and a rank-revealing solver.
          for (auto& k : local) k.lambda += 1e-4;
          parts[l].cx.clear();
          parts[l].cy.clear();
          parts[l].cz.clear();
          parts[l].d.clear();
          s = SolveDense(local, kernel, bc, 1.0 / R, 1, false, &parts[l], &fits[l], local_poly);
        }
        if (!s.ok()) {
          failed.store(true);
          return;
        }
        fits[l].ball_centre = bc;
        fits[l].radius = R;
        done.fetch_add(1);
      }
    });
    finished.store(true);
  });
  while (!finished.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    if (progress && !cancel.load() &&
        !progress(p0 + (p1 - p0) * done.load() / std::max<size_t>(leaves, 1), "rbf: local fits"))
      cancel.store(true);
  }
  runner.join();
  if (cancel.load()) return absl::CancelledError("cancelled during rbf: local fits");
  if (failed.load()) return absl::InternalError("partition of unity: a local RBF system is singular");
  // Merge the per-leaf centres.
  size_t total = 0;
  for (const auto& p : parts) total += p.cx.size();
  impl->cx.reserve(impl->cx.size() + total);
  impl->cy.reserve(impl->cy.size() + total);
  impl->cz.reserve(impl->cz.size() + total);
  impl->d.reserve(impl->d.size() + total);
  for (size_t l = 0; l < leaves; ++l) {
    fits[l].offset = impl->cx.size();
    impl->cx.insert(impl->cx.end(), parts[l].cx.begin(), parts[l].cx.end());
    impl->cy.insert(impl->cy.end(), parts[l].cy.begin(), parts[l].cy.end());
    impl->cz.insert(impl->cz.end(), parts[l].cz.begin(), parts[l].cz.end());
    impl->d.insert(impl->d.end(), parts[l].d.begin(), parts[l].d.end());
  }
  level->fits = std::move(fits);
  // Bounds of the support balls per subtree (children have larger indices than parents).
  for (int n = static_cast<int>(level->nodes.size()) - 1; n >= 0; --n) {
    Node& node = level->nodes[n];
    if (node.first_child < 0) {
      const LocalFit& f = level->fits[node.leaf];
      node.box_min = (f.ball_centre.array() - f.radius).cast<float>();
      node.box_max = (f.ball_centre.array() + f.radius).cast<float>();
    } else {
      node.box_min = Eigen::Vector3f::Constant(1e30f);
      node.box_max = Eigen::Vector3f::Constant(-1e30f);
      for (int c = 0; c < node.child_count; ++c) {
        node.box_min = node.box_min.cwiseMin(level->nodes[node.first_child + c].box_min);
        node.box_max = node.box_max.cwiseMax(level->nodes[node.first_child + c].box_max);
      }
    }
  }
  *total_out = total;
  *max_block = 0;
  for (const LocalFit& f : level->fits) *max_block = std::max(*max_block, f.count);
  return absl::OkStatus();
}

}  // namespace

const char* RbfBasisName(RbfBasis basis) {
  switch (basis) {
    case RbfBasis::kThinPlate:
      return "tps";
    case RbfBasis::kGaussian:
      return "gaussian";
    case RbfBasis::kInverseMultiquadric:
      return "imq";
  }
  return "?";
}

const char* RbfSolverName(RbfSolver solver) {
  switch (solver) {
    case RbfSolver::kAuto:
      return "auto";
    case RbfSolver::kDense:
      return "dense";
    case RbfSolver::kPartitionOfUnity:
      return "pu";
  }
  return "?";
}

absl::StatusOr<RbfBasis> ParseRbfBasis(const std::string& name) {
  const std::string n = absl::AsciiStrToLower(name);
  if (n == "tps" || n == "thinplate" || n == "thin_plate") return RbfBasis::kThinPlate;
  if (n == "gaussian") return RbfBasis::kGaussian;
  if (n == "imq" || n == "inverse_multiquadric") return RbfBasis::kInverseMultiquadric;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown RBF basis '", name, "' (expected tps, gaussian or imq)"));
}

absl::StatusOr<RbfSolver> ParseRbfSolver(const std::string& name) {
  const std::string n = absl::AsciiStrToLower(name);
  if (n == "auto") return RbfSolver::kAuto;
  if (n == "dense") return RbfSolver::kDense;
  if (n == "pu" || n == "scalable" || n == "partition_of_unity") return RbfSolver::kPartitionOfUnity;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown RBF solver '", name, "' (expected auto, dense or pu)"));
}

RbfImplicit::RbfImplicit() : impl_(std::make_shared<Impl>()) {}

double RbfImplicit::Value(const Eigen::Vector3d& p) const {
  return impl_->EvalFrame(impl_->frame.ToFrame(p), nullptr);
}

Eigen::Vector3d RbfImplicit::Gradient(const Eigen::Vector3d& p) const {
  Vector3d g;
  impl_->EvalFrame(impl_->frame.ToFrame(p), &g);
  return g * impl_->frame.scale;
}

double RbfImplicit::ValueAndGradient(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const {
  const double f = impl_->EvalFrame(impl_->frame.ToFrame(p), gradient);
  if (gradient) *gradient *= impl_->frame.scale;
  return f;
}

void RbfImplicit::Evaluate(const std::vector<Eigen::Vector3d>& points, std::vector<double>* values,
                           std::vector<Eigen::Vector3d>* gradients, int threads) const {
  if (values) values->resize(points.size());
  if (gradients) gradients->resize(points.size());
  if (threads <= 0) threads = impl_->options.threads;
  const Impl& impl = *impl_;
  ParallelFor(points.size(), threads, 256, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      Vector3d g;
      const double f = impl.EvalFrame(impl.frame.ToFrame(points[i]), gradients ? &g : nullptr);
      if (values) (*values)[i] = f;
      if (gradients) (*gradients)[i] = g * impl.frame.scale;
    }
  });
}

const RbfFrame& RbfImplicit::frame() const { return impl_->frame; }
const RbfFitStats& RbfImplicit::stats() const { return impl_->stats; }
const RbfOptions& RbfImplicit::options() const { return impl_->options; }

absl::StatusOr<RbfImplicit> RbfImplicit::FitOnce(const mesh::TriangleMesh& mesh,
                                                 const RbfOptions& options,
                                                 const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  const double cpu0 = CpuSeconds();
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  if (absl::Status s = ValidateOptions(options); !s.ok()) return s;
  if (absl::Status s = ReportProgress(progress, 0.0, "rbf: constraints"); !s.ok()) return s;

  auto impl = std::make_shared<RbfImplicit::Impl>();
  impl->options = options;
  std::vector<Centre> centres;
  if (absl::Status s = PrepareCentres(mesh, options, &impl->frame, &centres); !s.ok()) return s;

  const double lambda_s = options.lambda;
  const double lambda_n = options.lambda_normal < 0 ? options.lambda : options.lambda_normal;
  size_t normals = 0;
  std::vector<Constraint> cons =
      BuildConstraints(centres, options.normal_offset, lambda_s, lambda_n, &normals);
  if (normals == 0) return absl::InvalidArgumentError("mesh has no vertex with a usable normal");
  const size_t surface_count = centres.size();

  RbfSolver solver = options.solver;
  if (solver == RbfSolver::kAuto)
    solver = cons.size() <= options.dense_threshold ? RbfSolver::kDense
                                                    : RbfSolver::kPartitionOfUnity;
  const double c_user = options.control_radius > 0 ? options.control_radius : 0.1;
  RbfFitStats& st = impl->stats;
  st.solver = solver;
  st.vertices_used = centres.size();
  st.normal_constraints = normals;
  st.constraints = cons.size();
  const int threads = options.threads;

  if (solver == RbfSolver::kDense) {
    if (cons.size() > options.max_dense_constraints)
      return absl::ResourceExhaustedError(absl::StrCat(
          "dense RBF solve limited to ", options.max_dense_constraints, " constraints, mesh gives ",
          cons.size(), "; use the partition-of-unity solver or max_vertices"));
    if (absl::Status s = ReportProgress(progress, 0.05, "rbf: dense solve"); !s.ok()) return s;
    LocalFit fit;
    const Kernel kernel = MakeKernel(options.basis, c_user);
    if (absl::Status s = SolveDense(cons, kernel, Vector3d::Zero(), 1.0, threads, true, impl.get(), &fit);
        !s.ok())
      return s;
    impl->fits.push_back(fit);
    st.blocks = 1;
    st.mean_block_size = static_cast<double>(cons.size());
    st.control_radius = c_user;
  } else {
    impl->pu = true;
    if (absl::Status s = ReportProgress(progress, 0.02, "rbf: coarse fit"); !s.ok()) return s;
    // 1. The coarse level: the paper's dense fit on a voxel-decimated subset of the vertices
    //    gives the field everywhere (interior, far field).
    std::vector<Centre> coarse_centres = centres;
    if (coarse_centres.size() > options.pu_coarse_vertices)
      DecimateCentres(options.pu_coarse_vertices, &coarse_centres);
    size_t coarse_normals = 0;
    const std::vector<Constraint> coarse_cons = BuildConstraints(
        coarse_centres, options.normal_offset, lambda_s, lambda_n, &coarse_normals);
    std::vector<Constraint> coarse_all = coarse_cons;
    if (absl::Status s = SolveDense(coarse_all, MakeKernel(options.basis, c_user), Vector3d::Zero(),
                                    1.0, threads, true, impl.get(), &impl->coarse);
        !s.ok())
      return s;
    // 1b. The coarse fit alone decides the field away from the data, where nothing
    //     constrains it: its degree-one polynomial can rise through zero towards a corner
    //     of the frame, or an interior region can dip below it. Probes on a lattice over
    //     the frame that lie far from every vertex get their side from the winding number
    //     of the oriented vertices; where the coarse field has the wrong sign (or is within
    //     a margin of zero) there, a constraint of the right sign is added and the coarse
    //     level refitted (a few rounds, only where needed: fits that are already right
    //     stay bit-identical).
    if (options.pu_far_probes > 0 && IsClosed(mesh)) {
      const std::vector<FarProbe> probes =
          FarFieldProbes(centres, options.pu_far_probes, options.pu_far_distance);
      std::vector<char> constrained(probes.size(), 0);
      // The unchecked fit, kept in case the check does not converge.
      const LocalFit plain_fit = impl->coarse;
      const std::vector<double> plain_x = impl->cx, plain_y = impl->cy, plain_z = impl->cz,
                                plain_d = impl->d;
      bool converged = false;
      for (int round = 0; round <= 4; ++round) {
        std::vector<double> f0(probes.size());
        ParallelFor(probes.size(), threads, 64, [&](size_t begin, size_t end) {
          for (size_t i = begin; i < end; ++i) f0[i] = impl->EvalFit(impl->coarse, probes[i].p, nullptr);
        });
        size_t added = 0;
        for (size_t i = 0; i < probes.size(); ++i) {
          const double want = probes[i].inside ? 1.0 : -1.0;
          if (constrained[i] || want * f0[i] >= options.pu_far_margin) continue;
          constrained[i] = 1;
          coarse_all.push_back({probes[i].p, options.pu_far_value * want, lambda_s});
          ++added;
        }
        if (added == 0) {
          converged = true;
          break;
        }
        if (round == 4) break;
        impl->cx.clear();
        impl->cy.clear();
        impl->cz.clear();
        impl->d.clear();
        if (absl::Status s = SolveDense(coarse_all, MakeKernel(options.basis, c_user),
                                        Vector3d::Zero(), 1.0, threads, true, impl.get(),
                                        &impl->coarse);
            !s.ok())
          return s;
        st.far_constraints += added;
      }
      // A far field that a few constraints cannot make consistent with the winding number
      // (seen on open meshes, whose field leaks through the holes, and on meshes with
      // inconsistent orientation) is left as it was: there the added constraints only
      // fought the surface constraints and moved the zero level farther off.
      if (!converged) {
        impl->coarse = plain_fit;
        impl->cx = plain_x;
        impl->cy = plain_y;
        impl->cz = plain_z;
        impl->d = plain_d;
        coarse_all = coarse_cons;
        st.far_constraints = 0;
      }
    }
    st.coarse_constraints = coarse_all.size();
    if (absl::Status s = ReportProgress(progress, 0.1, "rbf: octree"); !s.ok()) return s;
    // 2. Residual levels, coarse to fine. Level k fits, on a voxel-decimated subset of the
    //    vertices (all of them at the last level), the residuals of the coarse fit and of
    //    the levels before it. The subsets grow by at most pu_level_ratio per level: a
    //    level's support balls scale with its vertex spacing and reach only a few spacings
    //    off the surface, so where the field below it has its zero level farther off than
    //    that (the coarse fit's can be 1.5 % of the diagonal away on a 100k-vertex mesh),
    //    the fine level alone would leave a piece of that zero level standing.
    const double vertex_ratio =
        static_cast<double>(centres.size()) / static_cast<double>(coarse_centres.size());
    const int level_count =
        vertex_ratio <= 1.0
            ? 1
            : std::max(1, static_cast<int>(std::ceil(std::log(vertex_ratio) /
                                                         std::log(options.pu_level_ratio) -
                                                     1e-9)));
    const double step = std::pow(vertex_ratio, 1.0 / level_count);
    std::vector<std::vector<Constraint>> level_cons(level_count);
    double weight_total = 0;
    for (int l = 0; l + 1 < level_count; ++l) {
      std::vector<Centre> subset = centres;
      DecimateCentres(static_cast<size_t>(std::llround(coarse_centres.size() * std::pow(step, l + 1))),
                      &subset);
      size_t level_normals = 0;
      level_cons[l] = BuildConstraints(subset, options.normal_offset, lambda_s, lambda_n, &level_normals);
      weight_total += static_cast<double>(level_cons[l].size());
    }
    weight_total += static_cast<double>(cons.size());
    size_t blocks = 0, level_centres = 0;
    double progress_at = 0.15;
    impl->levels.reserve(level_count);
    for (int l = 0; l < level_count; ++l) {
      std::vector<Constraint>& lc = l + 1 < level_count ? level_cons[l] : cons;
      {
        std::vector<double> r(lc.size());
        const RbfImplicit::Impl& im = *impl;
        ParallelFor(lc.size(), threads, 256, [&](size_t begin, size_t end) {
          for (size_t i = begin; i < end; ++i) r[i] = im.EvalFrame(lc[i].p, nullptr, l);
        });
        for (size_t i = 0; i < lc.size(); ++i) lc[i].h -= r[i];
      }
      const double progress_to = progress_at + 0.75 * static_cast<double>(lc.size()) / weight_total;
      PuLevel level;
      size_t level_total = 0, level_max = 0;
      if (absl::Status s = FitPuLevel(lc, options, c_user, threads, progress, progress_at,
                                      progress_to, impl.get(), &level, &level_total, &level_max);
          !s.ok())
        return s;
      progress_at = progress_to;
      blocks += level.fits.size();
      level_centres += level_total;
      st.max_block_size = std::max(st.max_block_size, level_max);
      impl->levels.push_back(std::move(level));
    }
    // Restore the constraint targets for the residual statistics below.
    for (size_t i = 0; i < cons.size(); ++i) cons[i].h = i < surface_count ? 0.0 : 1.0;
    st.blocks = blocks;
    st.levels = impl->levels.size();
    st.mean_block_size = static_cast<double>(level_centres) / std::max<size_t>(blocks, 1);
    st.control_radius = c_user;
  }

  if (absl::Status s = ReportProgress(progress, 0.92, "rbf: residuals"); !s.ok()) return s;
  // Residuals at the constraints.
  RbfImplicit result;
  result.impl_ = impl;
  std::vector<Vector3d> pts(cons.size());
  for (size_t i = 0; i < cons.size(); ++i) pts[i] = impl->frame.ToWorld(cons[i].p);
  std::vector<double> vals;
  result.Evaluate(pts, &vals, nullptr, threads);
  double mx = 0, ss = 0, sn = 0;
  for (size_t i = 0; i < surface_count; ++i) {
    mx = std::max(mx, std::abs(vals[i]));
    ss += vals[i] * vals[i];
  }
  for (size_t i = surface_count; i < cons.size(); ++i) sn += vals[i];
  // `impl` is still uniquely shared with `result`; finish the stats in place.
  RbfFitStats& stats = impl->stats;
  stats.max_abs_surface_value = mx;
  stats.rms_surface_value = std::sqrt(ss / std::max<size_t>(surface_count, 1));
  stats.mean_normal_value = sn / std::max<size_t>(normals, 1);
  stats.fit_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stats.fit_cpu_seconds = CpuSeconds() - cpu0;
  if (absl::Status s = ReportProgress(progress, 1.0, "rbf: done"); !s.ok()) return s;
  return result;
}

namespace internal {

int BestImqPath() { return CpuHasAvx512() ? 2 : CpuHasAvx2Fma() ? 1 : 0; }

double SumImqPath(int path, double c2, const double* cx, const double* cy, const double* cz,
                  const double* d, size_t n, const Eigen::Vector3d& x, Eigen::Vector3d* grad) {
  path = std::min(path, BestImqPath());
  if (path == 2) return SumImqAvx512(c2, cx, cy, cz, d, n, x, grad);
  if (path == 1) return SumImqAvx2(c2, cx, cy, cz, d, n, x, grad);
  double f = 0, g[3] = {0, 0, 0};
  AddImqScalar(c2, cx, cy, cz, d, n, x, grad != nullptr, &f, g);
  if (grad != nullptr) *grad = Eigen::Vector3d(g[0], g[1], g[2]);
  return f;
}

}  // namespace internal

absl::StatusOr<RbfImplicit> FitRbf(const mesh::TriangleMesh& mesh, const RbfOptions& options,
                                   const ProgressFn& progress) {
  absl::StatusOr<RbfImplicit> fit = RbfImplicit::FitOnce(mesh, options, progress);
  if (!fit.ok() || fit->stats().solver != RbfSolver::kDense ||
      fit->stats().rms_surface_value <= kDenseFitMaxRms) {
    return fit;
  }
  // A dense solve that does not reproduce its own constraints (seen on dense samplings with
  // the smooth IMQ basis, where the system is numerically rank deficient whatever lambda)
  // is never returned as if it were a surface.
  const double rms = fit->stats().rms_surface_value;
  if (options.solver == RbfSolver::kDense) {
    return absl::FailedPreconditionError(absl::StrCat(
        "the dense RBF solve is numerically singular on this mesh (RMS |f| at the vertices ",
        rms, ", want <= ", kDenseFitMaxRms, "); use the partition-of-unity solver"));
  }
  RbfOptions pu = options;
  pu.solver = RbfSolver::kPartitionOfUnity;
  return RbfImplicit::FitOnce(mesh, pu, progress);
}

}  // namespace lightbone::implicit
