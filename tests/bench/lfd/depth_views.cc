// File: depth_views.cc
//
// Depth-buffer statistics of the characteristic views (depth_views.h).
#include "tests/bench/lfd/depth_views.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "common/lfd/cameras.h"
#include "common/lfd/features.h"
#include "common/lfd/query_orientations.h"

namespace lightbone::lfd::bench {

using internal::ViewDirections;

void DepthStats(const mesh::TriangleMesh& m, const std::vector<mesh::Vec3>& dirs, int size,
                float* mean_out, float* sd_out, int stride) {
  std::vector<float> z(static_cast<size_t>(size) * size);
  const size_t nv = m.VertexCount();
  std::vector<std::array<float, 3>> p(nv);
  for (size_t view = 0; view < dirs.size(); ++view) {
    const mesh::Vec3 d = dirs[view];
    // Basis: any orthonormal pair (the statistics do not depend on the in-plane angle).
    mesh::Vec3 a = std::fabs(d[1]) < 0.9f ? mesh::Vec3{0, 1, 0} : mesh::Vec3{0, 0, 1};
    const float da = a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
    mesh::Vec3 up = {a[0] - da * d[0], a[1] - da * d[1], a[2] - da * d[2]};
    const float ul = std::sqrt(up[0] * up[0] + up[1] * up[1] + up[2] * up[2]);
    for (float& c : up) c /= ul;
    const mesh::Vec3 right = {up[1] * d[2] - up[2] * d[1], up[2] * d[0] - up[0] * d[2],
                              up[0] * d[1] - up[1] * d[0]};
    std::fill(z.begin(), z.end(), -1.f);
    for (size_t i = 0; i < nv; ++i) {
      const mesh::Vec3& v = m.vertices[i];
      const float px = v[0] * right[0] + v[1] * right[1] + v[2] * right[2];
      const float py = v[0] * up[0] + v[1] * up[1] + v[2] * up[2];
      const float pz = v[0] * d[0] + v[1] * d[1] + v[2] * d[2];
      p[i] = {(px + 1) * 0.5f * size, (1 - py) * 0.5f * size, (pz + 1) * 0.5f};
    }
    for (const auto& f : m.faces) {
      const auto& A = p[f[0]];
      const auto& B = p[f[1]];
      const auto& C = p[f[2]];
      const float area = (B[0] - A[0]) * (C[1] - A[1]) - (B[1] - A[1]) * (C[0] - A[0]);
      if (std::fabs(area) < 1e-12f) continue;
      const int x0 = std::max(0, static_cast<int>(std::floor(std::min({A[0], B[0], C[0]}))));
      const int x1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({A[0], B[0], C[0]}))));
      const int y0 = std::max(0, static_cast<int>(std::floor(std::min({A[1], B[1], C[1]}))));
      const int y1 = std::min(size - 1, static_cast<int>(std::ceil(std::max({A[1], B[1], C[1]}))));
      for (int y = y0; y <= y1; ++y) {
        for (int x = x0; x <= x1; ++x) {
          const float qx = x + 0.5f, qy = y + 0.5f;
          const float w0 = ((B[0] - qx) * (C[1] - qy) - (B[1] - qy) * (C[0] - qx)) / area;
          const float w1 = ((C[0] - qx) * (A[1] - qy) - (C[1] - qy) * (A[0] - qx)) / area;
          const float w2 = 1 - w0 - w1;
          if (w0 < 0 || w1 < 0 || w2 < 0) continue;
          const float depth = w0 * A[2] + w1 * B[2] + w2 * C[2];
          float& cell = z[static_cast<size_t>(y) * size + x];
          cell = std::max(cell, depth);
        }
      }
    }
    double s = 0, s2 = 0, c = 0;
    for (float v : z) {
      if (v < 0) continue;
      s += v;
      s2 += double{v} * v;
      ++c;
    }
    const double mean = c > 0 ? s / c : 0;
    mean_out[view * stride] = static_cast<float>(mean);
    sd_out[view * stride] =
        c > 0 ? static_cast<float>(std::sqrt(std::max(0.0, s2 / c - mean * mean))) : 0.f;
  }
}

namespace {


// DepthStats of `dirs` into out[2 v], out[2 v + 1]; symmetric: averaged with -dirs.
void Stats(const mesh::TriangleMesh& m, const std::vector<mesh::Vec3>& dirs, bool symmetric,
           float* out) {
  DepthStats(m, dirs, kImageSize, out, out + 1, 2);
  if (!symmetric) return;
  std::vector<mesh::Vec3> opposite = dirs;
  for (mesh::Vec3& d : opposite) d = {-d[0], -d[1], -d[2]};
  std::vector<float> back(2 * dirs.size());
  DepthStats(m, opposite, kImageSize, back.data(), back.data() + 1, 2);
  for (size_t i = 0; i < back.size(); ++i) out[i] = 0.5f * (out[i] + back[i]);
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
