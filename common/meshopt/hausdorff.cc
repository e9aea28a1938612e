#include "common/meshopt/hausdorff.h"

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace lightbone::meshopt {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using Triangle = Kernel::Triangle_3;
using Iterator = std::vector<Triangle>::const_iterator;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, Iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

std::vector<Triangle> Triangles(const mesh::TriangleMesh& m) {
  std::vector<Triangle> out;
  out.reserve(m.faces.size());
  for (const mesh::Face& f : m.faces) {
    const auto& a = m.vertices[f[0]];
    const auto& b = m.vertices[f[1]];
    const auto& c = m.vertices[f[2]];
    Triangle t(Point(a[0], a[1], a[2]), Point(b[0], b[1], b[2]), Point(c[0], c[1], c[2]));
    if (!t.is_degenerate()) out.push_back(t);
  }
  return out;
}

std::vector<Point> Samples(const mesh::TriangleMesh& m, const std::vector<Triangle>& tris,
                           size_t count, uint64_t seed) {
  std::vector<Point> out;
  std::vector<uint8_t> used(m.vertices.size(), 0);
  for (const mesh::Face& f : m.faces) {
    for (uint32_t v : f) used[v] = 1;
  }
  for (size_t v = 0; v < m.vertices.size(); ++v) {
    if (used[v]) out.emplace_back(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]);
  }
  std::vector<double> cdf(tris.size());
  double total = 0;
  for (size_t i = 0; i < tris.size(); ++i) {
    total += std::sqrt(tris[i].squared_area());
    cdf[i] = total;
  }
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (size_t s = 0; s < count && total > 0; ++s) {
    const double x = uni(rng) * total;
    const size_t i = std::min(tris.size() - 1,
                              size_t(std::lower_bound(cdf.begin(), cdf.end(), x) - cdf.begin()));
    double r1 = uni(rng), r2 = uni(rng);
    if (r1 + r2 > 1) r1 = 1 - r1, r2 = 1 - r2;
    const Triangle& t = tris[i];
    out.push_back(t[0] + r1 * (t[1] - t[0]) + r2 * (t[2] - t[0]));
  }
  return out;
}

void OneSide(const std::vector<Point>& samples, const Tree& tree, double* max_d, double* mean_d) {
  double mx = 0, sum = 0;
  for (const Point& p : samples) {
    const double d = std::sqrt(tree.squared_distance(p));
    mx = std::max(mx, d);
    sum += d;
  }
  *max_d = mx;
  *mean_d = samples.empty() ? 0 : sum / samples.size();
}

}  // namespace

absl::StatusOr<SurfaceDistance> MeasureDistance(const mesh::TriangleMesh& a,
                                                const mesh::TriangleMesh& b,
                                                const DistanceOptions& options) {
  if (absl::Status s = mesh::Validate(a); !s.ok()) return s;
  if (absl::Status s = mesh::Validate(b); !s.ok()) return s;
  const std::vector<Triangle> ta = Triangles(a), tb = Triangles(b);
  if (ta.empty() || tb.empty()) {
    return absl::InvalidArgumentError("a mesh with no area has no surface distance");
  }
  SurfaceDistance out;
  const mesh::Bounds box = mesh::ComputeBounds(a);
  const double dx = box.max[0] - box.min[0], dy = box.max[1] - box.min[1],
               dz = box.max[2] - box.min[2];
  out.diagonal = std::sqrt(dx * dx + dy * dy + dz * dz);
  Tree tree_a(ta.begin(), ta.end()), tree_b(tb.begin(), tb.end());
  tree_a.accelerate_distance_queries();
  tree_b.accelerate_distance_queries();
  OneSide(Samples(a, ta, options.samples, options.seed), tree_b, &out.max_ab, &out.mean_ab);
  OneSide(Samples(b, tb, options.samples, options.seed + 1), tree_a, &out.max_ba, &out.mean_ba);
  out.hausdorff = std::max(out.max_ab, out.max_ba);
  return out;
}

}  // namespace lightbone::meshopt
