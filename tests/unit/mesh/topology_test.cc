// Tests of the surface topology (components, boundary loops, genus) on real meshes,
// including holes that touch at a corner and meshes whose corners are repeated per face.
#include "common/mesh/topology.h"

#include <array>
#include <map>
#include <random>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::mesh {
namespace {

TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

TEST(SurfaceTopology, ClosedCgalMeshes) {
  for (auto [name, genus] : std::vector<std::pair<const char*, int>>{
           {"sphere.off", 0}, {"knot1.off", 1}, {"eight.off", 2}, {"elephant.off", 3}}) {
    const SurfaceTopology t = ComputeSurfaceTopology(Load(name));
    EXPECT_EQ(t.genus, genus) << name;
    EXPECT_EQ(t.components, 1) << name;
    EXPECT_EQ(t.boundary_loops, 0) << name;
    EXPECT_EQ(t.pinched_vertices, 0) << name;
    EXPECT_EQ(t.vertices - t.edges + t.faces, 2 - 2 * genus) << name;
  }
}

TEST(SurfaceTopology, OpenCgalMeshes) {
  // Boundary loops are counted, not taken for handles: the pig's open soles and the
  // elephant with holes cut in its skin (the closed elephant's genus 3 kept).
  for (auto [name, loops, genus] : std::vector<std::tuple<const char*, int, int>>{
           {"cylinder.off", 1, 0}, {"pig.off", 7, 0}, {"elephant-with-holes.off", 106, 3}}) {
    const SurfaceTopology t = ComputeSurfaceTopology(Load(name));
    EXPECT_EQ(t.boundary_loops, loops) << name;
    EXPECT_EQ(t.genus, genus) << name;
    EXPECT_EQ(t.components, 1) << name;
  }
}

TEST(SurfaceTopology, HolesTouchingAtCornersKeepTheGenus) {
  // eight.off with faces deleted so that no two deleted faces share an edge but many
  // share a corner: each shared corner is a pinched vertex (two fans). Counting it once
  // would add half a handle per contact.
  const TriangleMesh m = Load("eight.off");
  ASSERT_FALSE(m.faces.empty());
  std::map<std::pair<uint32_t, uint32_t>, int> deleted_edges;
  auto key = [](uint32_t a, uint32_t b) { return std::make_pair(std::min(a, b), std::max(a, b)); };
  std::vector<char> drop(m.faces.size(), 0);
  std::mt19937_64 rng(7);
  int deleted = 0;
  for (int tries = 0; tries < 20000 && deleted < static_cast<int>(m.faces.size()) / 8; ++tries) {
    const size_t f = rng() % m.faces.size();
    const Face& t = m.faces[f];
    if (drop[f] || deleted_edges.count(key(t[0], t[1])) || deleted_edges.count(key(t[1], t[2])) ||
        deleted_edges.count(key(t[2], t[0]))) {
      continue;
    }
    drop[f] = 1;
    ++deleted;
    for (int k = 0; k < 3; ++k) deleted_edges[key(t[k], t[(k + 1) % 3])] = 1;
  }
  TriangleMesh holes;
  holes.vertices = m.vertices;
  for (size_t f = 0; f < m.faces.size(); ++f)
    if (!drop[f]) holes.faces.push_back(m.faces[f]);
  const SurfaceTopology t = ComputeSurfaceTopology(holes);
  ASSERT_GT(t.pinched_vertices, 10) << "the case is not exercised";
  EXPECT_EQ(t.genus, 2);
  EXPECT_GE(t.components, 1);  // a face whose three neighbours went is a component of its own
  EXPECT_GT(t.boundary_loops, 0);
  EXPECT_LT(t.boundary_loops, deleted);  // loops through a shared corner are one
  // chi = 2 C - 2 g - b on the split surface, exactly.
  EXPECT_EQ(t.vertices - t.edges + t.faces, 2 * t.components - 2 * t.genus - t.boundary_loops);
}

TEST(SurfaceTopology, RepeatedCornersAreWeldedByPosition) {
  // The eight as a triangle soup (three vertices per face): by index it is one component
  // per face; by position it is the eight again.
  const TriangleMesh m = Load("eight.off");
  TriangleMesh soup;
  for (const Face& f : m.faces) {
    const uint32_t base = static_cast<uint32_t>(soup.vertices.size());
    for (uint32_t v : f) soup.vertices.push_back(m.vertices[v]);
    soup.faces.push_back({base, base + 1, base + 2});
  }
  const SurfaceTopology by_index = ComputeSurfaceTopology(soup, VertexIdentity::kIndex);
  EXPECT_EQ(by_index.components, static_cast<int>(m.faces.size()));
  EXPECT_EQ(by_index.genus, 0);
  const SurfaceTopology welded = ComputeSurfaceTopology(soup, VertexIdentity::kPosition);
  EXPECT_EQ(welded.components, 1);
  EXPECT_EQ(welded.genus, 2);
  EXPECT_EQ(welded.boundary_loops, 0);
}

TEST(SurfaceTopology, TwoSolidsTouchingAtOneVertex) {
  // Two copies of the eight, the second moved so that one of its vertices lands on one of
  // the first's: one pinched vertex, two edge-connected components, genus 2 + 2.
  const TriangleMesh m = Load("eight.off");
  ASSERT_FALSE(m.faces.empty());
  TriangleMesh two = m;
  const Vec3 a = m.vertices[m.faces[0][0]];
  // The vertex of the copy that lands on `a`: the one farthest from it, so that nothing
  // else of the copy meets the original there.
  uint32_t far = 0;
  float best = -1;
  for (uint32_t v = 0; v < m.vertices.size(); ++v) {
    const float dx = m.vertices[v][0] - a[0], dy = m.vertices[v][1] - a[1];
    const float dz = m.vertices[v][2] - a[2], d2 = dx * dx + dy * dy + dz * dz;
    if (d2 > best) best = d2, far = v;
  }
  const Vec3& b = m.vertices[far];
  const Vec3 shift{a[0] - b[0], a[1] - b[1], a[2] - b[2]};
  const uint32_t base = static_cast<uint32_t>(two.vertices.size());
  for (const Vec3& p : m.vertices)
    two.vertices.push_back({p[0] + shift[0], p[1] + shift[1], p[2] + shift[2]});
  two.vertices[base + far] = a;  // exactly, whatever the rounding of the shift
  for (const Face& f : m.faces) two.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  const SurfaceTopology t = ComputeSurfaceTopology(two, VertexIdentity::kPosition);
  EXPECT_EQ(t.pinched_vertices, 1);
  EXPECT_EQ(t.components, 2);
  EXPECT_EQ(t.genus, 4);
  EXPECT_EQ(t.boundary_loops, 0);
}

TEST(SurfaceTopology, DegenerateAndEmpty) {
  TriangleMesh m = Load("sphere.off");
  const SurfaceTopology clean = ComputeSurfaceTopology(m);
  m.faces.push_back({0, 0, 1});  // a repeated index: ignored
  const SurfaceTopology t = ComputeSurfaceTopology(m);
  EXPECT_EQ(t.faces, clean.faces);
  EXPECT_EQ(t.genus, 0);
  EXPECT_EQ(t.boundary_loops, 0);
  const SurfaceTopology none = ComputeSurfaceTopology(TriangleMesh{});
  EXPECT_EQ(none.faces, 0);
  EXPECT_EQ(none.components, 0);
  EXPECT_EQ(none.genus, 0);
}

}  // namespace
}  // namespace lightbone::mesh
