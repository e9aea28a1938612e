// File: remesh.h
//
// Isotropic remeshing (Botsch & Kobbelt 2004: split long edges, collapse short ones, flip
// towards valence 6, tangential relaxation, project back), through CGAL's
// Polygon_mesh_processing::isotropic_remeshing. Boundary edges are protected (kept).
#ifndef LIGHTBONE_COMMON_MESHOPT_REMESH_H_
#define LIGHTBONE_COMMON_MESHOPT_REMESH_H_

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"

namespace lightbone::meshopt {

struct RemeshOptions {
  // Target edge length as a fraction of the bounding-box diagonal (0: the input's mean
  // edge length).
  double target_edge_length = 0;
  int iterations = 3;  // 1..20
  bool protect_boundary = true;
};

// InvalidArgument: invalid or non-manifold mesh, bad options. Each iteration reports
// progress and may be cancelled.
absl::StatusOr<mesh::TriangleMesh> IsotropicRemesh(const mesh::TriangleMesh& mesh,
                                                   const RemeshOptions& options,
                                                   const ProgressFn& progress = {});

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_REMESH_H_
