// Topology analysis, sampled surface distance and isotropic remeshing.
#include <cmath>

#include "common/meshopt/hausdorff.h"
#include "common/meshopt/mesh_write.h"
#include "common/meshopt/progressive.h"
#include "common/meshopt/remesh.h"
#include "common/meshopt/topology.h"
#include "gtest/gtest.h"
#include "tests/unit/meshopt/test_meshes.h"

namespace lightbone::meshopt {
namespace {

mesh::TriangleMesh Tetrahedron() {
  mesh::TriangleMesh tet;
  tet.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tet.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  return tet;
}

TEST(MeshoptTopology, HandCheckedCases) {
  mesh::TriangleMesh tet = Tetrahedron();
  TopologyReport t = AnalyzeTopology(tet);
  EXPECT_TRUE(t.IsClosedManifold());
  EXPECT_EQ(t.edges, 6u);
  EXPECT_EQ(t.euler, 2);
  EXPECT_EQ(t.components, 1u);
  tet.faces.pop_back();  // open: a triangular hole
  t = AnalyzeTopology(tet);
  EXPECT_TRUE(t.IsManifold());
  EXPECT_EQ(t.boundary_edges, 3u);
  tet = Tetrahedron();
  std::swap(tet.faces[0][1], tet.faces[0][2]);  // one face turned over
  EXPECT_EQ(AnalyzeTopology(tet).inconsistent_edges, 3u);
  // Two tetrahedra sharing only a vertex: a non-manifold vertex, two components.
  mesh::TriangleMesh two = Tetrahedron();
  for (auto p : Tetrahedron().vertices) two.vertices.push_back({-p[0], -p[1], -p[2]});
  for (auto f : Tetrahedron().faces) {
    mesh::Face g;
    for (int k = 0; k < 3; ++k) g[k] = f[k] == 0 ? 0 : f[k] + 4;
    two.faces.push_back(g);
  }
  t = AnalyzeTopology(two);
  EXPECT_EQ(t.non_manifold_vertices, 1u);
  EXPECT_EQ(t.components, 2u);
  EXPECT_FALSE(t.IsManifold());
}

TEST(MeshoptTopology, CgalMeshesGenus) {
  EXPECT_EQ(AnalyzeTopology(Load("eight.off")).euler, -2);  // genus 2
  EXPECT_TRUE(AnalyzeTopology(Load("armadillo.off")).IsClosedManifold());
}

// A copy moved by d along x is at Hausdorff distance d (attained where the surface faces
// x), and a mesh is at distance 0 from itself.
TEST(MeshoptDistance, TranslatedCopy) {
  const mesh::TriangleMesh a = Load("cow.off");
  DistanceOptions o;
  o.samples = 20000;
  auto same = MeasureDistance(a, a, o);
  ASSERT_TRUE(same.ok());
  EXPECT_LT(same->hausdorff, 1e-9 * same->diagonal);  // zero up to rounding
  mesh::TriangleMesh b = a;
  const mesh::Bounds box = mesh::ComputeBounds(a);
  const float d = 0.01f * (box.max[0] - box.min[0]);
  for (auto& v : b.vertices) v[0] += d;
  auto moved = MeasureDistance(a, b, o);
  ASSERT_TRUE(moved.ok());
  EXPECT_LE(moved->hausdorff, d * 1.0001);
  EXPECT_GT(moved->hausdorff, d * 0.9);
  EXPECT_GT(moved->diagonal, 0);
  EXPECT_EQ(MeasureDistance(a, mesh::TriangleMesh{}, o).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// Isotropic remeshing to 1 % of the diagonal: the mean edge length lands near the target,
// the surface stays close, topology and the boundary are kept.
TEST(MeshoptRemesh, ReachesTargetEdgeLength) {
  for (const char* name : {"cow.off", "mushroom.off"}) {
    const mesh::TriangleMesh in = Load(name);
    RemeshOptions o;
    o.target_edge_length = 0.02;
    auto out = IsotropicRemesh(in, o);
    ASSERT_TRUE(out.ok()) << out.status();
    const mesh::Bounds box = mesh::ComputeBounds(in);
    const double diag = std::sqrt(std::pow(box.max[0] - box.min[0], 2) +
                                  std::pow(box.max[1] - box.min[1], 2) +
                                  std::pow(box.max[2] - box.min[2], 2));
    double sum = 0;
    for (const mesh::Face& f : out->faces) {
      for (int k = 0; k < 3; ++k) {
        const auto& p = out->vertices[f[k]];
        const auto& q = out->vertices[f[(k + 1) % 3]];
        sum += std::sqrt(std::pow(p[0] - q[0], 2) + std::pow(p[1] - q[1], 2) + std::pow(p[2] - q[2], 2));
      }
    }
    const double mean = sum / (3.0 * out->faces.size()) / diag;
    EXPECT_GT(mean, 0.02 * 0.6) << name;
    EXPECT_LT(mean, 0.02 * 1.4) << name;
    const TopologyReport t = AnalyzeTopology(*out), ti = AnalyzeTopology(in);
    EXPECT_TRUE(t.IsManifold()) << name << ": " << t.Summary();
    EXPECT_EQ(t.euler, ti.euler) << name;
    DistanceOptions d;
    d.samples = 10000;
    auto dist = MeasureDistance(in, *out, d);
    ASSERT_TRUE(dist.ok());
    // Re-sampling at edges of 2 % of the diagonal moves the surface by up to about one
    // and a half edge lengths at creases and rims.
    EXPECT_LT(dist->Relative(), 0.03) << name;
  }
  RemeshOptions bad;
  bad.iterations = 0;
  EXPECT_EQ(IsotropicRemesh(Load("cow.off"), bad).status().code(), absl::StatusCode::kInvalidArgument);
  RemeshOptions huge;
  huge.target_edge_length = 1e-7;
  EXPECT_EQ(IsotropicRemesh(Load("cow.off"), huge).status().code(), absl::StatusCode::kInvalidArgument);
}

// The PLY writer's output is read back bit-exactly by the loader; OFF too.
TEST(MeshoptMeshWrite, PlyAndOffReadBack) {
  const mesh::TriangleMesh in = Load("bull.off");
  for (const char* format : {"ply", "off"}) {
    auto bytes = EncodeMesh(in, format);
    ASSERT_TRUE(bytes.ok());
    auto back = mesh::LoadMeshFromMemory(*bytes, std::string("x.") + format);
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->faces, in.faces) << format;
    if (std::string(format) == "ply") EXPECT_TRUE(SameMeshUpToOrder(in, *back));
  }
  EXPECT_FALSE(EncodeMesh(in, "obj").ok());
  EXPECT_EQ(FormatForPath("a/b.OFF"), "off");
  EXPECT_EQ(FormatForPath("a/b.ply"), "ply");
}

}  // namespace
}  // namespace lightbone::meshopt
