// File: dcg_oracle.cc
//
// CGAL side of the DCG skeleton: AABB tree of the surface, Side_of_triangle_mesh inside
// test, ray hits for the repulsive force field.
#include <cmath>
#include <limits>
#include <utility>

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>

#include "absl/strings/str_cat.h"
#include "common/skeleton/dcg_bvh.h"
#include "common/skeleton/dcg_internal.h"

namespace lightbone::skeleton::dcg_internal {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Mesh = CGAL::Surface_mesh<Point>;
using Primitive = CGAL::AABB_face_graph_triangle_primitive<Mesh>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>>;
using Side = CGAL::Side_of_triangle_mesh<Mesh, K, CGAL::Default, Tree>;

}  // namespace

struct MeshOracle::Impl {
  Mesh sm;
  std::vector<uint32_t> original_face;  // Surface_mesh face index -> input face
  std::unique_ptr<Tree> tree;
  std::unique_ptr<Side> side;
  // The same triangles for the ray hits of the force field and the distances
  // (dcg_bvh.h): the CGAL tree serves the inside test only.
  std::unique_ptr<TriangleBvh> bvh;
};

MeshOracle::MeshOracle(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MeshOracle::~MeshOracle() = default;

absl::StatusOr<std::unique_ptr<MeshOracle>> MeshOracle::Create(
    const mesh::TriangleMesh& mesh) {
  auto impl = std::make_unique<Impl>();
  std::vector<Mesh::Vertex_index> v(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const mesh::Vec3& p = mesh.vertices[i];
    v[i] = impl->sm.add_vertex(Point(p[0], p[1], p[2]));
  }
  // Faces one by one; a face the halfedge structure cannot take (non-manifold edge or
  // vertex, inconsistent orientation) gets its own copy of its vertices, so that the
  // AABB tree and the parity inside test still see every triangle.
  for (size_t i = 0; i < mesh.faces.size(); ++i) {
    const mesh::Face& f = mesh.faces[i];
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
    Mesh::Face_index fi = impl->sm.add_face(v[f[0]], v[f[1]], v[f[2]]);
    if (fi == Mesh::null_face()) {
      Mesh::Vertex_index w[3];
      for (int k = 0; k < 3; ++k) {
        const mesh::Vec3& p = mesh.vertices[f[k]];
        w[k] = impl->sm.add_vertex(Point(p[0], p[1], p[2]));
      }
      fi = impl->sm.add_face(w[0], w[1], w[2]);
      if (fi == Mesh::null_face()) {
        return absl::InvalidArgumentError(absl::StrCat("face ", i, " cannot be added"));
      }
    }
    if (impl->original_face.size() <= fi.idx()) impl->original_face.resize(fi.idx() + 1);
    impl->original_face[fi.idx()] = static_cast<uint32_t>(i);
  }
  if (impl->sm.number_of_faces() == 0) {
    return absl::InvalidArgumentError("mesh has no non-degenerate face");
  }
  impl->tree = std::make_unique<Tree>(faces(impl->sm).first, faces(impl->sm).second, impl->sm);
  impl->tree->build();
  impl->side = std::make_unique<Side>(*impl->tree);
  {
    std::vector<Eigen::Vector3d> a, b, c;
    std::vector<uint32_t> id;
    auto at = [&](Mesh::Vertex_index v) {
      const Point& p = impl->sm.point(v);
      return Eigen::Vector3d(p.x(), p.y(), p.z());
    };
    for (Mesh::Face_index f : faces(impl->sm)) {
      const Mesh::Halfedge_index h = impl->sm.halfedge(f);
      a.push_back(at(impl->sm.source(h)));
      b.push_back(at(impl->sm.target(h)));
      c.push_back(at(impl->sm.target(impl->sm.next(h))));
      id.push_back(impl->original_face[f.idx()]);
    }
    impl->bvh = std::make_unique<TriangleBvh>(a, b, c, id);
  }
  return std::unique_ptr<MeshOracle>(new MeshOracle(std::move(impl)));
}

bool MeshOracle::Inside(const Eigen::Vector3d& p) const {
  return (*impl_->side)(Point(p.x(), p.y(), p.z())) != CGAL::ON_UNBOUNDED_SIDE;
}

double MeshOracle::Distance(const Eigen::Vector3d& p, Eigen::Vector3d* closest,
                            uint32_t* face) const {
  return impl_->bvh->Closest(p, closest, face);
}

double MeshOracle::RayDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& d) const {
  return impl_->bvh->FirstHit(p, d);
}

Eigen::Vector3d MeshOracle::Force(const Eigen::Vector3d& p,
                                  const std::vector<Eigen::Vector3d>& dirs, double n) const {
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& u : dirs) {
    const double r = RayDistance(p, u);
    if (!std::isfinite(r)) continue;
    const double rr = std::max(r, 1e-12);
    f -= u / (n == 1.0 ? rr : std::pow(rr, n));
  }
  return f / static_cast<double>(dirs.size());
}

}  // namespace lightbone::skeleton::dcg_internal
