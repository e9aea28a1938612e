// File: dcg_voronoi.cc
//
// Inner Voronoi poles of surface samples (section 4.1) from CGAL's 3D Delaunay
// triangulation: the Voronoi vertices are the circumcentres of the Delaunay cells.
#include <algorithm>
#include <cmath>
#include <utility>

#include <Eigen/Geometry>

#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include "common/skeleton/dcg_internal.h"

namespace lightbone::skeleton::dcg_internal {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Vb = CGAL::Triangulation_vertex_base_with_info_3<int, K>;
using Cb = CGAL::Delaunay_triangulation_cell_base_3<K>;
using Tds = CGAL::Triangulation_data_structure_3<Vb, Cb>;
using Delaunay = CGAL::Delaunay_triangulation_3<K, Tds>;

// Circumcentre of a tetrahedron in plain doubles (false when degenerate).
bool Circumcentre(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  const Eigen::Vector3d& d, Eigen::Vector3d* out) {
  const Eigen::Vector3d ba = b - a, ca = c - a, da = d - a;
  const double det = 2.0 * ba.dot(ca.cross(da));
  const double scale = ba.norm() * ca.norm() * da.norm();
  if (!(std::abs(det) > 1e-12 * scale)) return false;
  *out = a + (ba.squaredNorm() * ca.cross(da) + ca.squaredNorm() * da.cross(ba) +
              da.squaredNorm() * ba.cross(ca)) /
                 det;
  return out->allFinite();
}

}  // namespace

std::vector<Eigen::Vector3d> SphereDirections(int count) {
  std::vector<Eigen::Vector3d> dirs(count);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / count;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * i;
    dirs[i] = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
  }
  return dirs;
}

absl::StatusOr<std::vector<PoleCandidate>> InnerPoles(
    const std::vector<Eigen::Vector3d>& samples, const std::vector<Eigen::Vector3d>& normals) {
  std::vector<std::pair<K::Point_3, int>> points;
  points.reserve(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    points.emplace_back(K::Point_3(samples[i].x(), samples[i].y(), samples[i].z()),
                        static_cast<int>(i));
  }
  Delaunay dt(points.begin(), points.end());
  if (dt.dimension() < 3) {
    return absl::InvalidArgumentError("surface samples are coplanar: the shape has no interior");
  }
  // Per sample: the farthest inner circumcentre among its incident cells (pass 1, by
  // the cells' iteration ordinal); then the cells still some sample's pole become
  // candidates (pass 2, same order and same arithmetic): the separation angle is only
  // worked out for those, a few per sample instead of one per improving cell.
  const size_t n = samples.size();
  std::vector<double> best(n, -1.0);
  std::vector<int> best_cell(n, -1);
  auto cell_points = [&](Delaunay::Finite_cells_iterator c, int id[4], Eigen::Vector3d p[4]) {
    for (int k = 0; k < 4; ++k) {
      id[k] = c->vertex(k)->info();
      p[k] = samples[id[k]];
    }
  };
  int ordinal = 0;
  for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c, ++ordinal) {
    int id[4];
    Eigen::Vector3d p[4];
    cell_points(c, id, p);
    Eigen::Vector3d centre;
    if (!Circumcentre(p[0], p[1], p[2], p[3], &centre)) continue;
    const double radius = (centre - p[0]).norm();
    for (int k = 0; k < 4; ++k) {
      if ((centre - p[k]).dot(normals[id[k]]) >= 0) continue;  // outer side
      if (radius <= best[id[k]]) continue;
      best[id[k]] = radius;
      best_cell[id[k]] = ordinal;
    }
  }
  // A kept cell's sample: the last sample whose pole it is.
  std::vector<int> sample_of(ordinal, -1);
  for (size_t i = 0; i < n; ++i) {
    if (best_cell[i] >= 0) sample_of[best_cell[i]] = static_cast<int>(i);
  }
  std::vector<PoleCandidate> out;
  ordinal = 0;
  for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c, ++ordinal) {
    if (sample_of[ordinal] < 0) continue;
    int id[4];
    Eigen::Vector3d p[4];
    cell_points(c, id, p);
    PoleCandidate pc;
    Circumcentre(p[0], p[1], p[2], p[3], &pc.centre);  // succeeded in pass 1
    pc.delaunay_radius = (pc.centre - p[0]).norm();
    // The largest angle is the one of the smallest cosine (acos is decreasing).
    Eigen::Vector3d u[4];
    for (int a = 0; a < 4; ++a) u[a] = (p[a] - pc.centre).normalized();
    double min_cos = 1;
    for (int a = 0; a < 4; ++a) {
      for (int b = a + 1; b < 4; ++b) min_cos = std::min(min_cos, u[a].dot(u[b]));
    }
    pc.separation_deg = std::acos(std::clamp(min_cos, -1.0, 1.0)) * 180.0 / M_PI;
    pc.sample = sample_of[ordinal];
    out.push_back(pc);
  }
  return out;
}

}  // namespace lightbone::skeleton::dcg_internal
