#include "common/implicit/rbf.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include <Eigen/Cholesky>
#include <Eigen/LU>

#include "common/implicit/cholesky_avx2.h"
#include "common/implicit/marching_cubes.h"
#include "common/implicit/sampling.h"
#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/unit/implicit/geometry_util.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::implicit {
namespace {

using Eigen::Vector3d;
using testing_util::DistanceToMesh;
using testing_util::V;
using testing_util::WindingNumber;

mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

// Random points of the mesh's bounding box at least `min_dist` (world) from the surface,
// with their inside/outside truth from the winding number.
struct Probe {
  Vector3d p;
  bool inside;
};
std::vector<Probe> BoxProbes(const mesh::TriangleMesh& m, int count, double min_dist, double max_dist,
                             unsigned seed) {
  const mesh::Bounds b = mesh::ComputeBounds(m);
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<Probe> out;
  for (int tries = 0; static_cast<int>(out.size()) < count && tries < count * 200; ++tries) {
    Vector3d p;
    for (int a = 0; a < 3; ++a) p[a] = b.min[a] + u(rng) * (b.max[a] - b.min[a]);
    const double d = DistanceToMesh(m, p);
    if (d < min_dist || d > max_dist) continue;
    out.push_back({p, WindingNumber(m, p) > 0.5});
  }
  return out;
}

double FrameUnit(const RbfImplicit& f) { return 1.0 / f.frame().scale; }

TEST(RbfTest, DensePigInterpolatesAndSignsInsidePositive) {
  const mesh::TriangleMesh pig = Load("pig.off");
  RbfOptions o;
  o.solver = RbfSolver::kDense;
  auto fit = FitRbf(pig, o);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_EQ(fit->stats().solver, RbfSolver::kDense);
  EXPECT_EQ(fit->stats().constraints, fit->stats().vertices_used + fit->stats().normal_constraints);
  // h = 0 at the vertices, h = 1 at the normal constraints, up to the regularization
  // (lambda = 1e-4 against w(0) = 1/c = 10 leaves residuals below a tenth of h).
  EXPECT_LT(fit->stats().max_abs_surface_value, 0.1);
  EXPECT_NEAR(fit->stats().mean_normal_value, 1.0, 0.05);
  for (size_t i = 0; i < pig.vertices.size(); i += 7) {
    EXPECT_LT(std::abs(fit->Value(V(pig, static_cast<uint32_t>(i)))), 0.1) << "vertex " << i;
  }
  // Near the surface (between 0.5% and 3% of the frame from it) the sign follows the
  // winding-number truth: f > 0 inside, f < 0 outside.
  const double unit = FrameUnit(*fit);
  const auto probes = BoxProbes(pig, 300, 0.005 * unit, 0.03 * unit, 1);
  ASSERT_GT(probes.size(), 200u);
  int agree = 0;
  for (const Probe& q : probes) agree += (fit->Value(q.p) > 0) == q.inside;
  // The coarse pig (468 vertices) has long triangles the RBF surface bulges across; a few
  // probes close to those fall on the wrong side.
  EXPECT_GE(agree, static_cast<int>(0.93 * probes.size())) << agree << "/" << probes.size();
}

TEST(RbfTest, EveryBasisSeparatesInsideFromOutsideOnHand) {
  const mesh::TriangleMesh hand = Load("hand.off");
  for (RbfBasis basis : {RbfBasis::kThinPlate, RbfBasis::kGaussian, RbfBasis::kInverseMultiquadric}) {
    RbfOptions o;
    o.basis = basis;
    o.solver = RbfSolver::kDense;
    auto fit = FitRbf(hand, o);
    ASSERT_TRUE(fit.ok()) << RbfBasisName(basis) << ": " << fit.status();
    EXPECT_LT(fit->stats().rms_surface_value, 0.05) << RbfBasisName(basis);
    const double unit = FrameUnit(*fit);
    const auto probes = BoxProbes(hand, 150, 0.01 * unit, 0.03 * unit, 2);
    int agree = 0;
    for (const Probe& q : probes) agree += (fit->Value(q.p) > 0) == q.inside;
    // Gaussian, the most local basis, leaves the most probes between fingers on the wrong
    // side; >= 90% for every basis.
    EXPECT_GE(agree, static_cast<int>(0.90 * probes.size()))
        << RbfBasisName(basis) << " " << agree << "/" << probes.size();
  }
}

// Central differences of Value against Gradient, for both solvers and every basis.
void CheckGradient(const RbfImplicit& f, const mesh::TriangleMesh& m, const char* what) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-0.9, 0.9);
  const double h = 1e-5 / f.frame().scale;
  int checked = 0;
  for (int i = 0; i < 60; ++i) {
    // Points near vertices (where the field varies most) and in the box.
    Vector3d p = (i % 2 == 0) ? V(m, static_cast<uint32_t>((i * 37) % m.vertices.size())) +
                                    Vector3d(u(rng), u(rng), u(rng)) * 0.03 / f.frame().scale
                              : f.frame().ToWorld(Vector3d(u(rng), u(rng), u(rng)));
    const Vector3d g = f.Gradient(p);
    Vector3d fd;
    for (int a = 0; a < 3; ++a) {
      Vector3d e = Vector3d::Zero();
      e[a] = h;
      fd[a] = (f.Value(p + e) - f.Value(p - e)) / (2 * h);
    }
    EXPECT_LT((g - fd).norm(), 1e-4 * std::max(1.0, g.norm())) << what << " at " << p.transpose();
    Vector3d g2;
    EXPECT_NEAR(f.ValueAndGradient(p, &g2), f.Value(p), 1e-9 * std::max(1.0, std::abs(f.Value(p))));
    EXPECT_LT((g2 - g).norm(), 1e-9 * std::max(1.0, g.norm()));
    ++checked;
  }
  EXPECT_EQ(checked, 60);
}

TEST(RbfTest, GradientMatchesFiniteDifferences) {
  const mesh::TriangleMesh hand = Load("pig.off");
  for (RbfSolver solver : {RbfSolver::kDense, RbfSolver::kPartitionOfUnity}) {
    for (RbfBasis basis : {RbfBasis::kThinPlate, RbfBasis::kGaussian, RbfBasis::kInverseMultiquadric}) {
      RbfOptions o;
      o.basis = basis;
      o.solver = solver;
      auto fit = FitRbf(hand, o);
      ASSERT_TRUE(fit.ok()) << fit.status();
      CheckGradient(*fit, hand,
                    (std::string(RbfSolverName(solver)) + "/" + RbfBasisName(basis)).c_str());
    }
  }
}

TEST(RbfTest, PartitionOfUnityAgreesWithDenseNearTheSurface) {
  const mesh::TriangleMesh hand = Load("hand.off");
  RbfOptions dense_o;
  dense_o.solver = RbfSolver::kDense;
  RbfOptions pu_o;
  pu_o.solver = RbfSolver::kPartitionOfUnity;
  auto dense = FitRbf(hand, dense_o);
  auto pu = FitRbf(hand, pu_o);
  ASSERT_TRUE(dense.ok() && pu.ok());
  EXPECT_EQ(pu->stats().solver, RbfSolver::kPartitionOfUnity);
  EXPECT_GT(pu->stats().blocks, 8u);
  EXPECT_LT(pu->stats().max_abs_surface_value, 0.05);
  EXPECT_NEAR(pu->stats().mean_normal_value, 1.0, 0.05);
  // Both zero sets lie on the mesh: at points 1-3% of the frame from the surface the two
  // fits have the same sign, and the sign of the winding-number truth.
  const double unit = FrameUnit(*dense);
  const auto probes = BoxProbes(hand, 200, 0.01 * unit, 0.03 * unit, 4);
  int agree = 0, truth_pu = 0;
  for (const Probe& q : probes) {
    const double a = dense->Value(q.p), b = pu->Value(q.p);
    agree += (a > 0) == (b > 0);
    truth_pu += (b > 0) == q.inside;
  }
  EXPECT_GE(agree, static_cast<int>(0.95 * probes.size())) << agree << "/" << probes.size();
  EXPECT_GE(truth_pu, static_cast<int>(0.93 * probes.size())) << truth_pu << "/" << probes.size();
}

// Distances (fraction of the diagonal) from up to `count` vertices of f's zero level set
// (marching tetrahedra on a 64^3 grid) to the mesh, sorted.
std::vector<double> ZeroSetDistances(const RbfImplicit& f, const mesh::TriangleMesh& m, size_t count) {
  GridOptions g;
  g.resolution = 64;
  auto grid = SampleImplicit(f, g);
  EXPECT_TRUE(grid.ok()) << grid.status();
  if (!grid.ok()) return {};
  auto iso = ExtractIsosurface(*grid, 0.0);
  EXPECT_TRUE(iso.ok() && !iso->vertices.empty());
  if (!iso.ok()) return {};
  const double diag = testing_util::Diagonal(m);
  std::vector<double> out;
  const size_t stride = std::max<size_t>(1, iso->vertices.size() / count);
  for (size_t i = 0; i < iso->vertices.size(); i += stride)
    out.push_back(DistanceToMesh(m, V(*iso, static_cast<uint32_t>(i))) / diag);
  std::sort(out.begin(), out.end());
  return out;
}

// With a coarse fit far too coarse for the mesh (100 of elephant's 2,775 vertices) the
// full-resolution level alone cannot pull the zero level back where the coarse fit's lies
// farther off the surface than its support balls reach; the intermediate level (on ~530
// vertices, balls ~2.3x larger) does.
TEST(RbfTest, PartitionOfUnityLevelsRepairAPoorCoarseFit) {
  const mesh::TriangleMesh elephant = Load("elephant.off");
  RbfOptions o;
  o.solver = RbfSolver::kPartitionOfUnity;
  o.pu_coarse_vertices = 100;
  RbfOptions single = o;
  single.pu_level_ratio = 1e9;
  auto multi_fit = FitRbf(elephant, o);
  auto single_fit = FitRbf(elephant, single);
  ASSERT_TRUE(multi_fit.ok() && single_fit.ok());
  EXPECT_EQ(multi_fit->stats().levels, 2u);
  EXPECT_EQ(single_fit->stats().levels, 1u);
  for (const RbfImplicit* f : {&*multi_fit, &*single_fit}) {
    // No block is more than 4x the largest of pu_max_points and pu_min_points.
    EXPECT_LE(f->stats().max_block_size, 4u * 30u);
    EXPECT_LT(f->stats().max_abs_surface_value, 0.05);
  }
  const std::vector<double> multi = ZeroSetDistances(*multi_fit, elephant, 600);
  const std::vector<double> one = ZeroSetDistances(*single_fit, elephant, 600);
  ASSERT_FALSE(multi.empty() || one.empty());
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / v.size();
  };
  const double multi_p95 = multi[static_cast<size_t>(0.95 * (multi.size() - 1))];
  EXPECT_LT(multi_p95, 0.005);  // 0.5 % of the diagonal (measured 0.2 %)
  EXPECT_LT(mean(multi), 0.5 * mean(one)) << mean(multi) << " vs " << mean(one);
}

// Far from the data only the coarse fit speaks, and its degree-one polynomial made the
// field of turbine.off rise through zero along an edge of the frame box: a zero-level
// sheet 35 % of the diagonal off the blades. The far-field sign check (probes on a lattice
// far from every vertex, their side by the winding number) adds the constraints that keep
// it negative there; without it the sheet is back.
TEST(RbfTest, PartitionOfUnityHasNoZeroLevelFarFromTheSurface) {
  const mesh::TriangleMesh turbine = Load("turbine.off");
  RbfOptions o;
  o.solver = RbfSolver::kPartitionOfUnity;
  RbfOptions unchecked = o;
  unchecked.pu_far_probes = 0;
  auto fit = FitRbf(turbine, o);
  auto bare = FitRbf(turbine, unchecked);
  ASSERT_TRUE(fit.ok() && bare.ok());
  EXPECT_GT(fit->stats().far_constraints, 0u);
  EXPECT_EQ(bare->stats().far_constraints, 0u);
  EXPECT_LT(fit->stats().max_abs_surface_value, 0.05);
  const std::vector<double> checked = ZeroSetDistances(*fit, turbine, 3000);
  const std::vector<double> plain = ZeroSetDistances(*bare, turbine, 3000);
  ASSERT_FALSE(checked.empty() || plain.empty());
  // Measured (64^3 grid, 3,000 zero-set vertices): 35 % without the check, 3 % with it.
  EXPECT_LT(checked.back(), 0.06) << checked.back();
  EXPECT_GT(plain.back(), 0.2) << plain.back();
  // The check changes nothing near the surface.
  const double checked_p95 = checked[static_cast<size_t>(0.95 * (checked.size() - 1))];
  EXPECT_LT(checked_p95, 0.015) << checked_p95;
}

TEST(RbfTest, PartitionOfUnityBlendIsContinuousAcrossLeaves) {
  const mesh::TriangleMesh bull = Load("bull.off");
  RbfOptions o;
  o.solver = RbfSolver::kPartitionOfUnity;
  auto fit = FitRbf(bull, o);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_GT(fit->stats().blocks, 100u);
  // Along a line through the whole box, consecutive samples 1e-4 of the frame apart differ
  // by no more than the gradient allows (no jump at a support-ball boundary).
  const Vector3d a = fit->frame().ToWorld(Vector3d(-1.2, -0.3, 0.1));
  const Vector3d b = fit->frame().ToWorld(Vector3d(1.2, 0.25, -0.05));
  const int n = 20000;
  std::vector<Vector3d> pts(n + 1);
  for (int i = 0; i <= n; ++i) pts[i] = a + (b - a) * (static_cast<double>(i) / n);
  std::vector<double> f;
  std::vector<Vector3d> g;
  fit->Evaluate(pts, &f, &g);
  const Vector3d step = (b - a) / n;
  for (int i = 0; i < n; ++i) {
    const double predicted = 0.5 * (g[i] + g[i + 1]).dot(step);
    ASSERT_NEAR(f[i + 1] - f[i], predicted, 1e-3 + 0.05 * std::abs(predicted)) << "sample " << i;
  }
}

TEST(RbfTest, BatchedEvaluationEqualsSingleCalls) {
  const mesh::TriangleMesh pig = Load("pig.off");
  RbfOptions o;
  o.threads = 2;
  auto fit = FitRbf(pig, o);
  ASSERT_TRUE(fit.ok());
  std::vector<Vector3d> pts;
  for (size_t i = 0; i < pig.vertices.size(); ++i) pts.push_back(V(pig, static_cast<uint32_t>(i)) * 0.97);
  std::vector<double> f;
  std::vector<Vector3d> g;
  fit->Evaluate(pts, &f, &g, 2);
  ASSERT_EQ(f.size(), pts.size());
  for (size_t i = 0; i < pts.size(); i += 11) {
    // The value-only and value+gradient kernel loops round differently (last digits).
    EXPECT_NEAR(f[i], fit->Value(pts[i]), 1e-9 * std::max(1.0, std::abs(f[i])));
    EXPECT_EQ(g[i], fit->Gradient(pts[i]));
  }
  std::vector<double> only_f;
  fit->Evaluate(pts, &only_f, nullptr, 2);
  ASSERT_EQ(only_f.size(), f.size());
  for (size_t i = 0; i < f.size(); ++i) EXPECT_NEAR(only_f[i], fit->Value(pts[i]), 1e-12);
}

// The dense fit's mixed-precision solve (float factor + refinement against the double
// matrix) gives the double solve's f on real meshes: same values and gradients to ~1e-10
// of f's scale (the skeleton is unchanged under relative changes of f up to 1e-5).
TEST(RbfTest, MixedPrecisionFitEqualsTheDoubleFit) {
  for (const char* name : {"hand.off", "cow.off", "pig.off"}) {
    const mesh::TriangleMesh m = Load(name);
    RbfOptions o;
    o.solver = RbfSolver::kDense;
    o.max_vertices = 1000;  // the RBF skeleton's setting: 2,000 constraints
    o.threads = 1;
    o.mixed_precision = false;
    auto exact = FitRbf(m, o);
    ASSERT_TRUE(exact.ok()) << exact.status();
    EXPECT_FALSE(exact->stats().mixed_precision_solve);
    o.mixed_precision = true;
    auto mixed = FitRbf(m, o);
    ASSERT_TRUE(mixed.ok()) << mixed.status();
    if (!CpuHasAvx2Fma()) {
      EXPECT_FALSE(mixed->stats().mixed_precision_solve);
      continue;
    }
    ASSERT_TRUE(mixed->stats().mixed_precision_solve) << name;
    EXPECT_GE(mixed->stats().refinement_steps, 1) << name;
    EXPECT_LE(mixed->stats().refinement_steps, 12) << name;
    // Vertices, points inside along the normals' direction (0.97 x about the centre) and
    // box probes off the surface.
    std::vector<Vector3d> pts;
    const mesh::Bounds b = mesh::ComputeBounds(m);
    const Vector3d lo(b.min[0], b.min[1], b.min[2]), hi(b.max[0], b.max[1], b.max[2]);
    const Vector3d centre = 0.5 * (lo + hi);
    for (size_t i = 0; i < m.vertices.size(); i += 3) {
      const Vector3d v = V(m, static_cast<uint32_t>(i));
      pts.push_back(v);
      pts.push_back(centre + 0.9 * (v - centre));
    }
    for (const Probe& q : BoxProbes(m, 200, 0.0, 1e9, 7)) pts.push_back(q.p);
    double worst_f = 0, worst_g = 0;
    for (const Vector3d& p : pts) {
      Vector3d ge, gm;
      const double fe = exact->ValueAndGradient(p, &ge);
      const double fm = mixed->ValueAndGradient(p, &gm);
      worst_f = std::max(worst_f, std::abs(fm - fe));
      worst_g = std::max(worst_g, (gm - ge).norm() / std::max(ge.norm(), 1.0 / FrameUnit(*exact)));
    }
    EXPECT_LT(worst_f, 1e-9) << name;
    EXPECT_LT(worst_g, 1e-9) << name;
    EXPECT_NEAR(mixed->stats().rms_surface_value, exact->stats().rms_surface_value, 1e-9) << name;
  }
}

// The kernel itself on an IMQ system of a real mesh's vertices: equal to the double
// Cholesky + Schur solve (the algorithm of the scalar path) to the double solve's
// accuracy; a matrix that is not positive definite, or one far too ill-conditioned for a
// float factor, is refused (false, outputs untouched) so that the caller solves in double.
TEST(RbfTest, MixedPrecisionSaddleSolveEqualsTheDoubleSolve) {
  if (!CpuHasAvx2Fma()) GTEST_SKIP() << "no AVX2 + FMA";
  const mesh::TriangleMesh m = Load("hand.off");
  const mesh::Bounds b = mesh::ComputeBounds(m);
  const Vector3d lo(b.min[0], b.min[1], b.min[2]), hi(b.max[0], b.max[1], b.max[2]);
  const Vector3d centre = 0.5 * (lo + hi);
  const double scale = 2.0 / (hi - lo).maxCoeff();
  std::vector<Vector3d> pts;
  for (size_t i = 0; i < m.vertices.size(); ++i)
    pts.push_back((V(m, static_cast<uint32_t>(i)) - centre) * scale);
  auto system = [&](const std::vector<Vector3d>& q, double lambda, Eigen::MatrixXd* a,
                    Eigen::MatrixXd* p, Eigen::VectorXd* h) {
    const long n = static_cast<long>(q.size());
    a->setZero(n, n);
    p->resize(n, 4);
    h->resize(n);
    for (long j = 0; j < n; ++j) {
      for (long i = j; i < n; ++i) (*a)(i, j) = 1.0 / std::sqrt((q[i] - q[j]).squaredNorm() + 0.01);
      (*a)(j, j) += lambda;
      p->row(j) << 1, q[j].x(), q[j].y(), q[j].z();
      (*h)(j) = std::sin(3 * q[j].x()) + q[j].y() * q[j].z();
    }
  };
  Eigen::MatrixXd a, p;
  Eigen::VectorXd h;
  system(pts, 1e-4, &a, &p, &h);
  const long n = a.rows();
  // The double solve.
  Eigen::LLT<Eigen::MatrixXd, Eigen::Lower> llt(a);
  ASSERT_EQ(llt.info(), Eigen::Success);
  const Eigen::MatrixXd y = llt.solve(p);
  const Eigen::VectorXd z = llt.solve(h);
  const Eigen::Vector4d s_ref = (p.transpose() * y).fullPivLu().solve(p.transpose() * z);
  const Eigen::VectorXd d_ref = z - y * s_ref;
  std::vector<float> work(static_cast<size_t>(n) * n);
  const Eigen::MatrixXd a_copy = a;
  Eigen::VectorXd d(n);
  Eigen::Vector4d s;
  MixedSolveReport report;
  // The AVX2 build, and the AVX-512 build where the CPU has it (the fits use the latter).
  using SaddleFn = bool (*)(const double*, long, const double*, const double*, float*, double*,
                            double*, MixedSolveReport*);
  std::vector<SaddleFn> builds = {&SaddleSolveMixedAvx2};
  if (CpuHasAvx512()) builds.push_back(&SaddleSolveMixedAvx512);
  std::vector<Eigen::VectorXd> solutions;
  for (SaddleFn solve : builds) {
    ASSERT_TRUE(solve(a.data(), n, p.data(), h.data(), work.data(), d.data(), s.data(), &report));
    EXPECT_TRUE(report.float_factor);
    EXPECT_TRUE(report.converged);
    EXPECT_GE(report.refinements, 1);
    EXPECT_TRUE(a == a_copy);  // the double matrix is only read
    EXPECT_LT((d - d_ref).norm(), 1e-9 * d_ref.norm());
    EXPECT_LT((s - s_ref).norm(), 1e-9 * s_ref.norm());
    // The residual of the whole system is at the double solve's level.
    const Eigen::MatrixXd full = a.selfadjointView<Eigen::Lower>();
    const double res = (full * d + p * s - h).norm() / h.norm();
    const double res_ref = (full * d_ref + p * s_ref - h).norm() / h.norm();
    EXPECT_LT(res, std::max(10 * res_ref, 1e-11));
    EXPECT_LT((p.transpose() * d).norm(), 1e-9 * d.norm());
    solutions.push_back(d);
  }
  if (solutions.size() == 2) EXPECT_LT((solutions[0] - solutions[1]).norm(), 1e-9 * d_ref.norm());
  // The double factorizations of the AVX2 and AVX-512 builds (the fallback) give the
  // baseline build's solution.
  using CholFn = bool (*)(double*, long, double*, long);
  std::vector<CholFn> chols = {&CholeskySolveAvx2};
  if (CpuHasAvx512()) chols.push_back(&CholeskySolveAvx512);
  for (CholFn chol : chols) {
    Eigen::MatrixXd l = a;
    Eigen::VectorXd zz = h;
    ASSERT_TRUE(chol(l.data(), n, zz.data(), 1));
    EXPECT_LT((zz - z).norm(), 1e-9 * z.norm());
  }

  // Not positive definite: refused.
  Eigen::MatrixXd bad = a;
  bad(n / 2, n / 2) = -1;
  Eigen::VectorXd d2 = Eigen::VectorXd::Constant(n, 7);
  Eigen::Vector4d s2 = Eigen::Vector4d::Constant(7);
  for (SaddleFn solve : builds) {
    EXPECT_FALSE(solve(bad.data(), n, p.data(), h.data(), work.data(), d2.data(), s2.data(), &report));
    EXPECT_TRUE((d2.array() == 7).all());
    EXPECT_TRUE((s2.array() == 7).all());
  }

  // Near-duplicate points without regularization (cond far above 1 / float's epsilon):
  // either refused or, if it converged, equal to the double solve.
  std::vector<Vector3d> dup;
  for (size_t i = 0; i < 300; ++i) {
    dup.push_back(pts[i * 3]);
    dup.push_back(pts[i * 3] + Vector3d(1e-4, 0, 0));
  }
  system(dup, 0, &a, &p, &h);
  const long nd = a.rows();
  Eigen::VectorXd d3 = Eigen::VectorXd::Constant(nd, 7);
  Eigen::Vector4d s3 = Eigen::Vector4d::Constant(7);
  for (SaddleFn solve : builds) {
    if (solve(a.data(), nd, p.data(), h.data(), work.data(), d3.data(), s3.data(), &report)) {
      const Eigen::MatrixXd fd = a.selfadjointView<Eigen::Lower>();
      EXPECT_LT((fd * d3 + p * s3 - h).norm(), 1e-6 * h.norm());
    } else {
      EXPECT_TRUE((d3.array() == 7).all());
    }
  }
}

// The IMQ sums' evaluation paths (scalar, AVX2 sqrt + division, AVX-512VL rsqrt14 +
// Newton) agree to rounding on a real mesh's centres with weights of the size and the
// cancellation of a real fit's (|d| up to ~100, sum |d w| ~1e4 x |f|).
TEST(RbfTest, ImqSumPathsAgree) {
  const mesh::TriangleMesh m = Load("hand.off");
  const mesh::Bounds b = mesh::ComputeBounds(m);
  const Vector3d lo(b.min[0], b.min[1], b.min[2]), hi(b.max[0], b.max[1], b.max[2]);
  const double scale = 2.0 / (hi - lo).maxCoeff();
  std::vector<double> cx, cy, cz, d;
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-100, 100);
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    const Vector3d p = (V(m, static_cast<uint32_t>(i)) - 0.5 * (lo + hi)) * scale;
    cx.push_back(p.x());
    cy.push_back(p.y());
    cz.push_back(p.z());
    d.push_back(u(rng));
  }
  const size_t n = cx.size();  // not a multiple of 4: the scalar tail runs too
  const int best = internal::BestImqPath();
  for (size_t k = 0; k < n; k += 37) {
    const Vector3d x = Vector3d(cx[k], cy[k], cz[k]) * 0.8 + Vector3d(0.01, -0.02, 0.03);
    double scale_f = 0;
    Vector3d scale_g = Vector3d::Zero();
    for (size_t j = 0; j < n; ++j) {
      const Vector3d r = x - Vector3d(cx[j], cy[j], cz[j]);
      const double w = 1 / std::sqrt(r.squaredNorm() + 0.01);
      scale_f += std::abs(d[j] * w);
      scale_g += (std::abs(d[j]) * w * w * w * r).cwiseAbs();
    }
    Vector3d g0, g;
    const double f0 = internal::SumImqPath(0, 0.01, cx.data(), cy.data(), cz.data(), d.data(), n, x, &g0);
    EXPECT_NEAR(f0, internal::SumImqPath(0, 0.01, cx.data(), cy.data(), cz.data(), d.data(), n, x, nullptr),
                1e-14 * scale_f);
    for (int path = 1; path <= best; ++path) {
      const double f = internal::SumImqPath(path, 0.01, cx.data(), cy.data(), cz.data(), d.data(), n, x, &g);
      EXPECT_NEAR(f, f0, 1e-14 * scale_f) << "path " << path;
      for (int a = 0; a < 3; ++a) EXPECT_NEAR(g[a], g0[a], 1e-14 * scale_g[a] + 1e-300) << "path " << path;
      EXPECT_NEAR(internal::SumImqPath(path, 0.01, cx.data(), cy.data(), cz.data(), d.data(), n, x, nullptr), f,
                  1e-14 * scale_f);
    }
  }
}

TEST(RbfTest, WindingDoesNotChangeTheSign) {
  mesh::TriangleMesh pig = Load("pig.off");
  mesh::TriangleMesh flipped = pig;
  for (auto& face : flipped.faces) std::swap(face[1], face[2]);
  auto a = FitRbf(pig, {});
  auto b = FitRbf(flipped, {});
  ASSERT_TRUE(a.ok() && b.ok());
  const Vector3d centre = a->frame().centre;
  for (size_t i = 0; i < pig.vertices.size(); i += 13) {
    // A point 2% of the way from the vertex towards the box centre.
    const Vector3d p = V(pig, static_cast<uint32_t>(i)) * 0.98 + centre * 0.02;
    EXPECT_NEAR(a->Value(p), b->Value(p), 1e-9);
  }
}

TEST(RbfTest, SubsamplingKeepsAtMostMaxVertices) {
  const mesh::TriangleMesh bull = Load("bull.off");
  RbfOptions o;
  o.max_vertices = 800;
  o.solver = RbfSolver::kDense;
  auto fit = FitRbf(bull, o);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_LE(fit->stats().vertices_used, 800u);
  EXPECT_GT(fit->stats().vertices_used, 400u);
}

// dino.off's 3,916 vertices (7.8k constraints) make the dense IMQ system numerically rank
// deficient: the solve does not reproduce its constraints. An explicit dense fit says so;
// the automatic choice, even when its threshold would allow dense, falls back to the
// partition of unity, which fits.
TEST(RbfTest, BrokenDenseSolveIsRefusedOrReplaced) {
  const mesh::TriangleMesh dino = Load("dino.off");
  RbfOptions o;
  o.threads = 2;
  o.solver = RbfSolver::kDense;
  auto dense = FitRbf(dino, o);
  ASSERT_FALSE(dense.ok());
  EXPECT_EQ(dense.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(dense.status().message().find("partition-of-unity"), std::string::npos);
  o.solver = RbfSolver::kAuto;
  o.dense_threshold = 10000;
  auto fit = FitRbf(dino, o);
  ASSERT_TRUE(fit.ok()) << fit.status();
  EXPECT_EQ(fit->stats().solver, RbfSolver::kPartitionOfUnity);
  EXPECT_LE(fit->stats().rms_surface_value, kDenseFitMaxRms);
}

TEST(RbfTest, BadInput) {
  mesh::TriangleMesh empty;
  EXPECT_EQ(FitRbf(empty, {}).status().code(), absl::StatusCode::kInvalidArgument);
  const mesh::TriangleMesh pig = Load("pig.off");
  mesh::TriangleMesh nan = pig;
  nan.vertices[5][1] = std::nanf("");
  EXPECT_EQ(FitRbf(nan, {}).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh bad_index = pig;
  bad_index.faces[3][2] = 100000;
  EXPECT_EQ(FitRbf(bad_index, {}).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh point;
  point.vertices = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  point.faces = {{0, 1, 2}};
  auto s = FitRbf(point, {});
  EXPECT_EQ(s.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(s.status().message().find("extent"), std::string::npos) << s.status();
  for (auto mutate : std::vector<std::function<void(RbfOptions*)>>{
           [](RbfOptions* o) { o->lambda = -1; },
           [](RbfOptions* o) { o->control_radius = std::nan(""); },
           [](RbfOptions* o) { o->normal_offset = 0; },
           [](RbfOptions* o) { o->pu_max_points = 1; },
           [](RbfOptions* o) { o->pu_level_ratio = 1; },
           [](RbfOptions* o) { o->pu_level_ratio = std::nan(""); },
           [](RbfOptions* o) { o->pu_far_probes = 1; },
           [](RbfOptions* o) { o->pu_far_distance = 0; },
           [](RbfOptions* o) { o->pu_far_margin = std::nan(""); },
           [](RbfOptions* o) { o->pu_far_value = -1; },
           [](RbfOptions* o) { o->threads = -3; }}) {
    RbfOptions o;
    mutate(&o);
    EXPECT_EQ(FitRbf(pig, o).status().code(), absl::StatusCode::kInvalidArgument);
  }
  RbfOptions dense;
  dense.solver = RbfSolver::kDense;
  dense.max_dense_constraints = 500;
  EXPECT_EQ(FitRbf(pig, dense).status().code(), absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(ParseRbfBasis("cubic").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(*ParseRbfBasis("TPS"), RbfBasis::kThinPlate);
  EXPECT_EQ(*ParseRbfSolver("scalable"), RbfSolver::kPartitionOfUnity);
}

TEST(RbfTest, CancellationStopsTheFit) {
  const mesh::TriangleMesh bull = Load("bull.off");
  int calls = 0;
  auto cancel_later = [&](double, std::string_view) { return ++calls < 3; };
  RbfOptions o;
  o.solver = RbfSolver::kPartitionOfUnity;
  EXPECT_EQ(FitRbf(bull, o, cancel_later).status().code(), absl::StatusCode::kCancelled);
  double last = -1;
  bool monotone = true;
  auto record = [&](double f, std::string_view) {
    monotone = monotone && f >= last;
    last = f;
    return true;
  };
  ASSERT_TRUE(FitRbf(bull, o, record).ok());
  EXPECT_TRUE(monotone);
  EXPECT_DOUBLE_EQ(last, 1.0);
}

}  // namespace
}  // namespace lightbone::implicit
