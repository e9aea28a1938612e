// File: skeleton_test_util.h
//
// Shared helpers of the skeleton tests: loading CGAL meshes, a closed capped cylinder
// built in code (the one shape whose ideal skeleton is known exactly: its axis).
#ifndef LIGHTBONE_TESTS_UNIT_SKELETON_SKELETON_TEST_UTIL_H_
#define LIGHTBONE_TESTS_UNIT_SKELETON_SKELETON_TEST_UTIL_H_

#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <string>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::skeleton::testing {

inline mesh::TriangleMesh LoadCgal(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

// A closed cylinder of radius r along z from -h/2 to h/2 with flat caps (centre vertices),
// `ring` vertices per ring, `rows` rings; outward winding.
inline mesh::TriangleMesh Cylinder(float r, float h, int ring = 32, int rows = 40) {
  mesh::TriangleMesh m;
  for (int j = 0; j < rows; ++j) {
    const float z = -h / 2 + h * j / (rows - 1);
    for (int i = 0; i < ring; ++i) {
      const double t = 2 * M_PI * i / ring;
      m.vertices.push_back({static_cast<float>(r * std::cos(t)), static_cast<float>(r * std::sin(t)), z});
    }
  }
  const uint32_t bottom = m.vertices.size();
  m.vertices.push_back({0, 0, -h / 2});
  const uint32_t top = m.vertices.size();
  m.vertices.push_back({0, 0, h / 2});
  for (int j = 0; j + 1 < rows; ++j)
    for (int i = 0; i < ring; ++i) {
      const uint32_t a = j * ring + i, b = j * ring + (i + 1) % ring;
      const uint32_t c = a + ring, d = b + ring;
      m.faces.push_back({a, b, d});
      m.faces.push_back({a, d, c});
    }
  for (int i = 0; i < ring; ++i) {
    const uint32_t a = i, b = (i + 1) % ring;
    m.faces.push_back({bottom, b, a});
    const uint32_t c = (rows - 1) * ring + i, d = (rows - 1) * ring + (i + 1) % ring;
    m.faces.push_back({top, c, d});
  }
  return m;
}

// The boundary loops of `m` (edges used by one face, by vertex index) with at least
// `min_edges` vertices, each as its centroid and the mean distance of its vertices to it.
struct Loop {
  Eigen::Vector3d centre;
  double spread = 0;
};
inline std::vector<Loop> BoundaryLoops(const mesh::TriangleMesh& m, size_t min_edges) {
  std::map<std::pair<uint32_t, uint32_t>, int> uses;
  for (const mesh::Face& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = f[k], b = f[(k + 1) % 3];
      ++uses[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::map<uint32_t, std::vector<uint32_t>> adj;
  for (const auto& [e, n] : uses) {
    if (n != 1) continue;
    adj[e.first].push_back(e.second);
    adj[e.second].push_back(e.first);
  }
  auto at = [&](uint32_t v) { return Eigen::Vector3d(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]); };
  std::vector<Loop> loops;
  std::set<uint32_t> seen;
  for (const auto& [start, nbrs] : adj) {
    if (!seen.insert(start).second) continue;
    std::vector<uint32_t> loop, stack{start};
    while (!stack.empty()) {
      const uint32_t v = stack.back();
      stack.pop_back();
      loop.push_back(v);
      for (uint32_t w : adj[v])
        if (seen.insert(w).second) stack.push_back(w);
    }
    if (loop.size() < min_edges) continue;
    Loop l;
    l.centre = Eigen::Vector3d::Zero();
    for (uint32_t v : loop) l.centre += at(v);
    l.centre /= static_cast<double>(loop.size());
    for (uint32_t v : loop) l.spread += (at(v) - l.centre).norm();
    l.spread /= static_cast<double>(loop.size());
    loops.push_back(l);
  }
  return loops;
}

}  // namespace lightbone::skeleton::testing

#endif  // LIGHTBONE_TESTS_UNIT_SKELETON_SKELETON_TEST_UTIL_H_
