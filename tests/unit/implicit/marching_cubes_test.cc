#include "common/implicit/marching_cubes.h"

#include <cmath>

#include "common/implicit/rbf.h"
#include "common/implicit/sampling.h"
#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/unit/implicit/geometry_util.h"
#include "tests/util/test_data.h"

namespace lightbone::implicit {
namespace {

using Eigen::Vector3d;

ScalarGrid Analytic(int n, const std::function<double(const Vector3d&)>& f) {
  ScalarGrid g;
  g.dims = {n, n, n};
  g.origin = Vector3d::Constant(-1.5);
  g.spacing = 3.0 / (n - 1);
  g.values.resize(static_cast<size_t>(n) * n * n);
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) g.values[g.Index(x, y, z)] = static_cast<float>(f(g.Position(x, y, z)));
  return g;
}

TEST(MarchingCubesTest, SphereIsClosedOrientedGenusZero) {
  // f = 1 - |x|: larger inside, like the RBF implicits.
  const ScalarGrid g = Analytic(40, [](const Vector3d& p) { return 1.0 - p.norm(); });
  auto m = ExtractIsosurface(g, 0.0);
  ASSERT_TRUE(m.ok()) << m.status();
  const MeshTopology t = AnalyzeTopology(*m);
  EXPECT_TRUE(t.ClosedManifold()) << t.boundary_edges << " " << t.non_manifold_edges << " "
                                  << t.misoriented_edges << " " << t.non_manifold_vertices;
  EXPECT_EQ(t.components, 1);
  EXPECT_EQ(t.euler_characteristic, 2);
  EXPECT_EQ(t.vertices, m->vertices.size());  // welded: no unused or duplicate vertices
  // Outward orientation: positive volume close to 4/3 pi (PL interpolation cuts corners).
  const double vol = testing_util::SignedVolume(*m);
  EXPECT_NEAR(vol, 4.0 / 3.0 * M_PI, 0.05 * 4.0 / 3.0 * M_PI);
  for (const auto& v : m->vertices) EXPECT_NEAR(Vector3d(v[0], v[1], v[2]).norm(), 1.0, 0.02);
  // The opposite convention flips the orientation only.
  IsosurfaceOptions o;
  o.inside_is_greater = false;
  ScalarGrid neg = g;
  for (float& v : neg.values) v = -v;
  auto flipped = ExtractIsosurface(neg, 0.0, o);
  ASSERT_TRUE(flipped.ok());
  EXPECT_EQ(flipped->faces.size(), m->faces.size());
  EXPECT_NEAR(testing_util::SignedVolume(*flipped), vol, 1e-3 * vol);
}

TEST(MarchingCubesTest, TorusHasEulerCharacteristicZero) {
  const ScalarGrid g = Analytic(48, [](const Vector3d& p) {
    const double q = std::hypot(p.x(), p.y()) - 0.8;
    return 0.3 - std::hypot(q, p.z());
  });
  auto m = ExtractIsosurface(g, 0.0);
  ASSERT_TRUE(m.ok());
  const MeshTopology t = AnalyzeTopology(*m);
  EXPECT_TRUE(t.ClosedManifold());
  EXPECT_EQ(t.euler_characteristic, 0);
  EXPECT_EQ(t.components, 1);
}

TEST(MarchingCubesTest, SamplesOnTheLevelAndSaddlesStayManifold) {
  // Many samples exactly at the level (integer-valued field) and saddle configurations
  // (a product field) are the ambiguous cases of plain marching cubes.
  ScalarGrid g = Analytic(21, [](const Vector3d& p) {
    return std::round(4 * std::sin(3 * p.x()) * std::sin(3 * p.y()) * std::sin(3 * p.z()));
  });
  for (double level : {0.0, 1.0, -1.0, 0.5}) {
    auto m = ExtractIsosurface(g, level);
    ASSERT_TRUE(m.ok());
    const MeshTopology t = AnalyzeTopology(*m);
    EXPECT_EQ(t.non_manifold_edges, 0u) << level;
    EXPECT_EQ(t.misoriented_edges, 0u) << level;
    EXPECT_EQ(t.non_manifold_vertices, 0u) << level;
  }
}

TEST(MarchingCubesTest, RbfLevelSetsOfRealMeshesAreClosedManifolds) {
  for (const char* name : {"pig.off", "eight.off", "hand.off"}) {
    auto mesh = mesh::LoadMeshFile(lightbone::testing::CgalMesh(name));
    ASSERT_TRUE(mesh.ok()) << mesh.status();
    auto fit = FitRbf(*mesh, {});
    ASSERT_TRUE(fit.ok()) << fit.status();
    GridOptions go;
    go.resolution = 56;
    go.margin = 0.1;
    auto grid = SampleImplicit(*fit, go);
    ASSERT_TRUE(grid.ok());
    // Along the grid boundary f must be negative for the surface to close inside it.
    bool boundary_outside = true;
    const int n = grid->dims[0];
    for (int a = 0; a < n; ++a)
      for (int b = 0; b < n; ++b)
        boundary_outside = boundary_outside && grid->values[grid->Index(0, a, b)] < 0 &&
                           grid->values[grid->Index(n - 1, a, b)] < 0 &&
                           grid->values[grid->Index(a, 0, b)] < 0 &&
                           grid->values[grid->Index(a, n - 1, b)] < 0 &&
                           grid->values[grid->Index(a, b, 0)] < 0 &&
                           grid->values[grid->Index(a, b, n - 1)] < 0;
    for (double level : {0.0, 0.5}) {
      auto iso = ExtractIsosurface(*grid, level);
      ASSERT_TRUE(iso.ok());
      ASSERT_GT(iso->faces.size(), 100u) << name;
      const MeshTopology t = AnalyzeTopology(*iso);
      EXPECT_EQ(t.non_manifold_edges, 0u) << name;
      EXPECT_EQ(t.misoriented_edges, 0u) << name;
      EXPECT_EQ(t.non_manifold_vertices, 0u) << name;
      if (boundary_outside) EXPECT_EQ(t.boundary_edges, 0u) << name << " level " << level;
      // Outward: f grows inside, the normals point to lower f.
      EXPECT_GT(testing_util::SignedVolume(*iso), 0) << name;
    }
  }
}

TEST(MarchingCubesTest, UnknownSamplesOpenTheSurfaceThere) {
  ScalarGrid g = Analytic(30, [](const Vector3d& p) { return 1.0 - p.norm(); });
  g.known.assign(g.values.size(), 1);
  // Unobserved slab x > 0.5: the sphere's cap there is missing, the rest stays manifold.
  for (int z = 0; z < 30; ++z)
    for (int y = 0; y < 30; ++y)
      for (int x = 0; x < 30; ++x)
        if (g.Position(x, y, z).x() > 0.5) g.known[g.Index(x, y, z)] = 0;
  auto m = ExtractIsosurface(g, 0.0);
  ASSERT_TRUE(m.ok());
  const MeshTopology t = AnalyzeTopology(*m);
  EXPECT_GT(t.boundary_edges, 0u);
  EXPECT_EQ(t.non_manifold_edges, 0u);
  EXPECT_EQ(t.misoriented_edges, 0u);
  for (const auto& v : m->vertices) EXPECT_LT(v[0], 0.5 + 1e-6);
  // NaN samples count as unknown.
  ScalarGrid nan = Analytic(30, [](const Vector3d& p) { return 1.0 - p.norm(); });
  nan.values[nan.Index(15, 15, 5)] = std::nanf("");
  auto mn = ExtractIsosurface(nan, 0.0);
  ASSERT_TRUE(mn.ok());
  EXPECT_GT(AnalyzeTopology(*mn).boundary_edges, 0u);
}

TEST(MarchingCubesTest, BadGrids) {
  ScalarGrid g = Analytic(8, [](const Vector3d& p) { return 1.0 - p.norm(); });
  ScalarGrid small = g;
  small.dims = {1, 8, 8};
  EXPECT_EQ(ExtractIsosurface(small, 0).status().code(), absl::StatusCode::kInvalidArgument);
  ScalarGrid short_values = g;
  short_values.values.pop_back();
  EXPECT_EQ(ExtractIsosurface(short_values, 0).status().code(), absl::StatusCode::kInvalidArgument);
  ScalarGrid bad_known = g;
  bad_known.known.assign(5, 1);
  EXPECT_EQ(ExtractIsosurface(bad_known, 0).status().code(), absl::StatusCode::kInvalidArgument);
  ScalarGrid bad_spacing = g;
  bad_spacing.spacing = 0;
  EXPECT_EQ(ExtractIsosurface(bad_spacing, 0).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ExtractIsosurface(g, std::nan("")).status().code(), absl::StatusCode::kInvalidArgument);
  ScalarGrid huge = g;
  huge.dims = {1 << 12, 1 << 12, 1 << 12};
  EXPECT_EQ(ExtractIsosurface(huge, 0).status().code(), absl::StatusCode::kInvalidArgument);
  auto empty = ExtractIsosurface(g, 5.0);  // level above every sample: nothing
  ASSERT_TRUE(empty.ok());
  EXPECT_TRUE(empty->faces.empty());
}

}  // namespace
}  // namespace lightbone::implicit
