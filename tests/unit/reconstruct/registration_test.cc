// File: registration_test.cc
//
// Registration stages on the shared armadillo scans: the k-d tree against brute force,
// ICP recovering a known (ground-truth) relative pose from a perturbed start, FPFH coarse
// alignment recovering large random rotations with no initial guess, and the pose graph
// closing a loop.
#include "common/reconstruct/registration.h"

#include <random>

#include <Eigen/Geometry>
#include <gtest/gtest.h>

#include "common/reconstruct/kdtree.h"
#include "common/reconstruct/reconstruct.h"
#include "tests/unit/reconstruct/test_scans.h"

namespace lightbone::reconstruct {
namespace {

using testing::ArmadilloDir;
using testing::GroundTruthPoses;
using testing::HaveArmadillo;
using testing::ReadFile;
using testing::RotationErrorDeg;
using testing::TranslationError;

Scan LoadPly(int i) {
  char name[32];
  std::snprintf(name, sizeof(name), "scan_%02d", i);
  auto s = LoadPointCloud(ReadFile(ArmadilloDir() + "/" + name + ".ply"), name);
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : Scan{};
}

Eigen::Matrix4d Inverse(const Eigen::Matrix4d& t) { return t.inverse(); }

Eigen::Matrix4d Rigid(const Eigen::Vector3d& axis, double deg, const Eigen::Vector3d& tr) {
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = Eigen::AngleAxisd(deg * M_PI / 180, axis.normalized()).toRotationMatrix();
  t.topRightCorner<3, 1>() = tr;
  return t;
}

TEST(KdTreeTest, MatchesBruteForceOnARealScan) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  const Scan s = LoadPly(0);
  KdTree tree(s.points);
  std::mt19937 rng(3);
  std::uniform_int_distribution<size_t> pick(0, s.points.size() - 1);
  std::vector<std::pair<float, int>> knn;
  std::vector<int> radius;
  for (int q = 0; q < 50; ++q) {
    const Eigen::Vector3f p = s.points[pick(rng)] + Eigen::Vector3f(0.001f, -0.002f, 0.0015f);
    std::vector<std::pair<float, int>> all;
    for (size_t i = 0; i < s.points.size(); ++i) all.emplace_back((s.points[i] - p).squaredNorm(), int(i));
    std::sort(all.begin(), all.end());
    float d2;
    EXPECT_EQ(tree.Nearest(p, 1e9f, &d2), all[0].second);
    tree.KNearest(p, 8, 1e9f, &knn);
    ASSERT_EQ(knn.size(), 8u);
    for (int k = 0; k < 8; ++k) EXPECT_FLOAT_EQ(knn[k].first, all[k].first);
    tree.Radius(p, 0.01f, &radius);
    const size_t expected = std::count_if(all.begin(), all.end(), [](const auto& a) { return a.first <= 1e-4f; });
    EXPECT_EQ(radius.size(), expected);
  }
}

// Scans 0 and 1 overlap; their ground-truth relative pose is known. ICP started 3 degrees
// and 1 % of the diagonal away must return to it (noise 0.0005 on both scans).
TEST(IcpTest, RecoversTheKnownRelativePoseOfTwoRealScans) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  const auto gt = GroundTruthPoses();
  const Scan a = LoadPly(0), b = LoadPly(1);
  const Eigen::Matrix4d truth = Inverse(gt[0]) * gt[1];  // T_a_from_b
  const Eigen::Matrix4d start = Rigid({1, 2, 3}, 3.0, {0.01, -0.005, 0.004}) * truth;
  KdTree tree(a.points);
  IcpResult r = PointToPlaneIcp(b.points, b.normals, a.points, a.normals, tree, start, 0.03, 30);
  r = PointToPlaneIcp(b.points, b.normals, a.points, a.normals, tree, r.transform, 0.006, 30);
  EXPECT_LT(RotationErrorDeg(r.transform, truth), 0.05);
  EXPECT_LT(TranslationError(r.transform, truth), 0.001);  // 0.1 % of the unit diagonal
  EXPECT_GT(r.overlap, 0.3);
  EXPECT_LT(r.rmse, 0.0015);  // ~ sqrt(2) x the noise sigma plus sampling
}

// The convergence tolerance (1 % of the point spacing, as Reconstruct uses) stops ICP
// well before its iteration cap and at the same pose as running every iteration.
TEST(IcpTest, ToleranceStopsEarlyAtTheSamePose) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  const auto gt = GroundTruthPoses();
  const Scan a = LoadPly(0), b = LoadPly(1);
  const Eigen::Matrix4d truth = Inverse(gt[0]) * gt[1];
  const Eigen::Matrix4d start = Rigid({3, -1, 2}, 1.0, {0.003, 0.002, -0.004}) * truth;
  KdTree tree(a.points);
  const double spacing = MedianSpacing(a.points);
  const IcpResult full =
      PointToPlaneIcp(b.points, b.normals, a.points, a.normals, tree, start, 3 * spacing, 30);
  const IcpResult early = PointToPlaneIcp(b.points, b.normals, a.points, a.normals, tree, start,
                                          3 * spacing, 30, 0.01 * spacing);
  EXPECT_TRUE(early.converged);
  EXPECT_LT(RotationErrorDeg(early.transform, truth), 0.05);
  EXPECT_LT(TranslationError(early.transform, truth), 0.001);
  // Within a few percent of the spacing of the fully iterated pose.
  EXPECT_LT(RotationErrorDeg(early.transform, full.transform), 0.005);
  EXPECT_LT(TranslationError(early.transform, full.transform), 0.05 * spacing);
  EXPECT_NEAR(early.rmse, full.rmse, 0.05 * full.rmse);
  EXPECT_NEAR(early.correspondences, full.correspondences, 0.02 * full.correspondences);
}

// No initial guess: scan 1 rotated by large random rotations is found on scan 0.
TEST(CoarseAlignTest, FindsLargeRandomRotationsWithoutAGuess) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  const auto gt = GroundTruthPoses();
  const Scan a = LoadPly(0), b0 = LoadPly(1);
  const double spacing = MedianSpacing(a.points);
  const double fv = 3.5 * spacing;
  Cloud da, dna;
  VoxelDownsample(a.points, a.normals, fv, &da, &dna);
  KdTree ta(da);
  const auto fa = ComputeFpfh(da, dna, ta, 5 * fv);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Matrix4d m =
        Rigid({u(rng), u(rng), u(rng)}, 90 + 80 * std::abs(u(rng)), {u(rng) * 0.5, u(rng) * 0.5, u(rng) * 0.5});
    Scan b = b0;
    for (size_t i = 0; i < b.points.size(); ++i) {
      b.points[i] = (m.topLeftCorner<3, 3>() * b.points[i].cast<double>() + m.topRightCorner<3, 1>()).cast<float>();
      b.normals[i] = (m.topLeftCorner<3, 3>() * b.normals[i].cast<double>()).cast<float>();
    }
    const Eigen::Matrix4d truth = Inverse(gt[0]) * gt[1] * Inverse(m);
    Cloud db, dnb;
    VoxelDownsample(b.points, b.normals, fv, &db, &dnb);
    KdTree tb(db);
    const auto fb = ComputeFpfh(db, dnb, tb, 5 * fv);
    const CoarseResult c = CoarseAlign(db, fb, da, fa, ta, 1.5 * fv, 20000, 5 + trial);
    EXPECT_LT(RotationErrorDeg(c.transform, truth), 5.0) << "trial " << trial;
    EXPECT_LT(TranslationError(c.transform, truth), 0.02) << "trial " << trial;
    EXPECT_GT(c.inlier_fraction, 0.2);
  }
}

// A ring of 5 poses with exact relative measurements, started from perturbed poses: the
// pose graph returns to the truth (node 0 fixed).
TEST(PoseGraphTest, ClosesALoopFromPerturbedPoses) {
  std::vector<Eigen::Matrix4d> truth;
  for (int i = 0; i < 5; ++i) truth.push_back(Rigid({0, 1, 0.2}, 72.0 * i, {std::cos(i * 1.2), 0.1 * i, std::sin(i * 1.2)}));
  std::vector<PoseGraphEdge> edges;
  for (int i = 0; i < 5; ++i) {
    for (int j : {(i + 1) % 5, (i + 2) % 5}) {
      PoseGraphEdge e;
      e.a = i;
      e.b = j;
      e.relative = Inverse(truth[i]) * truth[j];
      e.information = Eigen::Matrix<double, 6, 6>::Identity() * 100;
      edges.push_back(e);
    }
  }
  std::vector<Eigen::Matrix4d> poses = truth;
  for (int i = 1; i < 5; ++i) poses[i] = Rigid({1, 0, i}, 2.0, {0.02, -0.01, 0.03}) * poses[i];
  OptimizePoseGraph(edges, &poses, 100);
  for (int i = 0; i < 5; ++i) {
    EXPECT_LT(RotationErrorDeg(poses[i], truth[i]), 1e-4) << i;
    EXPECT_LT(TranslationError(poses[i], truth[i]), 1e-6) << i;
  }
}

TEST(NormalsTest, PcaNormalsAgreeWithTheScannersNormals) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  const Scan s = LoadPly(2);
  KdTree tree(s.points);
  const Cloud n = EstimateNormals(s.points, tree, 16, Eigen::Vector3f::Zero());
  int agree = 0;
  for (size_t i = 0; i < n.size(); ++i) {
    EXPECT_GT(n[i].dot(-s.points[i]), 0) << "normal " << i << " faces away from the scanner";
    agree += n[i].dot(s.normals[i]) > std::cos(20 * M_PI / 180);
  }
  EXPECT_GT(agree, 0.9 * n.size());
}

}  // namespace
}  // namespace lightbone::reconstruct
