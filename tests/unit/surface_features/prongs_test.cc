// Prong features (common/meshopt/prongs.h): the watershed on hand-made functions, the
// scale function's properties, prongs on real CGAL meshes.
#include "common/meshopt/prongs.h"

#include <cmath>
#include <limits>

#include <Eigen/Core>

#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::meshopt {
namespace {

mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

// A strip of 2 x n vertices (columns 0..n-1), triangulated; both vertices of a column
// get the column's value.
mesh::TriangleMesh Strip(int n) {
  mesh::TriangleMesh m;
  for (int i = 0; i < n; ++i) {
    m.vertices.push_back({static_cast<float>(i), 0, 0});
    m.vertices.push_back({static_cast<float>(i), 1, 0});
  }
  for (uint32_t i = 0; i + 1 < static_cast<uint32_t>(n); ++i) {
    m.faces.push_back({2 * i, 2 * i + 2, 2 * i + 3});
    m.faces.push_back({2 * i, 2 * i + 3, 2 * i + 1});
  }
  return m;
}

std::vector<double> ColumnValues(const std::vector<double>& columns) {
  std::vector<double> v;
  for (double c : columns) {
    v.push_back(c);
    v.push_back(c);
  }
  return v;
}

TEST(ProngsTest, WatershedSeparatesPeaksByTheSmoothnessRatio) {
  // Peaks 1.0 (column 2) and 0.8 (column 6) with a valley of 0.3 between them:
  // valley / peak = 0.375.
  const std::vector<double> cols = {0.2, 0.5, 1.0, 0.5, 0.3, 0.6, 0.8, 0.6, 0.2};
  const mesh::TriangleMesh m = Strip(static_cast<int>(cols.size()));
  const std::vector<double> f = ColumnValues(cols);
  absl::StatusOr<std::vector<Prong>> two = WatershedProngs(m, f, 0.85);
  ASSERT_TRUE(two.ok()) << two.status();
  ASSERT_EQ(two->size(), 2u);
  EXPECT_EQ((*two)[0].tip / 2, 2u);
  EXPECT_EQ((*two)[1].tip / 2, 6u);
  EXPECT_DOUBLE_EQ((*two)[0].peak, 1.0);
  EXPECT_DOUBLE_EQ((*two)[1].peak, 0.8);
  EXPECT_LE((*two)[1].valley / (*two)[1].peak, 0.85);
  // Every vertex is in exactly one region.
  size_t total = 0;
  for (const Prong& p : *two) total += p.vertices.size();
  EXPECT_EQ(total, m.vertices.size());
  // A ratio below valley / peak merges the small peak into the large one: level
  // 0.8 x 0.3 = 0.24 is under the valley.
  absl::StatusOr<std::vector<Prong>> one = WatershedProngs(m, f, 0.3);
  ASSERT_TRUE(one.ok());
  EXPECT_EQ(one->size(), 1u);
  // Ratio 1: exactly the local maxima.
  absl::StatusOr<std::vector<Prong>> maxima = WatershedProngs(m, f, 1.0);
  ASSERT_TRUE(maxima.ok());
  EXPECT_EQ(maxima->size(), 2u);
}

TEST(ProngsTest, ScaleFunctionIsNormalizedAndInvariant) {
  const mesh::TriangleMesh m = Load("cow.off");
  absl::StatusOr<std::vector<double>> f = GeodesicScaleFunction(m, 32);
  ASSERT_TRUE(f.ok()) << f.status();
  double lo = 1e9, hi = -1e9;
  for (double x : *f) {
    lo = std::min(lo, x);
    hi = std::max(hi, x);
  }
  EXPECT_DOUBLE_EQ(lo, 0.0);
  EXPECT_DOUBLE_EQ(hi, 1.0);
  absl::StatusOr<mesh::TriangleMesh> moved = mesh::RandomSimilarity(m, 3);
  ASSERT_TRUE(moved.ok());
  absl::StatusOr<std::vector<double>> g = GeodesicScaleFunction(*moved, 32);
  ASSERT_TRUE(g.ok());
  double worst = 0;
  for (size_t i = 0; i < f->size(); ++i) worst = std::max(worst, std::abs((*f)[i] - (*g)[i]));
  EXPECT_LT(worst, 0.02);
}

// Centroids of the pieces of the mesh below min + fraction x extent along `axis`.
std::vector<Eigen::Vector3d> LowCaps(const mesh::TriangleMesh& m, int axis, double fraction) {
  const mesh::Bounds b = mesh::ComputeBounds(m);
  const double limit = b.min[axis] + fraction * (b.max[axis] - b.min[axis]);
  std::vector<int> parent(m.vertices.size());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto low = [&](uint32_t v) { return m.vertices[v][axis] < limit; };
  for (const mesh::Face& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      if (low(f[k]) && low(f[(k + 1) % 3])) parent[find(f[k])] = find(f[(k + 1) % 3]);
    }
  }
  std::vector<Eigen::Vector3d> sum(parent.size(), Eigen::Vector3d::Zero());
  std::vector<int> count(parent.size(), 0);
  for (uint32_t v = 0; v < m.vertices.size(); ++v) {
    if (!low(v)) continue;
    sum[find(v)] += Eigen::Vector3d(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]);
    ++count[find(v)];
  }
  std::vector<Eigen::Vector3d> caps;
  for (size_t v = 0; v < parent.size(); ++v) {
    if (count[v] > 0) caps.push_back(sum[v] / count[v]);
  }
  return caps;
}

double NearestTip(const mesh::TriangleMesh& m, const std::vector<Prong>& prongs,
                  const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Prong& q : prongs) {
    const auto& v = m.vertices[q.tip];
    best = std::min(best, (Eigen::Vector3d(v[0], v[1], v[2]) - p).norm());
  }
  return best;
}

double Diagonal(const mesh::TriangleMesh& m) {
  const mesh::Bounds b = mesh::ComputeBounds(m);
  return std::sqrt(std::pow(b.max[0] - b.min[0], 2) + std::pow(b.max[1] - b.min[1], 2) +
                   std::pow(b.max[2] - b.min[2], 2));
}

TEST(ProngsTest, CowHoovesAreProngs) {
  const mesh::TriangleMesh m = Load("cow.off");
  absl::StatusOr<std::vector<Prong>> p = DetectProngs(m, {});
  ASSERT_TRUE(p.ok()) << p.status();
  const std::vector<Eigen::Vector3d> hooves = LowCaps(m, 1, 0.04);
  ASSERT_EQ(hooves.size(), 4u);
  for (const Eigen::Vector3d& h : hooves) EXPECT_LT(NearestTip(m, *p, h), 0.08 * Diagonal(m));
  // Sorted by peak, the first is the global maximum; peaks above min_peak.
  EXPECT_DOUBLE_EQ(p->front().peak, 1.0);
  for (size_t i = 1; i < p->size(); ++i) {
    EXPECT_LE((*p)[i].peak, (*p)[i - 1].peak);
    EXPECT_GE((*p)[i].peak, 0.2);
  }
  // A larger smoothness ratio finds at least as many prongs.
  ProngOptions fine;
  fine.smoothness_ratio = 0.95;
  absl::StatusOr<std::vector<Prong>> more = DetectProngs(m, fine);
  ASSERT_TRUE(more.ok());
  EXPECT_GE(more->size(), p->size());
}

TEST(ProngsTest, HandWristAndThumbAreProngs) {
  // CGAL's hand.off is a fist: the curled fingers are not prongs; the wrist (a flat cut at
  // the lowest z) and the thumb are.
  const mesh::TriangleMesh m = Load("hand.off");
  absl::StatusOr<std::vector<Prong>> p = DetectProngs(m, {});
  ASSERT_TRUE(p.ok()) << p.status();
  EXPECT_GE(p->size(), 2u);
  const std::vector<Eigen::Vector3d> wrist = LowCaps(m, 2, 0.02);
  ASSERT_EQ(wrist.size(), 1u);
  EXPECT_LT(NearestTip(m, *p, wrist[0]), 0.15 * Diagonal(m));
}

TEST(ProngsTest, BadInput) {
  const mesh::TriangleMesh m = Strip(5);
  EXPECT_EQ(WatershedProngs(m, {1, 2}, 0.85).status().code(), absl::StatusCode::kInvalidArgument);
  std::vector<double> nan(m.vertices.size(), 1.0);
  nan[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(WatershedProngs(m, nan, 0.85).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(WatershedProngs(m, std::vector<double>(m.vertices.size(), 1.0), 0.0).status().code(),
            absl::StatusCode::kInvalidArgument);
  ProngOptions o;
  o.geodesic_sources = 0;
  EXPECT_EQ(DetectProngs(m, o).status().code(), absl::StatusCode::kInvalidArgument);
  o = ProngOptions();
  o.smoothness_ratio = 1.5;
  EXPECT_EQ(DetectProngs(m, o).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DetectProngs(mesh::TriangleMesh(), {}).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lightbone::meshopt
