// File: marching_cubes.cc
//
// Marching tetrahedra on the Kuhn 6-tetrahedron split (see marching_cubes.h).
#include "common/implicit/marching_cubes.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <unordered_map>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"

namespace lightbone::implicit {
namespace {

// Cube corners by bits: 1 = +x, 2 = +y, 4 = +z.
struct TetTable {
  std::array<std::array<int, 4>, 6> tets;
  TetTable() {
    const int perms[6][3] = {{1, 2, 4}, {1, 4, 2}, {2, 1, 4}, {2, 4, 1}, {4, 1, 2}, {4, 2, 1}};
    for (int t = 0; t < 6; ++t) {
      std::array<int, 4> v{0, perms[t][0], perms[t][0] | perms[t][1], 7};
      auto pos = [](int c) {
        return Eigen::Vector3d((c & 1) ? 1 : 0, (c & 2) ? 1 : 0, (c & 4) ? 1 : 0);
      };
      const double det =
          (pos(v[1]) - pos(v[0])).cross(pos(v[2]) - pos(v[0])).dot(pos(v[3]) - pos(v[0]));
      if (det < 0) std::swap(v[2], v[3]);
      tets[t] = v;
    }
  }
};

// Even permutations of a positively oriented tet (a,b,c,d) putting the given vertex /
// pair first (see marching_cubes.h for the orientation rules they serve).
constexpr int kOneFirst[4][4] = {{0, 1, 2, 3}, {1, 0, 3, 2}, {2, 3, 0, 1}, {3, 2, 1, 0}};
// Pair {i, j} (i < j) first; indexed by the pair's bit mask.
int PairOrder(int mask, int* out) {
  static const int orders[16][4] = {
      {}, {}, {}, {0, 1, 2, 3},  // 0b0011 {0,1}
      {}, {0, 2, 3, 1},          // 0b0101 {0,2}
      {1, 2, 0, 3},              // 0b0110 {1,2}
      {}, {},
      {0, 3, 1, 2},              // 0b1001 {0,3}
      {1, 3, 2, 0},              // 0b1010 {1,3}
      {}, {2, 3, 0, 1},          // 0b1100 {2,3}
      {}, {}, {}};
  for (int k = 0; k < 4; ++k) out[k] = orders[mask][k];
  return 0;
}

}  // namespace

absl::StatusOr<mesh::TriangleMesh> ExtractIsosurface(const ScalarGrid& grid, double level) {
  return ExtractIsosurface(grid, level, IsosurfaceOptions{});
}

absl::StatusOr<mesh::TriangleMesh> ExtractIsosurface(const ScalarGrid& grid, double level,
                                                     const IsosurfaceOptions& options) {
  for (int a = 0; a < 3; ++a) {
    if (grid.dims[a] < 2 || grid.dims[a] > (1 << 20))
      return absl::InvalidArgumentError(
          absl::StrCat("grid dims must be in [2, 2^20] per axis, got ", grid.dims[0], "x",
                       grid.dims[1], "x", grid.dims[2]));
  }
  const size_t total = static_cast<size_t>(grid.dims[0]) * grid.dims[1] * grid.dims[2];
  if (total > (size_t(1) << 31))
    return absl::InvalidArgumentError(absl::StrCat("grid has ", total, " samples (max 2^31)"));
  if (grid.values.size() != total)
    return absl::InvalidArgumentError(absl::StrCat("grid has ", grid.values.size(),
                                                   " values, dims give ", total));
  if (!grid.known.empty() && grid.known.size() != total)
    return absl::InvalidArgumentError(absl::StrCat("grid has ", grid.known.size(),
                                                   " known flags, dims give ", total));
  if (!std::isfinite(grid.spacing) || grid.spacing <= 0)
    return absl::InvalidArgumentError(absl::StrCat("grid spacing must be > 0, got ", grid.spacing));
  if (!grid.origin.allFinite()) return absl::InvalidArgumentError("grid origin is not finite");
  if (!std::isfinite(level)) return absl::InvalidArgumentError("iso level is not finite");

  static const TetTable table;
  const double sgn = options.inside_is_greater ? 1.0 : -1.0;
  const int nx = grid.dims[0], ny = grid.dims[1], nz = grid.dims[2];
  const size_t corner_off[8] = {0,
                                1,
                                static_cast<size_t>(nx),
                                static_cast<size_t>(nx) + 1,
                                static_cast<size_t>(nx) * ny,
                                static_cast<size_t>(nx) * ny + 1,
                                static_cast<size_t>(nx) * ny + nx,
                                static_cast<size_t>(nx) * ny + nx + 1};
  auto usable = [&](size_t i) {
    return std::isfinite(grid.values[i]) && (grid.known.empty() || grid.known[i] != 0);
  };

  mesh::TriangleMesh out;
  std::unordered_map<uint64_t, uint32_t> edge_vertex;
  size_t base[8];
  double val[8];
  bool in[8];
  int cx = 0, cy = 0, cz = 0;

  auto vertex = [&](int ca, int cb) -> uint32_t {
    // In the Kuhn split every tet edge joins a corner to a superset corner.
    if ((ca & cb) != ca) std::swap(ca, cb);
    const uint64_t key = static_cast<uint64_t>(base[ca]) * 8 + static_cast<uint64_t>(ca ^ cb);
    auto it = edge_vertex.find(key);
    if (it != edge_vertex.end()) return it->second;
    const double va = val[ca], vb = val[cb];
    double t = (level - va) / (vb - va);
    if (!std::isfinite(t)) t = 0.5;
    t = std::clamp(t, 1e-3, 1 - 1e-3);
    const Eigen::Vector3d pa = grid.Position(cx + (ca & 1), cy + ((ca >> 1) & 1), cz + ((ca >> 2) & 1));
    const Eigen::Vector3d pb = grid.Position(cx + (cb & 1), cy + ((cb >> 1) & 1), cz + ((cb >> 2) & 1));
    const Eigen::Vector3d p = pa + t * (pb - pa);
    const uint32_t id = static_cast<uint32_t>(out.vertices.size());
    out.vertices.push_back({static_cast<float>(p.x()), static_cast<float>(p.y()),
                            static_cast<float>(p.z())});
    edge_vertex.emplace(key, id);
    return id;
  };

  for (cz = 0; cz + 1 < nz; ++cz) {
    for (cy = 0; cy + 1 < ny; ++cy) {
      for (cx = 0; cx + 1 < nx; ++cx) {
        const size_t b0 = grid.Index(cx, cy, cz);
        bool ok = true;
        int nin = 0;
        for (int c = 0; c < 8; ++c) {
          base[c] = b0 + corner_off[c];
          if (!usable(base[c])) {
            ok = false;
            break;
          }
          val[c] = grid.values[base[c]];
          in[c] = sgn * val[c] >= sgn * level;
          nin += in[c];
        }
        if (!ok || nin == 0 || nin == 8) continue;
        for (const auto& tet : table.tets) {
          int mask = 0;
          for (int k = 0; k < 4; ++k) mask |= in[tet[k]] ? (1 << k) : 0;
          const int count = __builtin_popcount(mask);
          if (count == 0 || count == 4) continue;
          if (count == 1 || count == 3) {
            const int lone_mask = count == 1 ? mask : (~mask & 15);
            const int lone = __builtin_ctz(lone_mask);
            const int* o = kOneFirst[lone];
            const int a = tet[o[0]], b = tet[o[1]], c = tet[o[2]], d = tet[o[3]];
            const uint32_t ab = vertex(a, b), ac = vertex(a, c), ad = vertex(a, d);
            // (ab, ac, ad) faces away from a: right when a is the lone inside vertex.
            if (count == 1) {
              out.faces.push_back({ab, ac, ad});
            } else {
              out.faces.push_back({ab, ad, ac});
            }
          } else {
            int o[4];
            PairOrder(mask, o);
            // o[0], o[1] inside; (a,b,c,d) positive.
            const int a = tet[o[0]], b = tet[o[1]], c = tet[o[2]], d = tet[o[3]];
            const uint32_t ac = vertex(a, c), ad = vertex(a, d), bd = vertex(b, d),
                           bc = vertex(b, c);
            out.faces.push_back({ac, ad, bd});
            out.faces.push_back({ac, bd, bc});
          }
        }
        if (out.faces.size() > options.max_triangles)
          return absl::ResourceExhaustedError(absl::StrCat(
              "iso-surface exceeds ", options.max_triangles, " triangles"));
      }
    }
  }
  return out;
}

MeshTopology AnalyzeTopology(const mesh::TriangleMesh& m) {
  MeshTopology t;
  t.faces = m.faces.size();
  // Directed edge counts.
  std::unordered_map<uint64_t, std::pair<int, int>> edges;  // key (lo,hi): (#lo->hi, #hi->lo)
  std::vector<char> used(m.vertices.size(), 0);
  edges.reserve(m.faces.size() * 2);
  for (const auto& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = f[k], b = f[(k + 1) % 3];
      used[a] = 1;
      const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      auto& e = edges[key];
      if (a < b) ++e.first; else ++e.second;
    }
  }
  t.edges = edges.size();
  for (const auto& [k, e] : edges) {
    const int n = e.first + e.second;
    if (n == 1) ++t.boundary_edges;
    else if (n > 2) ++t.non_manifold_edges;
    else if (e.first != 1) ++t.misoriented_edges;
  }
  for (char u : used) t.vertices += u;
  t.euler_characteristic = static_cast<int>(t.vertices) - static_cast<int>(t.edges) +
                           static_cast<int>(t.faces);
  // Components and vertex fans by union-find over faces.
  std::vector<uint32_t> parent(m.faces.size());
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::unordered_map<uint64_t, uint32_t> first_face;
  for (uint32_t fi = 0; fi < m.faces.size(); ++fi) {
    const auto& f = m.faces[fi];
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = f[k], b = f[(k + 1) % 3];
      const uint64_t key = (static_cast<uint64_t>(std::min(a, b)) << 32) | std::max(a, b);
      auto [it, fresh] = first_face.emplace(key, fi);
      if (!fresh) parent[find(fi)] = find(it->second);
    }
  }
  for (uint32_t fi = 0; fi < m.faces.size(); ++fi) t.components += find(fi) == fi;
  // Fans: per vertex, count the connected groups of its faces (linked through edges at it).
  std::vector<std::vector<uint32_t>> vf(m.vertices.size());
  for (uint32_t fi = 0; fi < m.faces.size(); ++fi)
    for (uint32_t v : m.faces[fi]) vf[v].push_back(fi);
  for (size_t v = 0; v < vf.size(); ++v) {
    const auto& fs = vf[v];
    if (fs.size() < 2) continue;
    std::vector<int> p(fs.size());
    std::iota(p.begin(), p.end(), 0);
    auto fnd = [&](int x) {
      while (p[x] != x) x = p[x] = p[p[x]];
      return x;
    };
    std::unordered_map<uint32_t, int> other;  // neighbour vertex -> face slot
    for (size_t i = 0; i < fs.size(); ++i) {
      for (uint32_t w : m.faces[fs[i]]) {
        if (w == v) continue;
        auto [it, fresh] = other.emplace(w, static_cast<int>(i));
        if (!fresh) p[fnd(static_cast<int>(i))] = fnd(it->second);
      }
    }
    int groups = 0;
    for (size_t i = 0; i < fs.size(); ++i) groups += fnd(static_cast<int>(i)) == static_cast<int>(i);
    if (groups > 1) ++t.non_manifold_vertices;
  }
  return t;
}

}  // namespace lightbone::implicit
