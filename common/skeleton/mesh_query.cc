// File: mesh_query.cc
#include "common/skeleton/mesh_query.h"

#include <cmath>
#include <utility>

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>

#include "absl/strings/str_cat.h"

namespace lightbone::skeleton {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using Primitive = CGAL::AABB_face_graph_triangle_primitive<SurfaceMesh>;
using Traits = CGAL::AABB_traits<Kernel, Primitive>;
using Tree = CGAL::AABB_tree<Traits>;
using SideOf = CGAL::Side_of_triangle_mesh<SurfaceMesh, Kernel>;

}  // namespace

struct MeshQuery::Impl {
  SurfaceMesh sm;
  std::unique_ptr<Tree> tree;
  std::unique_ptr<SideOf> side;
};

MeshQuery::MeshQuery(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MeshQuery::~MeshQuery() = default;

absl::StatusOr<std::unique_ptr<MeshQuery>> MeshQuery::Create(const mesh::TriangleMesh& m) {
  absl::Status valid = mesh::Validate(m);
  if (!valid.ok()) return valid;
  std::vector<Point> points;
  points.reserve(m.vertices.size());
  for (const mesh::Vec3& v : m.vertices) points.emplace_back(v[0], v[1], v[2]);
  std::vector<std::vector<size_t>> polygons;
  polygons.reserve(m.faces.size());
  for (const mesh::Face& f : m.faces) polygons.push_back({f[0], f[1], f[2]});
  auto impl = std::make_unique<Impl>();
  try {
    namespace PMP = CGAL::Polygon_mesh_processing;
    PMP::repair_polygon_soup(points, polygons);
    if (polygons.empty()) {
      return absl::InvalidArgumentError("mesh has no non-degenerate face");
    }
    PMP::orient_polygon_soup(points, polygons);  // duplicates non-manifold vertices
    PMP::polygon_soup_to_polygon_mesh(points, polygons, impl->sm);
    if (impl->sm.number_of_faces() == 0) {
      return absl::InvalidArgumentError("mesh has no usable face");
    }
    impl->tree = std::make_unique<Tree>(faces(impl->sm).first, faces(impl->sm).second, impl->sm);
    impl->tree->build();
    impl->tree->accelerate_distance_queries();
    impl->tree->squared_distance(Point(0, 0, 0));  // builds the search tree now
    impl->side = std::make_unique<SideOf>(*impl->tree);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("mesh query structure: ", e.what()));
  }
  return std::unique_ptr<MeshQuery>(new MeshQuery(std::move(impl)));
}

Eigen::Vector3d MeshQuery::ClosestPoint(const Eigen::Vector3d& p) const {
  const Point c = impl_->tree->closest_point(Point(p.x(), p.y(), p.z()));
  return Eigen::Vector3d(c.x(), c.y(), c.z());
}

double MeshQuery::Distance(const Eigen::Vector3d& p) const {
  return std::sqrt(impl_->tree->squared_distance(Point(p.x(), p.y(), p.z())));
}

bool MeshQuery::Inside(const Eigen::Vector3d& p) const {
  const CGAL::Bounded_side s = (*impl_->side)(Point(p.x(), p.y(), p.z()));
  return s != CGAL::ON_UNBOUNDED_SIDE;
}

}  // namespace lightbone::skeleton
