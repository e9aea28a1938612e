// File: quality.h
//
// Quality measures of a curve skeleton against its mesh (issue 4 item 6).
//
// Appendix B error of Ma et al. ("Skeleton Extraction of 3D Objects with Radial Basis
// Functions"), as implemented here:
//   1. The surface is sampled by n points v, area-uniformly (n = surface_samples, 20,000
//      by default, the paper's density), deterministically from `seed`.
//   2. The skeleton is sampled by points k: every node and every polyline resampled at a
//      spacing of skeleton_spacing x (mesh bounding-box diagonal). For each v the nearest
//      k is found; v belongs to M^-1(k) and rho(v) = |v - k|.
//   3. r(k) = min over v in M^-1(k) of rho(v) (the "zero error position").
//   4. e(v) = (rho(v) - r(k)) / r(k)   -- the paper writes e(v) = rho(v) / r(k), which is
//      >= 1 everywhere; its reported 2.9 %..8.5 % only make sense as the relative excess
//      over r(k), so Lightbone subtracts 1. Samples whose r(k) is below 1e-9 x diagonal
//      (a skeleton point on the surface) are skipped and counted in `appendix_b_skipped`.
//   5. appendix_b_rms = sqrt(sum e(v)^2 / n) over the n samples not skipped, with the
//      median and 95th percentile of e(v).
//   The RMS is dominated by the few k whose r(k) tends to 0 (a skeleton sample near the
//   surface), and grows with the sampling density; the median is the robust figure.
//
// Inside fraction: the fraction of the skeleton samples k that lie inside the mesh
// (CGAL::Side_of_triangle_mesh over an AABB tree; ON_BOUNDARY counts as inside), with the
// largest distance to the surface of an outside sample (relative to the diagonal).
// On an open mesh (boundary loops > 0), where a ray's crossing parity depends on whether
// it leaves through a hole, inside is |generalized winding number| >= 1/2 instead (the
// surface's solid angle seen from k over 4 pi), evaluated hierarchically (winding_number.h:
// Barill et al.'s fast winding number, O(log faces) per sample away from the surface),
// more finely for the few samples whose |w| comes within WindingNumber::kExactBand of 1/2
// and by brute force (O(faces)) for those within kFineBand; QualityOptions::exact_winding
// = brute force for all.
//
// Cycles versus genus: skeleton cycles = E - V + C (first Betti number of the skeleton
// graph, C its connected components); mesh genus = sum over connected components of
// (2 - chi - b) / 2 with chi = V - E + F of the component and b its boundary loops,
// vertices welded by position and pinched vertices split (common/mesh/topology.h).
#ifndef LIGHTBONE_COMMON_SKELETON_QUALITY_H_
#define LIGHTBONE_COMMON_SKELETON_QUALITY_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"
#include "common/skeleton/skeleton.h"

namespace lightbone::skeleton {

struct QualityOptions {
  int surface_samples = 20000;    // n of Appendix B, in [1, 10'000'000]
  double skeleton_spacing = 0.002;  // skeleton resampling step, x diagonal, in (0, 1]
  uint64_t seed = 1;
  // Open meshes: the brute-force winding number for every skeleton sample (the
  // reference the hierarchical one is checked against; O(faces) per sample).
  bool exact_winding = false;
};

struct SkeletonQuality {
  // Appendix B error (dimensionless, 0.05 = 5 %).
  double appendix_b_rms = 0;
  double appendix_b_median = 0;
  double appendix_b_p95 = 0;
  int appendix_b_samples = 0;   // surface samples used
  int appendix_b_skipped = 0;   // samples with r(k) ~ 0
  // Skeleton samples inside the mesh.
  double inside_fraction = 0;
  int skeleton_samples = 0;
  double max_outside_distance = 0;  // of an outside sample, x diagonal (0 if none)
  // Topology.
  int cycles = 0;               // E - V + C of the skeleton graph
  int genus = 0;                // mesh genus (sum over components)
  int mesh_components = 0;
  int mesh_boundary_loops = 0;  // 0 for a closed mesh
  int exact_winding_samples = 0;  // open mesh: samples judged by the brute force
  int skeleton_components = 0;
  // Counts.
  int nodes = 0;
  int edges = 0;
  int end_points = 0;
  int joints = 0;
  int connections = 0;
  double diagonal = 0;          // mesh bounding-box diagonal
};

// InvalidArgument for an invalid mesh, an invalid skeleton (ValidateSkeleton), an empty
// skeleton (no nodes) or options out of range. Progress is reported under "quality"
// (every 2,048 skeleton samples and after every brute-force winding number);
// CancelledError promptly when `progress` returns false.
absl::StatusOr<SkeletonQuality> EvaluateSkeleton(const mesh::TriangleMesh& mesh,
                                                 const Skeleton& skeleton,
                                                 const QualityOptions& options = {},
                                                 const ProgressFn& progress = {});

// Genus of a mesh: sum over connected components of (2 - chi - b) / 2 (see above).
// `components` and `boundary_loops` receive the counts when not null.
// InvalidArgument for an invalid mesh.
absl::StatusOr<int> MeshGenus(const mesh::TriangleMesh& mesh, int* components = nullptr,
                              int* boundary_loops = nullptr);

// E - V + C of the skeleton graph (multi-edges and self-loops count as cycles).
int SkeletonCycles(const Skeleton& skeleton, int* components = nullptr);

// Symmetric mean distance between two skeletons: both are resampled (nodes and polylines
// at `spacing` x `diagonal`), and the result is the average of (mean over a's samples of
// the distance to b's nearest sample) and the same from b to a, divided by `diagonal`
// (the mesh's bounding-box diagonal; <= 0 = the diagonal of a's own bounding box).
// `max_distance`, when not null, receives the symmetric Hausdorff distance / diagonal.
// Used for invariance checks: map one skeleton back by the known similarity first.
// Returns +infinity when either skeleton has no nodes or diagonal <= 0.
double SkeletonDistance(const Skeleton& a, const Skeleton& b, double diagonal = 0,
                        double spacing = 0.002, double* max_distance = nullptr);

// The points every measure here samples a skeleton by: every node position and every
// polyline resampled at `step` (mesh units; > 0). Capped at 5,000,000 points.
std::vector<Eigen::Vector3d> SampleSkeleton(const Skeleton& skeleton, double step);

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_QUALITY_H_
