// File: topology.cc
#include "common/mesh/topology.h"

#include <algorithm>
#include <array>
#include <numeric>
#include <vector>

#include "common/mesh/union_find.h"

namespace lightbone::mesh {
namespace {

// Vertex ids: the index, or the smallest index of an equal position.
std::vector<uint32_t> VertexIds(const TriangleMesh& m, VertexIdentity identity) {
  if (identity == VertexIdentity::kPosition) return PositionVertexIds(m);
  std::vector<uint32_t> id(m.vertices.size());
  std::iota(id.begin(), id.end(), 0u);
  return id;
}

struct EdgeRecord {
  uint32_t u, w;     // vertex ids, u < w
  uint32_t face;     // index among the non-degenerate faces
  uint8_t ku, kw;    // corners of u and w in that face
  bool operator<(const EdgeRecord& o) const {
    return u != o.u ? u < o.u : (w != o.w ? w < o.w : face < o.face);
  }
};

}  // namespace

std::vector<uint32_t> PositionVertexIds(const TriangleMesh& m) {
  std::vector<uint32_t> id(m.vertices.size());
  std::iota(id.begin(), id.end(), 0u);
  std::vector<uint32_t> order(m.vertices.size());
  std::iota(order.begin(), order.end(), 0u);
  std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) {
    return m.vertices[a] != m.vertices[b] ? m.vertices[a] < m.vertices[b] : a < b;
  });
  for (size_t i = 1; i < order.size(); ++i) {
    if (m.vertices[order[i]] == m.vertices[order[i - 1]]) id[order[i]] = id[order[i - 1]];
  }
  return id;
}

SurfaceTopology ComputeSurfaceTopology(const TriangleMesh& m, VertexIdentity identity) {
  SurfaceTopology t;
  const std::vector<uint32_t> id = VertexIds(m, identity);
  std::vector<std::array<uint32_t, 3>> faces;
  faces.reserve(m.faces.size());
  for (const Face& f : m.faces) {
    const std::array<uint32_t, 3> g{id[f[0]], id[f[1]], id[f[2]]};
    if (g[0] != g[1] && g[1] != g[2] && g[0] != g[2]) faces.push_back(g);
  }
  const size_t nf = faces.size();
  t.faces = static_cast<int64_t>(nf);
  if (nf == 0) return t;

  std::vector<EdgeRecord> edges;
  edges.reserve(3 * nf);
  for (uint32_t f = 0; f < nf; ++f) {
    for (uint8_t k = 0; k < 3; ++k) {
      const uint8_t l = (k + 1) % 3;
      const uint32_t a = faces[f][k], b = faces[f][l];
      edges.push_back(a < b ? EdgeRecord{a, b, f, k, l} : EdgeRecord{b, a, f, l, k});
    }
  }
  std::sort(edges.begin(), edges.end());

  // Faces joined through edges; corners (3 f + k) joined into a vertex's fans through the
  // edges at that vertex.
  UnionFind face_sets(nf), fans(3 * nf);
  std::vector<size_t> group_start;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i + 1;
    while (j < edges.size() && edges[j].u == edges[i].u && edges[j].w == edges[i].w) ++j;
    group_start.push_back(i);
    const EdgeRecord& e0 = edges[i];
    for (size_t x = i + 1; x < j; ++x) {
      const EdgeRecord& e = edges[x];
      face_sets.Union(e0.face, e.face);
      fans.Union(3 * e0.face + e0.ku, 3 * e.face + e.ku);
      fans.Union(3 * e0.face + e0.kw, 3 * e.face + e.kw);
    }
    i = j;
  }
  group_start.push_back(edges.size());

  std::vector<int> component(nf, -1);
  for (uint32_t f = 0; f < nf; ++f) {
    const int r = face_sets.Find(f);
    if (component[r] < 0) component[r] = t.components++;
  }
  auto component_of = [&](uint32_t f) { return component[face_sets.Find(f)]; };
  std::vector<int64_t> cv(t.components, 0), ce(t.components, 0), cf(t.components, 0),
      cb(t.components, 0);
  for (uint32_t f = 0; f < nf; ++f) ++cf[component_of(f)];

  // Vertices: one per fan.
  std::vector<char> fan_seen(3 * nf, 0);
  std::vector<int> fans_at(m.vertices.size(), 0);
  for (uint32_t c = 0; c < 3 * nf; ++c) {
    const int r = fans.Find(c);
    if (fan_seen[r]) continue;
    fan_seen[r] = 1;
    ++cv[component_of(c / 3)];
    ++t.vertices;
    if (++fans_at[faces[c / 3][c % 3]] == 2) ++t.pinched_vertices;
  }

  // Edges, and boundary loops: the boundary edges chained through the fans they end at.
  UnionFind loops(3 * nf);
  std::vector<const EdgeRecord*> boundary;
  for (size_t g = 0; g + 1 < group_start.size(); ++g) {
    const EdgeRecord& e = edges[group_start[g]];
    ++ce[component_of(e.face)];
    ++t.edges;
    if (group_start[g + 1] - group_start[g] == 1) {
      boundary.push_back(&e);
      loops.Union(fans.Find(3 * e.face + e.ku), fans.Find(3 * e.face + e.kw));
    }
  }
  std::vector<char> loop_seen(3 * nf, 0);
  for (const EdgeRecord* e : boundary) {
    const int r = loops.Find(fans.Find(3 * e->face + e->ku));
    if (loop_seen[r]) continue;
    loop_seen[r] = 1;
    ++cb[component_of(e->face)];
    ++t.boundary_loops;
  }

  for (int c = 0; c < t.components; ++c) {
    const int64_t chi = cv[c] - ce[c] + cf[c];
    t.genus += static_cast<int>(std::max<int64_t>(0, (2 - chi - cb[c]) / 2));
  }
  return t;
}

}  // namespace lightbone::mesh
