#include "common/mesh/mesh.h"

#include <cmath>
#include <limits>
#include <string>
#include <utility>

#include "gtest/gtest.h"

namespace lightbone::mesh {
namespace {

TriangleMesh Tetrahedron() {
  TriangleMesh m;
  m.vertices = {{0, 0, 0}, {2, 0, 0}, {0, 4, 0}, {0, 0, 6}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return m;
}

TEST(MeshTest, BoundsCoverReferencedVerticesOnly) {
  TriangleMesh m = Tetrahedron();
  m.vertices.push_back({100, -100, 100});  // not used by any face
  const Bounds b = ComputeBounds(m);
  EXPECT_EQ(b.min, (Vec3{0, 0, 0}));
  EXPECT_EQ(b.max, (Vec3{2, 4, 6}));
  m.faces.clear();  // no faces: all vertices count
  const Bounds all = ComputeBounds(m);
  EXPECT_EQ(all.min, (Vec3{0, -100, 0}));
  EXPECT_EQ(all.max, (Vec3{100, 4, 100}));
}

TEST(MeshTest, ValidateAcceptsGoodAndDegenerateMeshes) {
  TriangleMesh m = Tetrahedron();
  EXPECT_TRUE(Validate(m).ok());
  m.faces.push_back({1, 1, 1});  // zero-area faces are allowed
  EXPECT_TRUE(Validate(m).ok());
}

TEST(MeshTest, ValidateNamesTheProblem) {
  TriangleMesh empty;
  absl::Status s = Validate(empty);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("no triangles"), std::string::npos) << s;

  TriangleMesh bad_index = Tetrahedron();
  bad_index.faces[2][1] = 9001;
  s = Validate(bad_index);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(std::string(s.message()), "face 2 index 9001 >= 4 vertices");

  TriangleMesh nan = Tetrahedron();
  nan.vertices[3][1] = std::numeric_limits<float>::quiet_NaN();
  s = Validate(nan);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("vertex 3"), std::string::npos) << s;

  TriangleMesh inf = Tetrahedron();
  inf.vertices[0][0] = std::numeric_limits<float>::infinity();
  EXPECT_EQ(Validate(inf).code(), absl::StatusCode::kInvalidArgument);

  MeshLimits small;
  small.max_vertices = 3;
  s = Validate(Tetrahedron(), small);
  EXPECT_EQ(s.code(), absl::StatusCode::kResourceExhausted);
  EXPECT_NE(std::string(s.message()).find("4 vertices"), std::string::npos) << s;
  small = MeshLimits{};
  small.max_faces = 2;
  EXPECT_EQ(Validate(Tetrahedron(), small).code(), absl::StatusCode::kResourceExhausted);
}

TEST(MeshTest, NormalizeCentersBoxAndFitsUnitSphere) {
  TriangleMesh m = Tetrahedron();
  m.vertices.push_back({1000, 1000, 1000});  // unreferenced: ignored
  ASSERT_TRUE(NormalizeToUnitSphere(&m).ok());
  const Bounds b = ComputeBounds(m);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(b.min[k] + b.max[k], 0, 1e-6);
  // Box center (1,2,3); farthest vertex (0,0,6) or (0,4,0)... at distance sqrt(1+4+9).
  const double scale = 1 / std::sqrt(14.0);
  EXPECT_NEAR(m.vertices[3][2], 3 * scale, 1e-5);
  EXPECT_NEAR(m.vertices[1][0], 1 * scale, 1e-5);
  double max_r = 0;
  for (int v = 0; v < 4; ++v) {
    const Vec3& p = m.vertices[v];
    max_r = std::max(max_r, std::sqrt(double(p[0]) * p[0] + p[1] * p[1] + p[2] * p[2]));
  }
  EXPECT_LE(max_r, 1.0);
  EXPECT_NEAR(max_r, 1.0, 1e-5);
}

TEST(MeshTest, NormalizeRefusesPointLikeMesh) {
  TriangleMesh m;
  m.vertices = {{1, 2, 3}, {1, 2, 3}, {1, 2, 3}};
  m.faces = {{0, 1, 2}};
  absl::Status s = NormalizeToUnitSphere(&m);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("no extent"), std::string::npos) << s;
}

TEST(MeshTest, TransformAppliesLinearThenTranslation) {
  TriangleMesh m = Tetrahedron();
  // 90 degrees about z (x -> y), doubled, then moved by (1, 1, 1).
  Transform({0, -2, 0, 2, 0, 0, 0, 0, 2}, {1, 1, 1}, &m);
  EXPECT_EQ(m.vertices[0], (Vec3{1, 1, 1}));
  EXPECT_EQ(m.vertices[1], (Vec3{1, 5, 1}));
  EXPECT_EQ(m.vertices[2], (Vec3{-7, 1, 1}));
  EXPECT_EQ(m.vertices[3], (Vec3{1, 1, 13}));
  EXPECT_EQ(m.faces, Tetrahedron().faces);
}

TEST(MeshTest, SignedVolumeAndOrientOutward) {
  TriangleMesh m = Tetrahedron();  // outward winding, volume 2 * 4 * 6 / 6
  EXPECT_NEAR(SignedVolume(m), 8.0, 1e-12);
  EXPECT_FALSE(OrientOutward(&m));
  EXPECT_EQ(m.faces, Tetrahedron().faces);
  for (Face& f : m.faces) std::swap(f[0], f[1]);  // inside out
  EXPECT_NEAR(SignedVolume(m), -8.0, 1e-12);
  EXPECT_TRUE(OrientOutward(&m));
  EXPECT_NEAR(SignedVolume(m), 8.0, 1e-12);
  // Far from the origin the sum from the box centre stays exact for this float input.
  Transform({1, 0, 0, 0, 1, 0, 0, 0, 1}, {1000, -2000, 3000}, &m);
  EXPECT_NEAR(SignedVolume(m), 8.0, 1e-9);
}

}  // namespace
}  // namespace lightbone::mesh
