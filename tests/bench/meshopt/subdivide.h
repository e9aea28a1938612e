// File: subdivide.h
//
// Loop subdivision (Loop 1987) of a closed triangle mesh, to make million-face test meshes
// out of the CGAL samples for the meshopt benchmark. Boundary edges get plain midpoints.
#ifndef LIGHTBONE_TESTS_BENCH_MESHOPT_SUBDIVIDE_H_
#define LIGHTBONE_TESTS_BENCH_MESHOPT_SUBDIVIDE_H_

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <unordered_map>
#include <vector>

#include "common/mesh/mesh.h"

namespace lightbone::meshopt::bench {

inline mesh::TriangleMesh LoopSubdivide(const mesh::TriangleMesh& in) {
  const size_t n = in.vertices.size();
  std::unordered_map<uint64_t, uint32_t> edge_vertex;
  std::unordered_map<uint64_t, std::vector<uint32_t>> apex;
  edge_vertex.reserve(in.faces.size() * 2);
  auto key = [](uint32_t a, uint32_t b) {
    return (uint64_t{std::min(a, b)} << 32) | std::max(a, b);
  };
  std::vector<std::vector<uint32_t>> ring(n);
  for (const mesh::Face& f : in.faces) {
    for (int k = 0; k < 3; ++k) {
      apex[key(f[k], f[(k + 1) % 3])].push_back(f[(k + 2) % 3]);
      ring[f[k]].push_back(f[(k + 1) % 3]);
    }
  }
  mesh::TriangleMesh out;
  out.vertices.resize(n);
  for (size_t v = 0; v < n; ++v) {
    const size_t m = ring[v].size();
    if (m == 0) {
      out.vertices[v] = in.vertices[v];
      continue;
    }
    const double beta = m == 3 ? 3.0 / 16 : 3.0 / (8.0 * m);
    double s[3] = {0, 0, 0};
    for (uint32_t w : ring[v]) {
      for (int c = 0; c < 3; ++c) s[c] += in.vertices[w][c];
    }
    for (int c = 0; c < 3; ++c) {
      out.vertices[v][c] = static_cast<float>((1 - m * beta) * in.vertices[v][c] + beta * s[c]);
    }
  }
  auto edge_point = [&](uint32_t a, uint32_t b) {
    const uint64_t k = key(a, b);
    auto it = edge_vertex.find(k);
    if (it != edge_vertex.end()) return it->second;
    const auto& ap = apex[k];
    mesh::Vec3 p;
    for (int c = 0; c < 3; ++c) {
      if (ap.size() == 2) {
        p[c] = static_cast<float>(0.375 * (in.vertices[a][c] + in.vertices[b][c]) +
                                  0.125 * (in.vertices[ap[0]][c] + in.vertices[ap[1]][c]));
      } else {
        p[c] = 0.5f * (in.vertices[a][c] + in.vertices[b][c]);
      }
    }
    const uint32_t id = static_cast<uint32_t>(out.vertices.size());
    out.vertices.push_back(p);
    edge_vertex.emplace(k, id);
    return id;
  };
  out.faces.reserve(in.faces.size() * 4);
  for (const mesh::Face& f : in.faces) {
    const uint32_t ab = edge_point(f[0], f[1]), bc = edge_point(f[1], f[2]),
                   ca = edge_point(f[2], f[0]);
    out.faces.push_back({f[0], ab, ca});
    out.faces.push_back({f[1], bc, ab});
    out.faces.push_back({f[2], ca, bc});
    out.faces.push_back({ab, bc, ca});
  }
  return out;
}

}  // namespace lightbone::meshopt::bench

#endif  // LIGHTBONE_TESTS_BENCH_MESHOPT_SUBDIVIDE_H_
