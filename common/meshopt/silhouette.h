// File: silhouette.h
//
// View-dependent silhouette edges of a triangle mesh for an orthographic view along a
// direction (the viewer looks along `view_dir`): an edge is a silhouette edge when one of
// its faces is front-facing (n . view_dir < 0) and the other back-facing (n . view_dir >
// 0), and every boundary edge (one face) is one too. Faces are taken as wound
// counter-clockwise seen from outside. Edges shared by more than two faces (non-manifold)
// are silhouette edges when their faces do not all face the same way. Degenerate faces
// (zero area) are ignored.
#ifndef LIGHTBONE_COMMON_MESHOPT_SILHOUETTE_H_
#define LIGHTBONE_COMMON_MESHOPT_SILHOUETTE_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::meshopt {

struct SilhouetteEdges {
  std::vector<std::array<uint32_t, 2>> edges;  // vertex pairs, first < second, sorted
  size_t boundary_edges = 0;                   // how many of them are boundary edges
};

// InvalidArgument for an invalid mesh or a zero / non-finite view direction.
absl::StatusOr<SilhouetteEdges> ComputeSilhouetteEdges(const mesh::TriangleMesh& mesh,
                                                       const Eigen::Vector3d& view_dir);

// A size x size PNG of the orthographic view along `view_dir` (the model fitted to the
// image with a margin): faces shaded by |n . view_dir| in grey, silhouette edges drawn
// in black over them (all of them, hidden ones included; no depth test). InvalidArgument as above or for size outside [16, 4096].
absl::StatusOr<std::string> RenderSilhouettePng(const mesh::TriangleMesh& mesh,
                                                const Eigen::Vector3d& view_dir,
                                                int size);

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_SILHOUETTE_H_
