// File: dcg_oracle.cc
//
// Geometric side of the DCG skeleton: the BVH's ray parity inside test (a closed mesh),
// the generalized winding number (an open one), CGAL's Side_of_triangle_mesh for a closed
// mesh's grazing rays, ray hits for the repulsive force field.
#include <algorithm>
#include <cmath>
#include <mutex>
#include <limits>
#include <utility>

#include <CGAL/AABB_face_graph_triangle_primitive.h>
#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Side_of_triangle_mesh.h>
#include <CGAL/Surface_mesh.h>

#include "common/skeleton/dcg_bvh.h"
#include "common/skeleton/dcg_internal.h"
#include "common/skeleton/winding_number.h"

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
  const mesh::TriangleMesh* mesh = nullptr;
  // Ray hits of the force field, distances and the parity inside test (dcg_bvh.h).
  std::unique_ptr<TriangleBvh> bvh;
  // Every edge has an even number of faces: the crossing parity of a ray does not depend
  // on its direction, and the BVH's count decides the inside test.
  bool even_edges = false;
  // An open mesh's inside test: |winding number| >= 1/2 (winding_number.h), the
  // definition the quality measures use; built on first use.
  mutable std::once_flag winding_once;
  mutable std::unique_ptr<OpenMeshInside> winding;
  // CGAL's inside test for the rare point of a closed mesh whose rays all pass too close
  // to an edge or lie on the surface; built on first use.
  mutable std::once_flag cgal_once;
  mutable Mesh sm;
  mutable std::unique_ptr<Tree> tree;
  mutable std::unique_ptr<Side> side;

  const Side& CgalSide() const {
    std::call_once(cgal_once, [this] {
      std::vector<Mesh::Vertex_index> v(mesh->vertices.size());
      for (size_t i = 0; i < mesh->vertices.size(); ++i) {
        const mesh::Vec3& p = mesh->vertices[i];
        v[i] = sm.add_vertex(Point(p[0], p[1], p[2]));
      }
      // Faces one by one; a face the halfedge structure cannot take (non-manifold edge
      // or vertex, inconsistent orientation) gets its own copy of its vertices, so that
      // the parity test still sees every triangle.
      for (const mesh::Face& f : mesh->faces) {
        if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
        if (sm.add_face(v[f[0]], v[f[1]], v[f[2]]) != Mesh::null_face()) continue;
        Mesh::Vertex_index w[3];
        for (int k = 0; k < 3; ++k) {
          const mesh::Vec3& p = mesh->vertices[f[k]];
          w[k] = sm.add_vertex(Point(p[0], p[1], p[2]));
        }
        sm.add_face(w[0], w[1], w[2]);  // three new vertices: always accepted
      }
      tree = std::make_unique<Tree>(faces(sm).first, faces(sm).second, sm);
      tree->build();
      side = std::make_unique<Side>(*tree);
    });
    return *side;
  }
};

MeshOracle::MeshOracle(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
MeshOracle::~MeshOracle() = default;

absl::StatusOr<std::unique_ptr<MeshOracle>> MeshOracle::Create(
    const mesh::TriangleMesh& mesh) {
  auto impl = std::make_unique<Impl>();
  impl->mesh = &mesh;
  std::vector<Eigen::Vector3d> a, b, c;
  std::vector<uint32_t> id;
  std::vector<std::pair<uint32_t, uint32_t>> edges;
  auto at = [&](uint32_t v) {
    return Eigen::Vector3d(mesh.vertices[v][0], mesh.vertices[v][1], mesh.vertices[v][2]);
  };
  for (size_t i = 0; i < mesh.faces.size(); ++i) {
    const mesh::Face& f = mesh.faces[i];
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
    a.push_back(at(f[0]));
    b.push_back(at(f[1]));
    c.push_back(at(f[2]));
    id.push_back(static_cast<uint32_t>(i));
    for (int k = 0; k < 3; ++k) {
      edges.emplace_back(std::min(f[k], f[(k + 1) % 3]), std::max(f[k], f[(k + 1) % 3]));
    }
  }
  if (id.empty()) return absl::InvalidArgumentError("mesh has no non-degenerate face");
  std::sort(edges.begin(), edges.end());
  impl->even_edges = true;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    while (j < edges.size() && edges[j] == edges[i]) ++j;
    if ((j - i) % 2 != 0) impl->even_edges = false;
    i = j;
  }
  impl->bvh = std::make_unique<TriangleBvh>(a, b, c, id);
  return std::unique_ptr<MeshOracle>(new MeshOracle(std::move(impl)));
}

bool MeshOracle::Inside(const Eigen::Vector3d& p) const {
  if (impl_->even_edges) {
    for (int r = 0; r < dcg_internal::kParityRays; ++r) {
      const Eigen::Vector3d& d = dcg_internal::ParityRayDirections()[r];
      int count = 0;
      if (impl_->bvh->Crossings(p, d, &count)) return count % 2 == 1;
    }
  } else {
    // CGAL's Side_of_triangle_mesh needs a closed surface: on an open one its answer
    // depends on which ray it casts (through a hole or not).
    std::call_once(impl_->winding_once, [this] {
      impl_->winding = std::make_unique<OpenMeshInside>(*impl_->mesh);
      if (!impl_->winding->oriented()) impl_->winding.reset();  // a soup: CGAL below
    });
    if (impl_->winding != nullptr) return impl_->winding->Inside(p);
  }
  return impl_->CgalSide()(Point(p.x(), p.y(), p.z())) != CGAL::ON_UNBOUNDED_SIDE;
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
