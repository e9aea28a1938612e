// File: curvature.h
//
// Per-vertex curvature of a triangle mesh: principal curvatures k1 >= k2 with their
// directions, mean H = (k1 + k2) / 2 and Gaussian K = k1 k2.
//
// Method: Rusinkiewicz, "Estimating Curvatures and Their Derivatives on Triangle Meshes"
// (3DPVT 2004). Per-vertex normals are area-weighted face normals; each face fits the
// second fundamental form II (2x2, in the face's own frame) by least squares to the
// normal differences along its three edges (II e = dn); II is rotated into each corner
// vertex's tangent frame and accumulated with the corner's mixed Voronoi area (Meyer et
// al. 2003) as weight; the eigenvectors of the vertex tensor are the principal directions.
// Sign: for outward-facing (counter-clockwise) faces a convex surface has positive
// curvature (a sphere of radius R: k1 = k2 = 1/R, H = 1/R, K = 1/R^2).
// Cost O(V + F). Vertices without faces get zeros (and an arbitrary orthonormal frame).
#ifndef LIGHTBONE_COMMON_MESHOPT_CURVATURE_H_
#define LIGHTBONE_COMMON_MESHOPT_CURVATURE_H_

#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::meshopt {

struct CurvatureOptions {
  // Passes of one-ring averaging of the curvature tensor (0 = none), in [0, 100]. Reduces
  // noise on irregular meshes at the cost of blurring.
  int smoothing_passes = 0;
};

struct VertexCurvature {
  double mean = 0;      // (k1 + k2) / 2
  double gaussian = 0;  // k1 * k2
  double k1 = 0;        // maximal principal curvature
  double k2 = 0;        // minimal principal curvature (k2 <= k1)
  Eigen::Vector3d dir1 = Eigen::Vector3d::UnitX();  // unit, tangent, direction of k1
  Eigen::Vector3d dir2 = Eigen::Vector3d::UnitY();  // unit, tangent, direction of k2
  Eigen::Vector3d normal = Eigen::Vector3d::UnitZ();  // unit vertex normal
};

// One entry per vertex. InvalidArgument for an invalid mesh (mesh::Validate) or options
// out of range.
absl::StatusOr<std::vector<VertexCurvature>> ComputeCurvature(
    const mesh::TriangleMesh& mesh, const CurvatureOptions& options = {});

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_CURVATURE_H_
