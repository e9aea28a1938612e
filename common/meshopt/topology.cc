#include "common/meshopt/topology.h"

#include <algorithm>
#include <array>
#include <cstdint>
#include <numeric>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/mesh/union_find.h"

namespace lightbone::meshopt {
namespace {

using mesh::UnionFind;

}  // namespace

std::string TopologyReport::Summary() const {
  return absl::StrCat(IsManifold() ? (boundary_edges == 0 ? "closed manifold" : "manifold with boundary")
                                   : "NOT manifold",
                      ", ", vertices, " vertices, ", faces, " faces, ", components,
                      " component(s), euler ", euler, ", ", boundary_edges, " boundary edges, ",
                      non_manifold_edges, " non-manifold edges, ", non_manifold_vertices,
                      " non-manifold vertices, ", inconsistent_edges, " inconsistent edges, ",
                      degenerate_faces, " degenerate and ", duplicate_faces, " duplicate faces");
}

TopologyReport AnalyzeTopology(const mesh::TriangleMesh& mesh) {
  TopologyReport r;
  r.faces = mesh.faces.size();
  const size_t n = mesh.vertices.size();
  // Half-edges keyed by the unordered pair, with direction and face.
  struct HalfEdge {
    uint64_t key;
    uint32_t face;
    bool forward;  // min -> max
  };
  std::vector<HalfEdge> hes;
  hes.reserve(mesh.faces.size() * 3);
  std::vector<uint8_t> used(n, 0);
  {
    std::vector<std::array<uint32_t, 3>> sorted;
    sorted.reserve(mesh.faces.size());
    for (uint32_t f = 0; f < mesh.faces.size(); ++f) {
      const mesh::Face& t = mesh.faces[f];
      if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
        ++r.degenerate_faces;
        continue;
      }
      std::array<uint32_t, 3> s = t;
      std::sort(s.begin(), s.end());
      sorted.push_back(s);
      for (int k = 0; k < 3; ++k) {
        const uint32_t a = t[k], b = t[(k + 1) % 3];
        used[a] = 1;
        const uint32_t lo = std::min(a, b), hi = std::max(a, b);
        hes.push_back({(uint64_t{lo} << 32) | hi, f, a < b});
      }
    }
    std::sort(sorted.begin(), sorted.end());
    for (size_t i = 1; i < sorted.size(); ++i) r.duplicate_faces += sorted[i] == sorted[i - 1];
  }
  for (uint8_t u : used) r.vertices += u;
  std::sort(hes.begin(), hes.end(), [](const HalfEdge& x, const HalfEdge& y) {
    return x.key != y.key ? x.key < y.key : x.face < y.face;
  });
  UnionFind faces_uf(mesh.faces.size());
  for (size_t i = 0; i < hes.size();) {
    size_t j = i;
    while (j < hes.size() && hes[j].key == hes[i].key) ++j;
    const size_t count = j - i;
    ++r.edges;
    if (count == 1) ++r.boundary_edges;
    if (count > 2) ++r.non_manifold_edges;
    if (count == 2) {
      if (hes[i].forward == hes[i + 1].forward) ++r.inconsistent_edges;
    }
    for (size_t k = i + 1; k < j; ++k) faces_uf.Union(hes[i].face, hes[k].face);
    i = j;
  }
  // Components.
  std::vector<uint8_t> root_seen(mesh.faces.size(), 0);
  for (uint32_t f = 0; f < mesh.faces.size(); ++f) {
    const mesh::Face& t = mesh.faces[f];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    const uint32_t root = faces_uf.Find(f);
    if (!root_seen[root]) {
      root_seen[root] = 1;
      ++r.components;
    }
  }
  // Non-manifold vertices: the faces at a vertex, joined across the manifold edges at that
  // vertex, form more than one fan.
  std::vector<std::vector<uint32_t>> vfaces(n);
  for (uint32_t f = 0; f < mesh.faces.size(); ++f) {
    const mesh::Face& t = mesh.faces[f];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) continue;
    for (uint32_t v : t) vfaces[v].push_back(f);
  }
  std::vector<std::pair<uint32_t, uint32_t>> spokes;  // (other vertex, face)
  for (uint32_t v = 0; v < n; ++v) {
    const auto& list = vfaces[v];
    if (list.size() <= 1) continue;
    spokes.clear();
    for (uint32_t f : list) {
      for (uint32_t w : mesh.faces[f]) {
        if (w != v) spokes.push_back({w, f});
      }
    }
    std::sort(spokes.begin(), spokes.end());
    std::vector<uint32_t> parent(list.size());
    std::iota(parent.begin(), parent.end(), 0u);
    auto index = [&](uint32_t f) {
      return static_cast<uint32_t>(std::lower_bound(list.begin(), list.end(), f) - list.begin());
    };
    auto find = [&](uint32_t x) {
      while (parent[x] != x) x = parent[x] = parent[parent[x]];
      return x;
    };
    for (size_t i = 0; i < spokes.size();) {
      size_t j = i;
      while (j < spokes.size() && spokes[j].first == spokes[i].first) ++j;
      if (j - i == 2) parent[find(index(spokes[i].second))] = find(index(spokes[i + 1].second));
      i = j;
    }
    size_t roots = 0;
    for (uint32_t k = 0; k < parent.size(); ++k) roots += find(k) == k;
    if (roots > 1) ++r.non_manifold_vertices;
  }
  r.euler = static_cast<long>(r.vertices) - static_cast<long>(r.edges) + static_cast<long>(r.faces - r.degenerate_faces);
  return r;
}

}  // namespace lightbone::meshopt
