// File: depth_views.h
//
// Depth-buffer statistics of the characteristic views, for the offline studies of
// tests/bench/lfd (lightbone-lfd-features-cv, lightbone-lfd-robust): for each of the
// kImages camera directions d, the depth image of the normalized mesh (nearest surface
// seen from +d, orthographic over [-1,1]^2 at kImageSize pixels; depth 0 at the far side
// of the unit sphere, 1 at the near side) is summarized by the mean and the standard
// deviation of depth over its covered pixels. The two values go into padding bytes 45 and
// 46 of each image record (layout.h) of an experiment-only descriptor; nothing stored
// changes.
#ifndef LIGHTBONE_TESTS_BENCH_LFD_DEPTH_VIEWS_H_
#define LIGHTBONE_TESTS_BENCH_LFD_DEPTH_VIEWS_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "common/lfd/descriptor.h"
#include "common/mesh/mesh.h"

namespace lightbone::lfd::bench {

// Mean and standard deviation of depth for each direction of `dirs` (unit vectors) of
// the mesh `normalized` (inside the unit sphere): mean_out[v * stride], sd_out[v * stride].
// Both 0 for a view that covers no pixel. A small z-buffer rasterizer: pixel centers,
// barycentric interpolation of depth.
void DepthStats(const mesh::TriangleMesh& normalized, const std::vector<mesh::Vec3>& dirs,
                int size, float* mean_out, float* sd_out, int stride);

// The depth statistics of the kImages views ExtractDescriptor renders for `mesh` in
// `frame` and query orientation `orientation` (descriptor.h RenderModelViews: under
// kPrincipalFirst light field 0 in the principal axes, the others in the model's frame):
// 2 * kImages floats, {mean, sd} per image in record order. InvalidArgument as
// RenderModelViews.
// symmetric: each view is also seen from the opposite direction -d and {mean, sd} are the
// averages of the two sides' values. A match identifies view k of one model with view k'
// of the other up to sign (cameras.h: a rotation of the dodecahedron sends a view
// direction onto another one or onto its opposite, and the silhouettes of d and -d are
// mirror images), so one-sided depth statistics compare the front of one model with the
// back of the other under about half of the alignments; the averages do not depend on
// the sign.
absl::StatusOr<std::vector<float>> DepthViewStats(const mesh::TriangleMesh& mesh, ViewFrame frame,
                                                  int orientation, bool symmetric = false);

// The depth statistics of every view (AllViewDirections) of `unit_sphere_mesh` (already
// normalized, its own frame), appended to `means` and `sds`: the samples whose 99th
// percentiles are the depth quantization scales, measured on the CGAL meshes as
// lightbone-lfd-scales measures the stored coefficients' scales.
void AppendScaleSamples(const mesh::TriangleMesh& unit_sphere_mesh, std::vector<float>* means,
                        std::vector<float>* sds, bool symmetric = false);

// Experiment descriptor: `record` (kDescriptorBytes, stored layout) with its Zernike and
// Fourier bytes multiplied by `zf_weight` (rounded) and bytes 45, 46 of image i set to the
// depth mean / sd of `stats` (DepthViewStats), each value / scale mapped to 0..255,
// rounded, saturating.
DescriptorBytes WithDepth(const DescriptorBytes& record, const std::vector<float>& stats,
                          const std::vector<float>& scales, float zf_weight);

}  // namespace lightbone::lfd::bench

#endif  // LIGHTBONE_TESTS_BENCH_LFD_DEPTH_VIEWS_H_
