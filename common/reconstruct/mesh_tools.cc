// File: mesh_tools.cc
//
// CGAL-backed checks and repairs (Polygon Mesh Processing, AABB tree).
#include "common/reconstruct/mesh_tools.h"

#include <algorithm>
#include <random>
#include <unordered_map>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/self_intersections.h>
#include <CGAL/Polygon_mesh_processing/triangulate_hole.h>
#include <CGAL/Surface_mesh.h>

#include "absl/strings/str_cat.h"
#include "common/reconstruct/reconstruct.h"

namespace lightbone::reconstruct {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
namespace PMP = CGAL::Polygon_mesh_processing;

// Builds a Surface_mesh; faces that would make it non-manifold are skipped (counted).
SurfaceMesh ToSurfaceMesh(const mesh::TriangleMesh& m, int* skipped) {
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> vs;
  vs.reserve(m.vertices.size());
  for (const auto& v : m.vertices) vs.push_back(sm.add_vertex(Point(v[0], v[1], v[2])));
  int bad = 0;
  for (const auto& f : m.faces) {
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) {
      ++bad;
      continue;
    }
    if (sm.add_face(vs[f[0]], vs[f[1]], vs[f[2]]) == SurfaceMesh::null_face()) ++bad;
  }
  if (skipped) *skipped = bad;
  return sm;
}

mesh::TriangleMesh FromSurfaceMesh(const SurfaceMesh& sm) {
  mesh::TriangleMesh m;
  std::vector<uint32_t> remap(sm.number_of_vertices() + sm.number_of_removed_vertices(), 0);
  for (auto v : sm.vertices()) {
    remap[v.idx()] = uint32_t(m.vertices.size());
    const Point& p = sm.point(v);
    m.vertices.push_back({float(p.x()), float(p.y()), float(p.z())});
  }
  for (auto f : sm.faces()) {
    mesh::Face face;
    int k = 0;
    for (auto v : CGAL::vertices_around_face(sm.halfedge(f), sm)) {
      if (k < 3) face[k] = remap[v.idx()];
      ++k;
    }
    if (k == 3) m.faces.push_back(face);
  }
  return m;
}

}  // namespace

MeshCheck CheckMesh(const mesh::TriangleMesh& m, bool check_self_intersections) {
  MeshCheck c;
  // Edge use counts (undirected) and orientation consistency.
  std::unordered_map<uint64_t, int> edges;
  edges.reserve(m.faces.size() * 2);
  for (const auto& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      uint32_t a = f[k], b = f[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      ++edges[(uint64_t(a) << 32) | b];
    }
  }
  for (const auto& [key, count] : edges) {
    if (count == 1) ++c.boundary_edges;
    if (count > 2) ++c.non_manifold_edges;
  }
  // Vertex fans: around v, each face (v, x, y) maps x -> y; v is manifold when these links
  // form one chain or cycle.
  const size_t nv = m.vertices.size();
  std::vector<uint32_t> start(nv + 1, 0);
  for (const auto& f : m.faces) {
    for (uint32_t v : f) ++start[v + 1];
  }
  for (size_t i = 0; i < nv; ++i) start[i + 1] += start[i];
  std::vector<std::pair<uint32_t, uint32_t>> links(start[nv]);
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for (const auto& f : m.faces) {
    for (int k = 0; k < 3; ++k) links[fill[f[k]]++] = {f[(k + 1) % 3], f[(k + 2) % 3]};
  }
  for (size_t v = 0; v < nv; ++v) {
    const uint32_t b = start[v], e = start[v + 1];
    if (e - b <= 1) continue;
    // Walk from a link whose source is nobody's target (a fan's start) or from the first.
    uint32_t first = b;
    for (uint32_t i = b; i < e; ++i) {
      bool is_target = false;
      for (uint32_t j = b; j < e; ++j) is_target |= links[j].second == links[i].first;
      if (!is_target) {
        first = i;
        break;
      }
    }
    uint32_t visited = 0, cur = first;
    std::vector<bool> seen(e - b, false);
    while (cur != UINT32_MAX && !seen[cur - b]) {
      seen[cur - b] = true;
      ++visited;
      uint32_t next = UINT32_MAX;
      for (uint32_t j = b; j < e; ++j) {
        if (links[j].first == links[cur].second) {
          next = j;
          break;
        }
      }
      cur = next;
    }
    if (visited != e - b) ++c.non_manifold_vertices;
  }
  c.closed = c.boundary_edges == 0 && !m.faces.empty();
  c.manifold = c.non_manifold_edges == 0 && c.non_manifold_vertices == 0;
  // Components by shared vertices.
  std::vector<int> parent(m.vertices.size());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = int(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& f : m.faces) {
    parent[find(int(f[0]))] = find(int(f[1]));
    parent[find(int(f[1]))] = find(int(f[2]));
  }
  std::vector<bool> used(m.vertices.size(), false), root(m.vertices.size(), false);
  for (const auto& f : m.faces) used[f[0]] = used[f[1]] = used[f[2]] = true;
  for (size_t i = 0; i < used.size(); ++i) {
    if (used[i] && !root[find(int(i))]) {
      root[find(int(i))] = true;
      ++c.components;
    }
  }
  if (check_self_intersections && c.manifold && !m.faces.empty()) {
    c.self_intersects = HasSelfIntersections(m);
    c.self_intersection_checked = true;
  }
  return c;
}

bool HasSelfIntersections(const mesh::TriangleMesh& m) {
  int skipped = 0;
  const SurfaceMesh sm = ToSurfaceMesh(m, &skipped);
  return skipped > 0 || PMP::does_self_intersect(sm);
}

absl::StatusOr<int> FillHoles(mesh::TriangleMesh* m) {
  int skipped = 0;
  SurfaceMesh sm = ToSurfaceMesh(*m, &skipped);
  if (skipped > 0) {
    return absl::FailedPreconditionError("hole filling needs a manifold mesh");
  }
  std::vector<SurfaceMesh::Halfedge_index> borders;
  PMP::extract_boundary_cycles(sm, std::back_inserter(borders));
  int filled = 0;
  for (auto h : borders) {
    if (!sm.is_border(h)) continue;
    std::vector<SurfaceMesh::Face_index> faces;
    std::vector<SurfaceMesh::Vertex_index> verts;
    auto r = PMP::triangulate_refine_and_fair_hole(sm, h, std::back_inserter(faces),
                                                   std::back_inserter(verts));
    if (std::get<0>(r)) ++filled;
  }
  *m = FromSurfaceMesh(sm);
  return filled;
}

absl::StatusOr<SurfaceDistance> MeasureSurfaceDistance(const mesh::TriangleMesh& a,
                                                       const mesh::TriangleMesh& b,
                                                       int samples) {
  if (a.faces.empty() || b.faces.empty()) return absl::InvalidArgumentError("empty mesh");
  if (samples < 1 || samples > 50'000'000) return absl::InvalidArgumentError("bad sample count");
  using Triangle = K::Triangle_3;
  using Iterator = std::vector<Triangle>::const_iterator;
  using Primitive = CGAL::AABB_triangle_primitive<K, Iterator>;
  using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
  auto triangles = [](const mesh::TriangleMesh& m) {
    std::vector<Triangle> t;
    for (const auto& f : m.faces) {
      auto p = [&](uint32_t i) {
        return Point(m.vertices[i][0], m.vertices[i][1], m.vertices[i][2]);
      };
      t.emplace_back(p(f[0]), p(f[1]), p(f[2]));
    }
    return t;
  };
  const std::vector<Triangle> ta = triangles(a), tb = triangles(b);
  auto one_way = [&](const std::vector<Triangle>& from, const std::vector<Triangle>& to,
                     double* max_d, double* q) {
    Tree tree(to.begin(), to.end());
    tree.accelerate_distance_queries();
    std::vector<double> cum(from.size());
    double total = 0;
    for (size_t i = 0; i < from.size(); ++i) {
      total += std::sqrt(std::max(0.0, from[i].squared_area()));
      cum[i] = total;
    }
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    double sum = 0;
    std::vector<double> ds(samples);
    for (int s = 0; s < samples; ++s) {
      const double x = u(rng) * total;
      const size_t i = std::min(size_t(std::lower_bound(cum.begin(), cum.end(), x) - cum.begin()),
                                from.size() - 1);
      double r1 = u(rng), r2 = u(rng);
      if (r1 + r2 > 1) {
        r1 = 1 - r1;
        r2 = 1 - r2;
      }
      const Triangle& t = from[i];
      const Point p = t[0] + r1 * (t[1] - t[0]) + r2 * (t[2] - t[0]);
      const double d = std::sqrt(tree.squared_distance(p));
      sum += d;
      ds[s] = d;
      *max_d = std::max(*max_d, d);
    }
    std::sort(ds.begin(), ds.end());
    q[0] = ds[samples / 2];
    q[1] = ds[size_t(0.9 * (samples - 1))];
    q[2] = ds[size_t(0.99 * (samples - 1))];
    return sum / samples;
  };
  SurfaceDistance r;
  double max_d = 0;
  double qa[3], qb[3];
  r.a_to_b_mean = one_way(ta, tb, &max_d, qa);
  r.b_to_a_mean = one_way(tb, ta, &max_d, qb);
  r.a_to_b_p50 = qa[0];
  r.a_to_b_p90 = qa[1];
  r.a_to_b_p99 = qa[2];
  r.b_to_a_p50 = qb[0];
  r.b_to_a_p90 = qb[1];
  r.b_to_a_p99 = qb[2];
  r.chamfer = 0.5 * (r.a_to_b_mean + r.b_to_a_mean);
  r.hausdorff = max_d;
  return r;
}

}  // namespace lightbone::reconstruct
