// File: depth.h
//
// Depth-buffer statistics of the characteristic views (descriptor version 3; after Chen
// et al.'s follow-up on depth features of the light-field views), drawn by the scan
// converter in the silhouettes' own pass (render::Renderer::RenderSilhouettes; the
// separate reference rasterizer is tests/bench/lfd/depth_views.h): for each camera
// direction d, the depth image of the normalized mesh (the nearest surface seen from +d,
// orthographic over [-1, 1]^2 at kImageSize pixels like the silhouettes; depth 0 at the
// far side of the unit sphere, 1 at the near side) is summarized by the mean and the
// standard deviation of depth over its covered pixels, quantized into bytes 45 and 46 of
// the view's record (layout.h).
#ifndef LIGHTBONE_COMMON_LFD_DEPTH_H_
#define LIGHTBONE_COMMON_LFD_DEPTH_H_

#include <cstdint>
#include <vector>

#include "common/lfd/layout.h"
#include "common/mesh/mesh.h"

namespace lightbone::lfd {

// Writes the quantized statistics of `stats` (the {mean, sd} pairs of kImages views,
// internal::RenderModelViews) into bytes 45, 46 of each of the kImages records of
// `descriptor` (kDescriptorBytes).
void WriteDepthBytes(const std::vector<float>& stats, uint8_t* descriptor);

namespace internal {
// The values mapped to 255: {mean, sd}, the 99th percentiles over the 13,800 views of the
// 138 CGAL meshes (as the coefficients' scales, features.h StoredScales).
const float* StoredDepthScales();
}  // namespace internal

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_DEPTH_H_
