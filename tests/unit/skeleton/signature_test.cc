// Tests of common/skeleton/signature.h: the skeleton signature on real RBF skeletons of
// CGAL meshes, its invariance, its wire encoding and the combined re-ranking distance.
#include "common/skeleton/signature.h"

#include <cmath>
#include <limits>
#include <vector>

#include <Eigen/Geometry>

#include "common/skeleton/rbf_skeleton.h"
#include "gtest/gtest.h"
#include "tests/unit/skeleton/skeleton_test_util.h"

namespace lightbone::skeleton {
namespace {

double HistogramL1(const SkeletonSignature& a, const SkeletonSignature& b) {
  double d = 0;
  for (int k = 0; k < kSignatureBins; ++k) d += std::abs(a.d2[k] - b.d2[k]);
  return d;
}

double ScalarL1(const SkeletonSignature& a, const SkeletonSignature& b) {
  double d = 0;
  for (int k = 0; k < kSignatureScalars; ++k) d += std::abs(a.scalars[k] - b.scalars[k]);
  return d;
}

Skeleton Extract(const mesh::TriangleMesh& m) {
  absl::StatusOr<Skeleton> s = ExtractRbfSkeleton(m, RbfSkeletonOptions{});
  EXPECT_TRUE(s.ok()) << s.status();
  return s.ok() ? *s : Skeleton{};
}

TEST(SkeletonSignature, CountsAndHistogramOfRealSkeletons) {
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  const mesh::TriangleMesh elephant = testing::LoadCgal("elephant.off");
  const Skeleton se = Extract(eight);
  const Skeleton sl = Extract(elephant);
  absl::StatusOr<SkeletonSignature> e = ComputeSignature(se, eight);
  absl::StatusOr<SkeletonSignature> l = ComputeSignature(sl, elephant);
  ASSERT_TRUE(e.ok()) << e.status();
  ASSERT_TRUE(l.ok()) << l.status();
  // The eight's skeleton has two cycles, the elephant's three (their genus).
  EXPECT_NEAR(e->scalars[2], std::log1p(2.0), 1e-12);
  EXPECT_NEAR(l->scalars[2], std::log1p(3.0), 1e-12);
  int ends = 0;
  for (const SkeletonNode& n : sl.nodes) ends += n.type == NodeType::kEnd;
  EXPECT_NEAR(l->scalars[0], std::log1p(ends), 1e-12);
  for (const SkeletonSignature* s : {&*e, &*l}) {
    double sum = 0;
    for (double b : s->d2) {
      EXPECT_GE(b, 0);
      sum += b;
    }
    EXPECT_NEAR(sum, 1.0, 1e-9);
    // Length over the diagonal: a skeleton is longer than a tenth of its box, and shorter
    // than ten diagonals; its mean radius is a small fraction of the diagonal.
    EXPECT_GT(s->scalars[3], std::log(0.1));
    EXPECT_LT(s->scalars[3], std::log(10.0));
    EXPECT_LT(s->scalars[4], std::log(0.25));
  }
  EXPECT_GT(HistogramL1(*e, *l), 0.1) << "a ring-shaped and a branching skeleton differ";
}

TEST(SkeletonSignature, InvariantToRotationTranslationAndScaleOfTheSkeleton) {
  const mesh::TriangleMesh pig = testing::LoadCgal("pig.off");
  const Skeleton s = Extract(pig);
  absl::StatusOr<SkeletonSignature> a = ComputeSignature(s, pig);
  ASSERT_TRUE(a.ok()) << a.status();
  // The same skeleton and mesh moved by a similarity: the same signature.
  const Eigen::Matrix3d r =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  const double scale = 3.5;
  const Eigen::Vector3d t(10, -4, 2);
  Skeleton moved = s;
  for (SkeletonNode& n : moved.nodes) {
    n.position = scale * (r * n.position) + t;
    n.radius *= scale;
  }
  for (SkeletonEdge& e : moved.edges)
    for (Eigen::Vector3d& p : e.polyline) p = scale * (r * p) + t;
  // The box diagonal of a rotated mesh is not the original's: pass the scaled diagonal.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e30), hi = -lo;
  for (const mesh::Face& f : pig.faces)
    for (int k = 0; k < 3; ++k) {
      const mesh::Vec3& v = pig.vertices[f[k]];
      lo = lo.cwiseMin(Eigen::Vector3d(v[0], v[1], v[2]));
      hi = hi.cwiseMax(Eigen::Vector3d(v[0], v[1], v[2]));
    }
  absl::StatusOr<SkeletonSignature> b = ComputeSignature(moved, scale * (hi - lo).norm());
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_LT(HistogramL1(*a, *b), 1e-9);
  EXPECT_LT(ScalarL1(*a, *b), 1e-9);
}

TEST(SkeletonSignature, ASimilarCopyIsNearerThanAnotherShape) {
  // Re-extracted from a rotated, scaled copy: not the same skeleton to the bit, but a
  // nearer signature than another model's.
  const mesh::TriangleMesh pig = testing::LoadCgal("pig.off");
  mesh::TriangleMesh copy = pig;
  const Eigen::Matrix3f r =
      Eigen::AngleAxisf(0.5f, Eigen::Vector3f(0, 1, 0)).toRotationMatrix() * 2.0f;
  std::array<float, 9> linear;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) linear[i * 3 + j] = r(i, j);
  mesh::Transform(linear, {1, 2, 3}, &copy);
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  absl::StatusOr<SkeletonSignature> a = ComputeSignature(Extract(pig), pig);
  absl::StatusOr<SkeletonSignature> b = ComputeSignature(Extract(copy), copy);
  absl::StatusOr<SkeletonSignature> c = ComputeSignature(Extract(eight), eight);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_LT(HistogramL1(*a, *b), HistogramL1(*a, *c));
  EXPECT_LT(ScalarL1(*a, *b), ScalarL1(*a, *c));
}

TEST(SkeletonSignature, RefusesSkeletonsWithoutLengthAndBadDiagonals) {
  Skeleton empty;
  EXPECT_FALSE(ComputeSignature(empty, 1.0).ok());
  Skeleton point;
  point.nodes.push_back({});
  EXPECT_FALSE(ComputeSignature(point, 1.0).ok());
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  const Skeleton s = Extract(eight);
  EXPECT_FALSE(ComputeSignature(s, 0.0).ok());
  EXPECT_FALSE(ComputeSignature(s, std::numeric_limits<double>::quiet_NaN()).ok());
  Skeleton broken = s;
  broken.edges.push_back({0, static_cast<int>(s.nodes.size()) + 5, {}});
  absl::StatusOr<SkeletonSignature> b = ComputeSignature(broken, 1.0);
  EXPECT_EQ(b.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(b.status().message().find("node"), std::string_view::npos);
}

TEST(SkeletonSignature, EncodingRoundTripsAndRefusesBadValues) {
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  absl::StatusOr<SkeletonSignature> s = ComputeSignature(Extract(eight), eight);
  ASSERT_TRUE(s.ok());
  std::vector<float> v = EncodeSignature(*s);
  ASSERT_EQ(v.size(), static_cast<size_t>(kSignatureValues));
  absl::StatusOr<SkeletonSignature> back = DecodeSignature(v, kSignatureVersion);
  ASSERT_TRUE(back.ok()) << back.status();
  EXPECT_LT(HistogramL1(*s, *back), 1e-5);
  EXPECT_LT(ScalarL1(*s, *back), 1e-5);
  EXPECT_FALSE(DecodeSignature(v, kSignatureVersion + 1).ok());
  std::vector<float> shorter(v.begin(), v.end() - 1);
  EXPECT_FALSE(DecodeSignature(shorter, kSignatureVersion).ok());
  std::vector<float> nan = v;
  nan[kSignatureBins + 1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(DecodeSignature(nan, kSignatureVersion).ok());
  std::vector<float> negative = v;
  negative[0] = -0.5f;
  EXPECT_FALSE(DecodeSignature(negative, kSignatureVersion).ok());
}

TEST(SkeletonSignature, CombinedDistancesRankByBothParts) {
  const mesh::TriangleMesh pig = testing::LoadCgal("pig.off");
  const mesh::TriangleMesh cow = testing::LoadCgal("cow.off");
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  absl::StatusOr<SkeletonSignature> p = ComputeSignature(Extract(pig), pig);
  absl::StatusOr<SkeletonSignature> c = ComputeSignature(Extract(cow), cow);
  absl::StatusOr<SkeletonSignature> e = ComputeSignature(Extract(eight), eight);
  ASSERT_TRUE(p.ok() && c.ok() && e.ok());
  // Query: the pig. Candidates: the eight slightly nearer by LightField, the pig itself,
  // the cow, and a model without a signature.
  const std::vector<RankCandidate> cand = {{1000, &*e}, {1100, &*p}, {1200, &*c}, {1050, nullptr}};
  const std::vector<CombinedDistance> lfd_only = CombinedDistances(*p, cand, {0.0, 2.0});
  ASSERT_EQ(lfd_only.size(), cand.size());
  // Weight 0: d_lfd / median (the upper median of 1000, 1050, 1100, 1200 is 1100).
  for (size_t i = 0; i < cand.size(); ++i) EXPECT_NEAR(lfd_only[i].combined, cand[i].lfd / 1100, 1e-12);
  const std::vector<CombinedDistance> d = CombinedDistances(*p, cand, {1.0, 2.0});
  EXPECT_NEAR(d[1].skeleton, 0.0, 1e-12) << "the query's own signature";
  EXPECT_NEAR(d[3].skeleton, 1.0, 1e-12) << "no signature: the median";
  EXPECT_GT(d[0].skeleton, d[2].skeleton) << "the eight is farther from the pig than the cow";
  EXPECT_LT(d[1].combined, d[0].combined) << "the pig overtakes the nearer eight";
  for (const CombinedDistance& x : d) EXPECT_TRUE(std::isfinite(x.combined));
  // No candidates: nothing, no crash; all without signatures: LightField order kept.
  EXPECT_TRUE(CombinedDistances(*p, {}, {}).empty());
  const std::vector<RankCandidate> bare = {{3, nullptr}, {1, nullptr}, {2, nullptr}};
  const std::vector<CombinedDistance> b = CombinedDistances(*p, bare, {0.3, 2.0});
  EXPECT_LT(b[1].combined, b[2].combined);
  EXPECT_LT(b[2].combined, b[0].combined);
}

TEST(SkeletonSignature, AShallowReRankKeepsTheRestAfterItInLightFieldOrder) {
  const mesh::TriangleMesh pig = testing::LoadCgal("pig.off");
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  absl::StatusOr<SkeletonSignature> p = ComputeSignature(Extract(pig), pig);
  absl::StatusOr<SkeletonSignature> e = ComputeSignature(Extract(eight), eight);
  ASSERT_TRUE(p.ok() && e.ok());
  // LightField order; the first three are re-ranked.
  const std::vector<RankCandidate> cand = {
      {1000, &*e}, {1100, &*p}, {1200, nullptr}, {1300, &*p}, {1500, &*e}};
  const CombinedRankOptions o{0.3, 2.0};
  const std::vector<CombinedDistance> d = RerankDistances(*p, cand, 3, o);
  ASSERT_EQ(d.size(), cand.size());
  // The head is exactly CombinedDistances over the head alone.
  const std::vector<CombinedDistance> h =
      CombinedDistances(*p, absl::MakeConstSpan(cand).subspan(0, 3), o);
  for (size_t i = 0; i < 3; ++i) EXPECT_DOUBLE_EQ(d[i].combined, h[i].combined);
  // The tail: the head's largest combined distance + d_lfd / the head's median d_lfd (1100).
  const double base = std::max({h[0].combined, h[1].combined, h[2].combined});
  EXPECT_DOUBLE_EQ(d[3].combined, base + 1300.0 / 1100.0);
  EXPECT_DOUBLE_EQ(d[4].combined, base + 1500.0 / 1100.0);
  EXPECT_LT(d[3].combined, d[4].combined);
  for (size_t i = 0; i < 3; ++i) EXPECT_LT(d[i].combined, d[3].combined) << "the tail comes after";
  // A head of everything (or more) is CombinedDistances itself.
  const std::vector<CombinedDistance> all = RerankDistances(*p, cand, 99, o);
  const std::vector<CombinedDistance> ref = CombinedDistances(*p, cand, o);
  for (size_t i = 0; i < cand.size(); ++i) EXPECT_DOUBLE_EQ(all[i].combined, ref[i].combined);
}

}  // namespace
}  // namespace lightbone::skeleton
