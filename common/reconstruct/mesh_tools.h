// File: mesh_tools.h
//
// Mesh post-processing for reconstruction (internal; CGAL inside mesh_tools.cc and
// poisson.cc only): largest components, hole filling, Poisson surface reconstruction.
#ifndef LIGHTBONE_COMMON_RECONSTRUCT_MESH_TOOLS_H_
#define LIGHTBONE_COMMON_RECONSTRUCT_MESH_TOOLS_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::reconstruct {

// Drops connected components (by shared vertices) with fewer than `min_fraction` of the
// largest one's faces, and unreferenced vertices. Returns the number of components dropped.
int KeepLargeComponents(mesh::TriangleMesh* mesh, double min_fraction);

// CGAL's self-intersection test (box intersection, then exact predicates on the candidate
// face pairs) on a manifold mesh; faces that cannot be added to a halfedge mesh (degenerate
// or non-manifold) count as intersecting.
bool HasSelfIntersections(const mesh::TriangleMesh& mesh);

// Fills every hole (boundary cycle) with CGAL's triangulate_refine_and_fair_hole; returns
// the number of holes filled.
absl::StatusOr<int> FillHoles(mesh::TriangleMesh* mesh);

// Screened-free Poisson reconstruction (Kazhdan et al. 2006) of oriented points: CGAL's
// Poisson_reconstruction_function (zero at the median of its values at the input points),
// sampled on a regular grid of `grid_spacing` in a band around the points that grows until
// it holds the whole zero set, which marching tetrahedra extract. The result is a closed,
// oriented (outward) 2-manifold without self-intersections, and the same on every run for
// the same input; it may hold small spurious pieces (see KeepLargeComponents). It is open
// only where the zero set reaches more than the points' extent beyond their bounding box.
// ResourceExhausted when the grid would be too large.
absl::StatusOr<mesh::TriangleMesh> PoissonReconstruct(const std::vector<Eigen::Vector3f>& points,
                                                      const std::vector<Eigen::Vector3f>& normals,
                                                      double grid_spacing);

}  // namespace lightbone::reconstruct

#endif  // LIGHTBONE_COMMON_RECONSTRUCT_MESH_TOOLS_H_
