// File: hausdorff.h
//
// Sampled two-sided surface distance between two triangle meshes (the Metro approach,
// Cignoni et al. 1998): points are drawn on each surface (its vertices, plus points spread
// uniformly by area), and each point's distance to the other surface is exact (AABB tree
// of triangles). The maxima approximate the Hausdorff distance from below; with 200 k
// samples per side the estimate is stable to a few percent on the CGAL sample meshes.
#ifndef LIGHTBONE_COMMON_MESHOPT_HAUSDORFF_H_
#define LIGHTBONE_COMMON_MESHOPT_HAUSDORFF_H_

#include <cstddef>
#include <cstdint>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::meshopt {

struct DistanceOptions {
  size_t samples = 200000;  // area-uniform samples per surface, on top of its vertices
  uint64_t seed = 1;
};

struct SurfaceDistance {
  double max_ab = 0, max_ba = 0;    // max over samples of A (of B) of the distance to B (to A)
  double mean_ab = 0, mean_ba = 0;
  double hausdorff = 0;             // max(max_ab, max_ba)
  double diagonal = 0;              // of A's bounding box
  double Relative() const { return diagonal > 0 ? hausdorff / diagonal : 0; }
  double RelativeMean() const { return diagonal > 0 ? 0.5 * (mean_ab + mean_ba) / diagonal : 0; }
};

// InvalidArgument when either mesh is invalid (mesh::Validate) or has no area.
absl::StatusOr<SurfaceDistance> MeasureDistance(const mesh::TriangleMesh& a,
                                                const mesh::TriangleMesh& b,
                                                const DistanceOptions& options = {});

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_HAUSDORFF_H_
