// File: principal_frame.h
//
// The canonical frame the light fields are rendered in by default (ViewFrame in
// descriptor.h): the principal axes of the model's surface, weighted by area (the
// surface as a continuous sheet, so that tessellation density does not pull the axes).
#ifndef LIGHTBONE_COMMON_LFD_PRINCIPAL_FRAME_H_
#define LIGHTBONE_COMMON_LFD_PRINCIPAL_FRAME_H_

#include <array>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::lfd {

struct PrincipalFrame {
  // Row-major rotation (determinant +1) whose rows are the principal axes in order of
  // decreasing variance; rotation * (p - centroid) puts a point into the frame.
  std::array<double, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  // Area-weighted centroid of the surface.
  std::array<double, 3> centroid{0, 0, 0};
  // Variances of the surface along the rows of `rotation`, decreasing.
  std::array<double, 3> variances{0, 0, 0};
};

// Area-weighted PCA of the triangles of `mesh` (second moments of the uniform
// distribution on each triangle, exact). The sign of each axis is arbitrary but
// deterministic; callers must not depend on it (the light fields do not: the axes go onto
// 2-fold axes of the dodecahedron, whose half-turns are among the 60 rotations matched).
// InvalidArgument when the surface has no area.
absl::StatusOr<PrincipalFrame> SurfacePrincipalFrame(const mesh::TriangleMesh& mesh);

// Smallest relative gap between successive variances, (v[i] - v[i+1]) / v[i]: near 0, two
// axes are nearly interchangeable and the frame is unstable under perturbation.
double SmallestRelativeGap(const PrincipalFrame& frame);

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_PRINCIPAL_FRAME_H_
