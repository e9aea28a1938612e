// File: poisson.cc
//
// Poisson surface reconstruction (Kazhdan, Bolitho, Hoppe 2006) through CGAL: the implicit
// function on a refined Delaunay triangulation solved with Eigen, then CGAL's surface
// mesher with the Manifold tag (a closed 2-manifold output).
#include <cmath>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/poisson_surface_reconstruction.h>
#include <CGAL/property_map.h>

#include "absl/strings/str_cat.h"
#include "common/reconstruct/mesh_tools.h"

namespace lightbone::reconstruct {

absl::StatusOr<mesh::TriangleMesh> PoissonReconstruct(const std::vector<Eigen::Vector3f>& points,
                                                      const std::vector<Eigen::Vector3f>& normals,
                                                      double spacing) {
  using K = CGAL::Exact_predicates_inexact_constructions_kernel;
  using Point = K::Point_3;
  using Vector = K::Vector_3;
  using Pwn = std::pair<Point, Vector>;
  if (points.size() < 10 || points.size() != normals.size()) {
    return absl::InvalidArgumentError("Poisson needs at least 10 oriented points");
  }
  std::vector<Pwn> pwn;
  pwn.reserve(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    pwn.emplace_back(Point(points[i].x(), points[i].y(), points[i].z()),
                     Vector(normals[i].x(), normals[i].y(), normals[i].z()));
  }
  CGAL::Surface_mesh<Point> out;
  bool ok = false;
  try {
    ok = CGAL::poisson_surface_reconstruction_delaunay(
        pwn.begin(), pwn.end(), CGAL::First_of_pair_property_map<Pwn>(),
        CGAL::Second_of_pair_property_map<Pwn>(), out, spacing, /*sm_angle=*/20.0,
        /*sm_radius=*/30.0, /*sm_distance=*/0.25, CGAL::Manifold_tag());
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("Poisson reconstruction failed: ", e.what()));
  }
  if (!ok) return absl::InternalError("Poisson reconstruction failed (solver)");
  mesh::TriangleMesh m;
  std::vector<uint32_t> remap(out.number_of_vertices() + out.number_of_removed_vertices(), 0);
  for (auto v : out.vertices()) {
    remap[v.idx()] = uint32_t(m.vertices.size());
    const Point& p = out.point(v);
    m.vertices.push_back({float(p.x()), float(p.y()), float(p.z())});
  }
  for (auto f : out.faces()) {
    mesh::Face face{};
    int k = 0;
    for (auto v : CGAL::vertices_around_face(out.halfedge(f), out)) {
      if (k < 3) face[k] = remap[v.idx()];
      ++k;
    }
    if (k == 3) m.faces.push_back(face);
  }
  return m;
}

}  // namespace lightbone::reconstruct
