// Curvature (common/meshopt/curvature.h) against analytic values on a sphere and a torus
// built here, and Gauss-Bonnet on real CGAL meshes.
#include "common/meshopt/curvature.h"

#include <cmath>

#include <Eigen/Geometry>

#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/unit/surface_features/shapes.h"
#include "tests/util/test_data.h"

namespace lightbone::meshopt {
namespace {

Eigen::Vector3d P(const mesh::TriangleMesh& m, size_t i) {
  return Eigen::Vector3d(m.vertices[i][0], m.vertices[i][1], m.vertices[i][2]);
}

// Barycentric vertex areas (a third of each incident face).
std::vector<double> VertexAreas(const mesh::TriangleMesh& m) {
  std::vector<double> a(m.vertices.size(), 0);
  for (const mesh::Face& f : m.faces) {
    const double area = 0.5 * (P(m, f[1]) - P(m, f[0])).cross(P(m, f[2]) - P(m, f[0])).norm();
    for (int k = 0; k < 3; ++k) a[f[k]] += area / 3;
  }
  return a;
}

TEST(CurvatureTest, SphereHasConstantPositiveCurvature) {
  const double r = 2.0;
  const mesh::TriangleMesh m = test_shapes::Sphere(r, 4);
  absl::StatusOr<std::vector<VertexCurvature>> c = ComputeCurvature(m);
  ASSERT_TRUE(c.ok()) << c.status();
  ASSERT_EQ(c->size(), m.vertices.size());
  double sum = 0;
  for (size_t i = 0; i < c->size(); ++i) {
    const VertexCurvature& v = (*c)[i];
    // A 2562-vertex icosphere (edge ~ 0.065 r, irregular triangles near the 12 valence-5
    // vertices): each estimate within 7 % of 1/r, their average within 1 %.
    EXPECT_NEAR(v.k1, 1 / r, 0.07 / r) << i;
    EXPECT_NEAR(v.k2, 1 / r, 0.07 / r) << i;
    EXPECT_NEAR(v.mean, 1 / r, 0.07 / r) << i;
    EXPECT_NEAR(v.gaussian, 1 / (r * r), 0.14 / (r * r)) << i;
    sum += v.mean;
    EXPECT_GE(v.k1, v.k2);
    // Frame: unit, orthogonal, normal radial.
    EXPECT_NEAR(v.dir1.norm(), 1, 1e-9);
    EXPECT_NEAR(v.dir1.dot(v.dir2), 0, 1e-9);
    EXPECT_GT(v.normal.dot(P(m, i).normalized()), 0.999);
  }
  EXPECT_NEAR(sum / c->size(), 1 / r, 0.01 / r);
}

TEST(CurvatureTest, TorusMatchesAnalyticCurvatures) {
  const double R = 2.0, r = 0.5;
  const int nu = 160, nv = 48;
  const mesh::TriangleMesh m = test_shapes::Torus(R, r, nu, nv);
  absl::StatusOr<std::vector<VertexCurvature>> c = ComputeCurvature(m);
  ASSERT_TRUE(c.ok()) << c.status();
  for (int i = 0; i < nu; i += 7) {
    for (int j = 0; j < nv; ++j) {
      const double w = 2 * M_PI * j / nv;
      // Principal curvatures of a torus: 1/r around the tube, cos w / (R + r cos w) along
      // the ring.
      const double tube = 1 / r, ring = std::cos(w) / (R + r * std::cos(w));
      const VertexCurvature& v = (*c)[i * nv + j];
      EXPECT_NEAR(v.k1, tube, 0.05 * tube) << i << " " << j;
      EXPECT_NEAR(v.k2, ring, 0.05) << i << " " << j;
      EXPECT_NEAR(v.mean, 0.5 * (tube + ring), 0.05) << i << " " << j;
      EXPECT_NEAR(v.gaussian, tube * ring, 0.1) << i << " " << j;
    }
  }
  // Directions on the outer equator (u = 0, w = 0): k1 around the tube (along z), k2
  // along the ring (along y).
  const VertexCurvature& outer = (*c)[0];
  EXPECT_GT(std::abs(outer.dir1.z()), 0.98);
  EXPECT_GT(std::abs(outer.dir2.y()), 0.98);
  // Inner equator: saddle.
  EXPECT_LT((*c)[nv / 2].gaussian, 0);
}

TEST(CurvatureTest, MeanCurvatureNormalIntegratesToZeroOnRealMeshes) {
  // For a closed surface the integral of the mean curvature normal H n dA vanishes (it is
  // the gradient of the area under a translation). Per-vertex estimates on the irregular
  // CGAL meshes are noisy, so this holds only relative to the integral of |H|.
  for (const char* name : {"cow.off", "elephant.off", "hand.off"}) {
    const std::string path = testing::CgalMesh(name);
    absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
    ASSERT_TRUE(m.ok()) << testing::MissingDataHint(path);
    absl::StatusOr<std::vector<VertexCurvature>> c = ComputeCurvature(*m);
    ASSERT_TRUE(c.ok()) << c.status();
    const std::vector<double> area = VertexAreas(*m);
    Eigen::Vector3d vec = Eigen::Vector3d::Zero();
    double abs_total = 0, signed_total = 0;
    for (size_t i = 0; i < c->size(); ++i) {
      vec += (*c)[i].mean * area[i] * (*c)[i].normal;
      abs_total += std::abs((*c)[i].mean) * area[i];
      signed_total += (*c)[i].mean * area[i];
    }
    EXPECT_LT(vec.norm(), 0.1 * abs_total) << name;
    // Outward faces: a closed shape is convex on balance (integral of H > 0).
    EXPECT_GT(signed_total, 0) << name;
  }
}

TEST(CurvatureTest, RealSphereMeanCurvatureIsInverseRadius) {
  const std::string path = testing::CgalMesh("sphere.off");
  absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
  ASSERT_TRUE(m.ok()) << testing::MissingDataHint(path);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < m->vertices.size(); ++i) centre += P(*m, i);
  centre /= m->vertices.size();
  double radius = 0;
  for (size_t i = 0; i < m->vertices.size(); ++i) radius += (P(*m, i) - centre).norm();
  radius /= m->vertices.size();
  absl::StatusOr<std::vector<VertexCurvature>> c = ComputeCurvature(*m);
  ASSERT_TRUE(c.ok()) << c.status();
  for (const VertexCurvature& v : *c) EXPECT_NEAR(v.mean * radius, 1.0, 0.1);
}

TEST(CurvatureTest, SmoothingKeepsTheSphereAndReducesNoise) {
  mesh::TriangleMesh m = test_shapes::Sphere(1.0, 3);
  // Radial noise of 0.5 % makes the raw estimate scatter.
  for (size_t i = 0; i < m.vertices.size(); ++i) {
    const float s = 1.0f + 0.005f * static_cast<float>(((i * 2654435761u) % 1000) / 500.0 - 1.0);
    for (int k = 0; k < 3; ++k) m.vertices[i][k] *= s;
  }
  auto spread = [&](int passes) {
    CurvatureOptions o;
    o.smoothing_passes = passes;
    absl::StatusOr<std::vector<VertexCurvature>> c = ComputeCurvature(m, o);
    EXPECT_TRUE(c.ok());
    double sum = 0, sum2 = 0;
    for (const VertexCurvature& v : *c) {
      sum += v.mean;
      sum2 += v.mean * v.mean;
    }
    const double mean = sum / c->size();
    EXPECT_NEAR(mean, 1.0, 0.05) << passes;
    return std::sqrt(std::max(0.0, sum2 / c->size() - mean * mean));
  };
  EXPECT_LT(spread(3), 0.5 * spread(0));
}

TEST(CurvatureTest, BadInput) {
  mesh::TriangleMesh empty;
  EXPECT_EQ(ComputeCurvature(empty).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh m = test_shapes::Sphere(1.0, 1);
  m.faces[0][1] = 9999;
  EXPECT_EQ(ComputeCurvature(m).status().code(), absl::StatusCode::kInvalidArgument);
  CurvatureOptions o;
  o.smoothing_passes = -1;
  EXPECT_EQ(ComputeCurvature(test_shapes::Sphere(1.0, 1), o).status().code(),
            absl::StatusCode::kInvalidArgument);
  // Degenerate faces are tolerated (zero curvature contribution), never NaN.
  mesh::TriangleMesh d = test_shapes::Sphere(1.0, 1);
  d.faces.push_back({0, 0, 1});
  absl::StatusOr<std::vector<VertexCurvature>> c = ComputeCurvature(d);
  ASSERT_TRUE(c.ok());
  for (const VertexCurvature& v : *c) EXPECT_TRUE(std::isfinite(v.mean));
}

}  // namespace
}  // namespace lightbone::meshopt
