// Analytic test shapes built in the tests: a subdivided icosahedron on a sphere and a
// parametric torus, so curvature can be compared with exact values.
#ifndef LIGHTBONE_TESTS_UNIT_SURFACE_FEATURES_SHAPES_H_
#define LIGHTBONE_TESTS_UNIT_SURFACE_FEATURES_SHAPES_H_

#include <cmath>
#include <map>
#include <utility>

#include "common/mesh/mesh.h"

namespace lightbone::meshopt::test_shapes {

// Icosahedron subdivided `levels` times, projected to the sphere of radius r (outward
// counter-clockwise faces).
inline mesh::TriangleMesh Sphere(double r, int levels) {
  const double t = (1 + std::sqrt(5.0)) / 2;
  std::vector<std::array<double, 3>> v = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0},
                                          {0, -1, t}, {0, 1, t}, {0, -1, -t}, {0, 1, -t},
                                          {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  std::vector<mesh::Face> f = {{0, 11, 5}, {0, 5, 1},  {0, 1, 7},   {0, 7, 10}, {0, 10, 11},
                               {1, 5, 9},  {5, 11, 4}, {11, 10, 2}, {10, 7, 6}, {7, 1, 8},
                               {3, 9, 4},  {3, 4, 2},  {3, 2, 6},   {3, 6, 8},  {3, 8, 9},
                               {4, 9, 5},  {2, 4, 11}, {6, 2, 10},  {8, 6, 7},  {9, 8, 1}};
  auto normalize = [](std::array<double, 3> p) {
    const double n = std::sqrt(p[0] * p[0] + p[1] * p[1] + p[2] * p[2]);
    return std::array<double, 3>{p[0] / n, p[1] / n, p[2] / n};
  };
  for (auto& p : v) p = normalize(p);
  for (int l = 0; l < levels; ++l) {
    std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
    auto midpoint = [&](uint32_t a, uint32_t b) {
      const auto key = std::minmax(a, b);
      auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      v.push_back(normalize({v[a][0] + v[b][0], v[a][1] + v[b][1], v[a][2] + v[b][2]}));
      const uint32_t id = static_cast<uint32_t>(v.size() - 1);
      mid[key] = id;
      return id;
    };
    std::vector<mesh::Face> next;
    for (const mesh::Face& x : f) {
      const uint32_t a = midpoint(x[0], x[1]), b = midpoint(x[1], x[2]), c = midpoint(x[2], x[0]);
      next.push_back({x[0], a, c});
      next.push_back({x[1], b, a});
      next.push_back({x[2], c, b});
      next.push_back({a, b, c});
    }
    f.swap(next);
  }
  mesh::TriangleMesh m;
  for (const auto& p : v) {
    m.vertices.push_back({static_cast<float>(r * p[0]), static_cast<float>(r * p[1]),
                          static_cast<float>(r * p[2])});
  }
  m.faces = f;
  return m;
}

// Torus with ring radius R and tube radius r around the z axis, nu x nv quads split in
// two (outward faces). Vertex (i, j) is at u = 2 pi i / nu (around z), v = 2 pi j / nv
// (around the tube; v = 0 on the outer equator).
inline mesh::TriangleMesh Torus(double R, double r, int nu, int nv) {
  mesh::TriangleMesh m;
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      const double u = 2 * M_PI * i / nu, w = 2 * M_PI * j / nv;
      m.vertices.push_back({static_cast<float>((R + r * std::cos(w)) * std::cos(u)),
                            static_cast<float>((R + r * std::cos(w)) * std::sin(u)),
                            static_cast<float>(r * std::sin(w))});
    }
  }
  auto id = [&](int i, int j) { return static_cast<uint32_t>(((i + nu) % nu) * nv + (j + nv) % nv); };
  for (int i = 0; i < nu; ++i) {
    for (int j = 0; j < nv; ++j) {
      m.faces.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.faces.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return m;
}

}  // namespace lightbone::meshopt::test_shapes

#endif  // LIGHTBONE_TESTS_UNIT_SURFACE_FEATURES_SHAPES_H_
