// File: depth_views.cc
//
// Depth-buffer statistics of the characteristic views (depth_views.h).
#include "tests/bench/lfd/depth_views.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "common/lfd/cameras.h"
#include "common/lfd/depth.h"
#include "common/lfd/features.h"
#include "common/lfd/query_orientations.h"

namespace lightbone::lfd::bench {

using internal::ViewDirections;

void DepthStats(const mesh::TriangleMesh& m, const std::vector<mesh::Vec3>& dirs, int size,
                float* mean_out, float* sd_out, int stride) {
  const std::vector<float> s = DepthStatistics(m, dirs, /*symmetric=*/false, size);
  for (size_t view = 0; view < dirs.size(); ++view) {
    mean_out[view * stride] = s[2 * view];
    sd_out[view * stride] = s[2 * view + 1];
  }
}

namespace {


// DepthStatistics of `dirs` into out[2 v], out[2 v + 1].
void Stats(const mesh::TriangleMesh& m, const std::vector<mesh::Vec3>& dirs, bool symmetric,
           float* out) {
  const std::vector<float> s = DepthStatistics(m, dirs, symmetric, kImageSize);
  std::copy(s.begin(), s.end(), out);
}

}  // namespace

absl::StatusOr<std::vector<float>> DepthViewStats(const mesh::TriangleMesh& mesh, ViewFrame frame,
                                                  int orientation, bool symmetric) {
  if (orientation < 0 || orientation >= kMaxQueryOrientations) {
    return absl::InvalidArgumentError("query orientation out of range");
  }
  std::vector<float> out(2 * size_t{kImages}, 0.f);
  if (frame != ViewFrame::kPrincipalFirst) {
    auto normalized = internal::NormalizedForViews(mesh, frame);
    if (!normalized.ok()) return normalized.status();
    Stats(*normalized, ViewDirections(orientation, 0, kLightFields), symmetric, out.data());
    return out;
  }
  auto principal = internal::NormalizedForViews(mesh, ViewFrame::kPrincipalAxes);
  if (!principal.ok()) return principal.status();
  Stats(*principal, ViewDirections(orientation, 0, 1), symmetric, out.data());
  auto own = internal::NormalizedForViews(mesh, ViewFrame::kModel);
  if (!own.ok()) return own.status();
  Stats(*own, ViewDirections(orientation, 1, kLightFields), symmetric, out.data() + 2 * kViews);
  return out;
}

void AppendScaleSamples(const mesh::TriangleMesh& unit_sphere_mesh, std::vector<float>* means,
                        std::vector<float>* sds, bool symmetric) {
  std::vector<float> s(2 * size_t{kImages});
  Stats(unit_sphere_mesh, AllViewDirections(), symmetric, s.data());
  for (int i = 0; i < kImages; ++i) {
    means->push_back(s[2 * i]);
    sds->push_back(s[2 * i + 1]);
  }
}

DescriptorBytes WithDepth(const DescriptorBytes& record, const std::vector<float>& stats,
                          const std::vector<float>& scales, float zf_weight) {
  DescriptorBytes out(kDescriptorBytes, 0);
  for (int im = 0; im < kImages; ++im) {
    const uint8_t* src = record.data() + size_t{kImageStride} * im;
    uint8_t* dst = out.data() + size_t{kImageStride} * im;
    for (int c = 0; c < kCoefficients; ++c) {
      dst[c] = static_cast<uint8_t>(std::lround(src[c] * zf_weight));
    }
    dst[kCoefficients] = internal::Quantize(stats[2 * im], scales[0]);
    dst[kCoefficients + 1] = internal::Quantize(stats[2 * im + 1], scales[1]);
  }
  return out;
}

}  // namespace lightbone::lfd::bench
