#include "common/mesh/roughness.h"

#include <cmath>
#include <string>
#include <utility>
#include <vector>

#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::mesh {
namespace {

// A unit cube of 12 triangles, each face stored with its own 4 corners (as many catalogue
// files do), consistently oriented outwards.
TriangleMesh SplitCornerCube() {
  TriangleMesh m;
  const int quads[6][4] = {{0, 1, 3, 2}, {4, 6, 7, 5}, {0, 4, 5, 1},
                           {2, 3, 7, 6}, {0, 2, 6, 4}, {1, 5, 7, 3}};
  for (const auto& q : quads) {
    const uint32_t base = static_cast<uint32_t>(m.vertices.size());
    for (int c : q) m.vertices.push_back({float(c & 1), float((c >> 1) & 1), float((c >> 2) & 1)});
    m.faces.push_back({base, base + 1, base + 2});
    m.faces.push_back({base, base + 2, base + 3});
  }
  return m;
}

TEST(RoughnessTest, CubeFoldsOnlyAtItsEdges) {
  const TriangleMesh cube = SplitCornerCube();
  ASSERT_TRUE(Validate(cube).ok());
  const Roughness r = MeasureRoughness(cube);
  EXPECT_EQ(r.edges, 18u);  // 12 cube edges + 6 face diagonals, corners welded
  // Edge length: 12 x 1 at 90 degrees, 6 x sqrt(2) flat.
  EXPECT_NEAR(r.flat_fraction, 6 * std::sqrt(2.0) / (12 + 6 * std::sqrt(2.0)), 1e-6);
  EXPECT_NEAR(r.p25_degrees, 0.0, 1e-6);
  EXPECT_NEAR(r.p75_degrees, 90.0, 1e-4);
}

TEST(RoughnessTest, InconsistentWindingDoesNotLookLikeAFold) {
  TriangleMesh cube = SplitCornerCube();
  std::swap(cube.faces[1][1], cube.faces[1][2]);  // one triangle turned inside out
  const Roughness r = MeasureRoughness(cube);
  EXPECT_NEAR(r.flat_fraction, 6 * std::sqrt(2.0) / (12 + 6 * std::sqrt(2.0)), 1e-6);
  EXPECT_NEAR(r.p75_degrees, 90.0, 1e-4);
}

TEST(RoughnessTest, NoInteriorEdgeGivesZeros) {
  TriangleMesh tri;
  tri.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 0}};
  tri.faces = {{0, 1, 2}, {0, 3, 1}};  // the second is degenerate once corners are welded
  const Roughness r = MeasureRoughness(tri);
  EXPECT_EQ(r.edges, 0u);
  EXPECT_EQ(r.p25_degrees, 0.0);
  EXPECT_EQ(r.flat_fraction, 0.0);
}

// Real meshes: clean surfaces (organic, finely tessellated; a CAD-like catalogue model)
// fold little over a quarter of their edge length; the robustness evaluation's vertex
// noise (3 % of the diagonal) makes every one of them fold by tens of degrees.
TEST(RoughnessTest, VertexNoiseIsRoughCleanMeshesAreNot) {
  std::vector<std::pair<std::string, TriangleMesh>> meshes;
  for (const char* name : {"pig.off", "bull.off", "armadillo.off", "elephant.off"}) {
    meshes.push_back({name, lightbone::testing::LoadCgalMesh(name)});
  }
  const std::string chair = lightbone::testing::FurnitureRoot() + "/Scopia/scopia/office_box/office_box.obj";
  ASSERT_TRUE(lightbone::testing::Exists(chair)) << lightbone::testing::MissingDataHint(chair);
  auto loaded = LoadMeshFile(chair);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  meshes.push_back({"office_box.obj", *loaded});
  for (const auto& [name, m] : meshes) {
    const Roughness clean = MeasureRoughness(m);
    EXPECT_LT(clean.p25_degrees, 10.0) << name;
    EXPECT_GT(clean.edges, 100u) << name;
    auto noisy = JitterVertices(m, 11);
    ASSERT_TRUE(noisy.ok()) << noisy.status();
    const Roughness rough = MeasureRoughness(*noisy);
    EXPECT_GT(rough.p25_degrees, 15.0) << name;
    EXPECT_LT(rough.flat_fraction, clean.flat_fraction + 1e-9) << name;
    // A similarity transform changes no angle.
    auto moved = RandomSimilarity(m, 5);
    ASSERT_TRUE(moved.ok()) << moved.status();
    EXPECT_NEAR(MeasureRoughness(*moved).median_degrees, clean.median_degrees, 0.5) << name;
  }
}

}  // namespace
}  // namespace lightbone::mesh
