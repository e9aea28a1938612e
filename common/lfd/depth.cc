// File: depth.cc
//
// Depth-buffer statistics of the characteristic views (depth.h).
#include "common/lfd/depth.h"

#include "common/lfd/features.h"

namespace lightbone::lfd {
namespace {

// Measured by lightbone-lfd-robust --features depth (99th percentile over the views of
// data/cgal/meshes/*.off, each normalized into the unit sphere in its own frame);
// `lightbone-lfd-scales data/cgal/meshes/*.off` prints the same two from this pass.
constexpr float kDepthScales[2] = {0.8320f, 0.2691f};

}  // namespace

void WriteDepthBytes(const std::vector<float>& stats, uint8_t* descriptor) {
  for (int i = 0; i < kImages && 2 * size_t(i) + 1 < stats.size(); ++i) {
    uint8_t* r = descriptor + size_t{kImageStride} * i;
    r[kDepthOffset] = internal::Quantize(stats[2 * i], kDepthScales[0]);
    r[kDepthOffset + 1] = internal::Quantize(stats[2 * i + 1], kDepthScales[1]);
  }
}

namespace internal {
const float* StoredDepthScales() { return kDepthScales; }
}  // namespace internal

}  // namespace lightbone::lfd
