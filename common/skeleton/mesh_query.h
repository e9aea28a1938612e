// File: mesh_query.h
//
// Distance-to-surface and inside/outside queries on a triangle mesh, for the skeleton
// measures and the RBF skeleton's radii. CGAL (an AABB tree of the triangles and
// CGAL::Side_of_triangle_mesh) stays inside mesh_query.cc; this header is plain Eigen.
// Internal to common/skeleton (other modules use quality.h).
#ifndef LIGHTBONE_COMMON_SKELETON_MESH_QUERY_H_
#define LIGHTBONE_COMMON_SKELETON_MESH_QUERY_H_

#include <memory>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::skeleton {

class MeshQuery {
 public:
  // InvalidArgument for an invalid mesh or one whose faces are all degenerate.
  static absl::StatusOr<std::unique_ptr<MeshQuery>> Create(const mesh::TriangleMesh& mesh);
  ~MeshQuery();
  MeshQuery(const MeshQuery&) = delete;
  MeshQuery& operator=(const MeshQuery&) = delete;

  // Closest point on the surface to `p` (thread-safe).
  Eigen::Vector3d ClosestPoint(const Eigen::Vector3d& p) const;
  double Distance(const Eigen::Vector3d& p) const;
  // Inside or on the surface (CGAL::Side_of_triangle_mesh over the same tree:
  // ON_BOUNDED_SIDE or ON_BOUNDARY). Thread-safe (the tree is built in Create).
  bool Inside(const Eigen::Vector3d& p) const;

 private:
  struct Impl;
  explicit MeshQuery(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_MESH_QUERY_H_
