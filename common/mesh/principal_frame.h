// File: principal_frame.h
//
// The principal axes of a model's surface, weighted by area (the surface as a continuous
// sheet, so that tessellation density does not pull the axes): the canonical frame the
// light fields are rendered in by default (ViewFrame in common/lfd/descriptor.h) and the
// frame the RBF skeleton is extracted in (common/skeleton/rbf_skeleton.h), so that both
// turn with the model.
#ifndef LIGHTBONE_COMMON_MESH_PRINCIPAL_FRAME_H_
#define LIGHTBONE_COMMON_MESH_PRINCIPAL_FRAME_H_

#include <array>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::mesh {

struct PrincipalFrame {
  // Row-major rotation (determinant +1) whose rows are the principal axes in order of
  // decreasing variance; rotation * (p - centroid) puts a point into the frame.
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  // Area-weighted centroid of the surface.
  std::array<double, 3> centroid{0, 0, 0};
  // Variances of the surface along the rows of `rotation`, decreasing.
  std::array<double, 3> variances{0, 0, 0};
};

// How the sign of each principal axis is chosen:
//  - kLargestComponent: its component of largest magnitude is positive. Deterministic, but
//    tied to the world axes: a rotated copy may get flipped axes. The light fields do not
//    mind (the axes go onto 2-fold axes of the dodecahedron, whose half-turns are among
//    the 60 rotations matched).
//  - kSkewness: the surface's third moment along the axis is positive (the heavier tail
//    on the positive side), which turns with the model; where the surface is nearly
//    symmetric along an axis (|skewness| tiny) the sign falls back to kLargestComponent.
enum class AxisSigns { kLargestComponent, kSkewness };

// Area-weighted PCA of the triangles of `mesh` (second moments of the uniform
// distribution on each triangle, exact). The third axis is the cross product of the first
// two (a proper rotation). InvalidArgument when the surface has no area.
absl::StatusOr<PrincipalFrame> SurfacePrincipalFrame(const TriangleMesh& mesh,
                                                     AxisSigns signs = AxisSigns::kLargestComponent);

// Smallest relative gap between successive variances, (v[i] - v[i+1]) / v[i]: near 0, two
// axes are nearly interchangeable and the frame is unstable under perturbation.
double SmallestRelativeGap(const PrincipalFrame& frame);

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_PRINCIPAL_FRAME_H_
