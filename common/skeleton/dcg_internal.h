// File: dcg_internal.h
//
// Internal pieces of the Domain Connected Graph skeleton (dcg.cc), kept apart so that
// the CGAL-heavy parts (AABB tree, Side_of_triangle_mesh, Delaunay) live in their own
// translation units and no CGAL header leaks into other files. Not a public API.
#ifndef LIGHTBONE_COMMON_SKELETON_DCG_INTERNAL_H_
#define LIGHTBONE_COMMON_SKELETON_DCG_INTERNAL_H_

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::skeleton::dcg_internal {

// Geometric queries against a closed triangle mesh (dcg_oracle.cc): inside test, closest
// point, first ray hit, and the repulsive force field of section 5, on a BVH of the
// triangles (dcg_bvh.h). The inside test is the crossing parity of a ray when every edge
// has an even number of faces (then the parity does not depend on the ray; when the rays
// pass within rounding of an edge, CGAL::Side_of_triangle_mesh, on the boundary counting
// as inside); on an open mesh |generalized winding number| >= 1/2 (winding_number.h), as
// the quality measures judge it.
class MeshOracle {
 public:
  // InvalidArgument when no face is non-degenerate. `mesh` must outlive the oracle.
  static absl::StatusOr<std::unique_ptr<MeshOracle>> Create(const mesh::TriangleMesh& mesh);
  ~MeshOracle();

  bool Inside(const Eigen::Vector3d& p) const;
  // Distance to the surface; `closest` and `face` (index into the input mesh's faces)
  // receive the closest point and its face when not null.
  double Distance(const Eigen::Vector3d& p, Eigen::Vector3d* closest = nullptr,
                  uint32_t* face = nullptr) const;
  // Distance to the first surface hit along the unit direction d from p (+inf if none).
  double RayDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& d) const;

  // Repulsive force F(p) = -sum_u u / r_u^n over the direction set (section 5.1), divided
  // by the number of directions. Rays that hit nothing are skipped.
  Eigen::Vector3d Force(const Eigen::Vector3d& p, const std::vector<Eigen::Vector3d>& dirs,
                        double n) const;

 private:
  struct Impl;
  explicit MeshOracle(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// A domain-ball candidate: an inner Voronoi pole (dcg_voronoi.cc).
struct PoleCandidate {
  Eigen::Vector3d centre;
  double delaunay_radius = 0;    // circumradius of the Delaunay cell
  double separation_deg = 0;     // maximal angle at the centre between the cell's samples
  int sample = -1;               // a sample whose pole it is
};

// Inner poles of the samples (the farthest circumcentre of each sample's incident
// Delaunay cells on the side opposite its normal), one per distinct cell.
absl::StatusOr<std::vector<PoleCandidate>> InnerPoles(
    const std::vector<Eigen::Vector3d>& samples, const std::vector<Eigen::Vector3d>& normals);

// Fibonacci-sphere unit directions (deterministic, near-uniform).
std::vector<Eigen::Vector3d> SphereDirections(int count);

}  // namespace lightbone::skeleton::dcg_internal

#endif  // LIGHTBONE_COMMON_SKELETON_DCG_INTERNAL_H_
