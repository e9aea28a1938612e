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
  // Per sample: the farthest inner circumcentre among its incident cells.
  const size_t n = samples.size();
  std::vector<double> best(n, -1.0);
  std::vector<int> best_cell(n, -1);
  std::vector<PoleCandidate> cells;
  cells.reserve(n);
  for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c) {
    int id[4];
    Eigen::Vector3d p[4];
    for (int k = 0; k < 4; ++k) {
      id[k] = c->vertex(k)->info();
      p[k] = samples[id[k]];
    }
    Eigen::Vector3d centre;
    if (!Circumcentre(p[0], p[1], p[2], p[3], &centre)) continue;
    const double radius = (centre - p[0]).norm();
    int cell_index = -1;
    for (int k = 0; k < 4; ++k) {
      if ((centre - p[k]).dot(normals[id[k]]) >= 0) continue;  // outer side
      if (radius <= best[id[k]]) continue;
      if (cell_index < 0) {
        PoleCandidate pc;
        pc.centre = centre;
        pc.delaunay_radius = radius;
        // The largest angle is the one of the smallest cosine (acos is decreasing).
        Eigen::Vector3d u[4];
        for (int a = 0; a < 4; ++a) u[a] = (p[a] - centre).normalized();
        double min_cos = 1;
        for (int a = 0; a < 4; ++a) {
          for (int b = a + 1; b < 4; ++b) min_cos = std::min(min_cos, u[a].dot(u[b]));
        }
        pc.separation_deg = std::acos(std::clamp(min_cos, -1.0, 1.0)) * 180.0 / M_PI;
        pc.sample = id[k];
        cells.push_back(pc);
        cell_index = static_cast<int>(cells.size()) - 1;
      }
      best[id[k]] = radius;
      best_cell[id[k]] = cell_index;
    }
  }
  // Keep the cells that are still some sample's pole.
  std::vector<char> keep(cells.size(), 0);
  for (size_t i = 0; i < n; ++i) {
    if (best_cell[i] >= 0) {
      keep[best_cell[i]] = 1;
      cells[best_cell[i]].sample = static_cast<int>(i);
    }
  }
  std::vector<PoleCandidate> out;
  for (size_t i = 0; i < cells.size(); ++i) {
    if (keep[i]) out.push_back(cells[i]);
  }
  return out;
}

}  // namespace lightbone::skeleton::dcg_internal
