// Tests of the area-weighted principal frame on real meshes (CGAL samples): a proper
// rotation, covariant under similarity transforms, independent of the tessellation.
#include "common/mesh/principal_frame.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <random>
#include <string>

#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::mesh {
namespace {

mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

// A random rotation (uniform quaternion) as a row-major matrix.
std::array<double, 9> RandomRotation(uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  double q[4], len = 0;
  for (double& c : q) {
    c = n(rng);
    len += c * c;
  }
  for (double& c : q) c /= std::sqrt(len);
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  return {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
          2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
          2 * (x * z - w * y),     2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
}

// Every triangle split into four at its edge midpoints (unshared midpoints suffice).
mesh::TriangleMesh Subdivided(const mesh::TriangleMesh& m) {
  mesh::TriangleMesh out;
  out.vertices = m.vertices;
  for (const mesh::Face& f : m.faces) {
    const uint32_t base = static_cast<uint32_t>(out.vertices.size());
    for (int e = 0; e < 3; ++e) {
      const mesh::Vec3& a = m.vertices[f[e]];
      const mesh::Vec3& b = m.vertices[f[(e + 1) % 3]];
      out.vertices.push_back({0.5f * (a[0] + b[0]), 0.5f * (a[1] + b[1]), 0.5f * (a[2] + b[2])});
    }
    // Midpoints m0 = (f0 f1), m1 = (f1 f2), m2 = (f2 f0).
    out.faces.push_back({f[0], base, base + 2});
    out.faces.push_back({base, f[1], base + 1});
    out.faces.push_back({base + 2, base + 1, f[2]});
    out.faces.push_back({base, base + 1, base + 2});
  }
  return out;
}

// Whether variance i is at least 5 % from its neighbours (its axis is then well defined).
bool Separated(const PrincipalFrame& f, int i) {
  const double lo = i > 0 ? (f.variances[i - 1] - f.variances[i]) / f.variances[i - 1] : 1;
  const double hi = i < 2 ? (f.variances[i] - f.variances[i + 1]) / f.variances[i] : 1;
  return std::min(lo, hi) >= 0.05;
}

// Axis i of `f` turned by the row-major rotation q, dotted with axis i of `g`.
double RotatedAxisDot(const PrincipalFrame& f, const PrincipalFrame& g,
                      const std::array<double, 9>& q, int i) {
  double dot = 0;
  for (int r = 0; r < 3; ++r) {
    double qa = 0;
    for (int k = 0; k < 3; ++k) qa += q[3 * r + k] * f.rotation[3 * i + k];
    dot += qa * g.rotation[3 * i + r];
  }
  return dot;
}

TEST(SurfacePrincipalFrame, ProperRotationSortedVariances) {
  for (const std::string name : {"pig.off", "elephant.off", "cube.off", "bunny00.off"}) {
    auto f = SurfacePrincipalFrame(Load(name));
    ASSERT_TRUE(f.ok()) << name << f.status();
    const std::array<double, 9>& r = f->rotation;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += r[3 * i + k] * r[3 * j + k];
        EXPECT_NEAR(dot, i == j ? 1.0 : 0.0, 1e-9) << name;
      }
    }
    const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                       r[2] * (r[3] * r[7] - r[4] * r[6]);
    EXPECT_NEAR(det, 1.0, 1e-9) << name;
    EXPECT_GE(f->variances[0], f->variances[1]) << name;
    EXPECT_GE(f->variances[1], f->variances[2]) << name;
    EXPECT_GT(f->variances[2], 0) << name;
    std::printf("%s: variances %.4g %.4g %.4g, smallest relative gap %.3f\n", name.c_str(),
                f->variances[0], f->variances[1], f->variances[2], SmallestRelativeGap(*f));
  }
  mesh::TriangleMesh flat;
  flat.vertices = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  flat.faces = {{0, 1, 2}};
  EXPECT_EQ(SurfacePrincipalFrame(flat).status().code(), absl::StatusCode::kInvalidArgument);
}

// Rotating, scaling and moving the mesh rotates the axes with it (up to their signs),
// scales the variances by s^2 and moves the centroid; where two variances are close the
// axes may swing, so the axes are compared only for the clearly separated ones.
TEST(SurfacePrincipalFrame, CovariantUnderSimilarity) {
  for (const std::string name : {"pig.off", "elephant.off", "camel.off", "man.off"}) {
    const mesh::TriangleMesh m = Load(name);
    auto f = SurfacePrincipalFrame(m);
    ASSERT_TRUE(f.ok()) << f.status();
    for (uint32_t seed : {1u, 2u, 3u}) {
      const std::array<double, 9> q = RandomRotation(seed);
      const double s = 0.25 * (seed + 1);
      const mesh::Vec3 t = {3.0f * seed, -40.0f, 7.5f};
      std::array<float, 9> lin;
      for (int i = 0; i < 9; ++i) lin[i] = static_cast<float>(s * q[i]);
      mesh::TriangleMesh posed = m;
      mesh::Transform(lin, t, &posed);
      auto g = SurfacePrincipalFrame(posed);
      ASSERT_TRUE(g.ok()) << g.status();
      for (int i = 0; i < 3; ++i) {
        EXPECT_NEAR(g->variances[i], s * s * f->variances[i], 1e-4 * s * s * f->variances[0])
            << name << " seed " << seed;
        double moved = t[i];
        for (int k = 0; k < 3; ++k) moved += s * q[3 * i + k] * f->centroid[k];
        EXPECT_NEAR(g->centroid[i], moved, 1e-4 * (std::abs(moved) + s)) << name;
      }
      for (int i = 0; i < 3; ++i) {
        if (!Separated(*f, i)) continue;
        EXPECT_GT(std::abs(RotatedAxisDot(*f, *g, q, i)), 0.999)
            << name << " seed " << seed << " axis " << i;
      }
    }
  }
}

// With skewness signs the axes turn with the model, signs included (asymmetric models).
TEST(SurfacePrincipalFrame, SkewnessSignsTurnWithTheModel) {
  for (const std::string name : {"pig.off", "elephant.off", "camel.off"}) {
    const mesh::TriangleMesh m = Load(name);
    auto f = SurfacePrincipalFrame(m, AxisSigns::kSkewness);
    ASSERT_TRUE(f.ok()) << f.status();
    for (uint32_t seed : {4u, 5u, 6u}) {
      const std::array<double, 9> q = RandomRotation(seed);
      std::array<float, 9> lin;
      for (int i = 0; i < 9; ++i) lin[i] = static_cast<float>(q[i]);
      mesh::TriangleMesh posed = m;
      mesh::Transform(lin, {1.0f, 2.0f, 3.0f}, &posed);
      auto g = SurfacePrincipalFrame(posed, AxisSigns::kSkewness);
      ASSERT_TRUE(g.ok()) << g.status();
      for (int i = 0; i < 3; ++i) {
        if (!Separated(*f, i)) continue;
        EXPECT_GT(RotatedAxisDot(*f, *g, q, i), 0.999)  // same sign
            << name << " seed " << seed << " axis " << i;
      }
    }
  }
}

// The moments are those of the continuous surface, so splitting every triangle in four
// (which quadruples the vertex density unevenly across the model) changes nothing.
TEST(SurfacePrincipalFrame, IndependentOfTessellation) {
  for (const std::string name : {"pig.off", "elephant.off"}) {
    const mesh::TriangleMesh m = Load(name);
    auto f = SurfacePrincipalFrame(m);
    auto g = SurfacePrincipalFrame(Subdivided(m));
    ASSERT_TRUE(f.ok() && g.ok());
    for (int i = 0; i < 3; ++i) {
      EXPECT_NEAR(g->variances[i], f->variances[i], 1e-5 * f->variances[0]) << name;
      EXPECT_NEAR(g->centroid[i], f->centroid[i], 1e-5) << name;
    }
    for (int i = 0; i < 9; ++i) EXPECT_NEAR(std::abs(g->rotation[i]), std::abs(f->rotation[i]), 1e-4);
  }
}

}  // namespace
}  // namespace lightbone::mesh
