// File: roughness.cc
#include "common/mesh/roughness.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "common/mesh/topology.h"

namespace lightbone::mesh {
namespace {

struct EdgeUse {
  uint32_t face[2];
  bool forward[2];  // the face walks the edge from its smaller to its larger vertex
  int count = 0;
};

}  // namespace

Roughness MeasureRoughness(const TriangleMesh& mesh) {
  Roughness out;
  // Weld the corner copies files store per face.
  const std::vector<uint32_t> canon = PositionVertexIds(mesh);
  std::vector<std::array<double, 3>> normal(mesh.faces.size());
  absl::flat_hash_map<uint64_t, EdgeUse> edges;
  edges.reserve(mesh.faces.size() * 2);
  for (uint32_t f = 0; f < mesh.faces.size(); ++f) {
    const Face& t = mesh.faces[f];
    const uint32_t v[3] = {canon[t[0]], canon[t[1]], canon[t[2]]};
    if (v[0] == v[1] || v[1] == v[2] || v[0] == v[2]) continue;
    const Vec3 &a = mesh.vertices[v[0]], &b = mesh.vertices[v[1]], &c = mesh.vertices[v[2]];
    const double e1[3] = {double(b[0]) - a[0], double(b[1]) - a[1], double(b[2]) - a[2]};
    const double e2[3] = {double(c[0]) - a[0], double(c[1]) - a[1], double(c[2]) - a[2]};
    std::array<double, 3> n = {e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                               e1[0] * e2[1] - e1[1] * e2[0]};
    const double len = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (!(len > 0)) continue;
    for (double& x : n) x /= len;
    normal[f] = n;
    for (int k = 0; k < 3; ++k) {
      const uint32_t p = v[k], q = v[(k + 1) % 3];
      const uint64_t key = (uint64_t{std::min(p, q)} << 32) | std::max(p, q);
      EdgeUse& e = edges[key];
      if (e.count < 2) {
        e.face[e.count] = f;
        e.forward[e.count] = p < q;
      }
      ++e.count;
    }
  }
  std::vector<std::pair<double, double>> angle_length;  // degrees, length
  angle_length.reserve(edges.size());
  double total = 0;
  for (const auto& [key, e] : edges) {
    if (e.count != 2) continue;
    const auto& n0 = normal[e.face[0]];
    auto n1 = normal[e.face[1]];
    // Consistently oriented neighbours walk their common edge in opposite directions.
    if (e.forward[0] == e.forward[1]) n1 = {-n1[0], -n1[1], -n1[2]};
    const double dot = std::clamp(n0[0] * n1[0] + n0[1] * n1[1] + n0[2] * n1[2], -1.0, 1.0);
    const Vec3& p = mesh.vertices[key >> 32];
    const Vec3& q = mesh.vertices[key & 0xffffffffu];
    const double dx = double(p[0]) - q[0], dy = double(p[1]) - q[1], dz = double(p[2]) - q[2];
    const double length = std::sqrt(dx * dx + dy * dy + dz * dz);
    angle_length.push_back({std::acos(dot) * (180.0 / M_PI), length});
    total += length;
  }
  out.edges = angle_length.size();
  if (angle_length.empty() || !(total > 0)) return out;
  std::sort(angle_length.begin(), angle_length.end());
  double acc = 0, flat = 0;
  const double marks[3] = {0.25 * total, 0.5 * total, 0.75 * total};
  double* dest[3] = {&out.p25_degrees, &out.median_degrees, &out.p75_degrees};
  int next = 0;
  for (const auto& [angle, length] : angle_length) {
    acc += length;
    if (angle <= 1.0) flat += length;
    while (next < 3 && acc >= marks[next]) *dest[next++] = angle;
  }
  out.flat_fraction = flat / total;
  return out;
}

}  // namespace lightbone::mesh
