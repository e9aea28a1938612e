// File: depth.cc
//
// Depth-buffer statistics of the characteristic views (depth.h).
#include "common/lfd/depth.h"

#include <algorithm>
#include <array>
#include <cmath>

#include "common/lfd/features.h"

namespace lightbone::lfd {
namespace {

// Measured by lightbone-lfd-robust --features depth (99th percentile over the views of
// data/cgal/meshes/*.off, each normalized into the unit sphere in its own frame).
constexpr float kDepthScales[2] = {0.8320f, 0.2691f};

void OneSided(const mesh::TriangleMesh& m, const std::vector<mesh::Vec3>& dirs, int size,
              float* out) {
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
    out[2 * view] = static_cast<float>(mean);
    out[2 * view + 1] =
        c > 0 ? static_cast<float>(std::sqrt(std::max(0.0, s2 / c - mean * mean))) : 0.f;
  }
}

}  // namespace

std::vector<float> DepthStatistics(const mesh::TriangleMesh& normalized,
                                   const std::vector<mesh::Vec3>& dirs, bool symmetric, int size) {
  std::vector<float> out(2 * dirs.size(), 0.f);
  OneSided(normalized, dirs, size, out.data());
  if (!symmetric) return out;
  std::vector<mesh::Vec3> opposite = dirs;
  for (mesh::Vec3& d : opposite) d = {-d[0], -d[1], -d[2]};
  std::vector<float> back(2 * dirs.size(), 0.f);
  OneSided(normalized, opposite, size, back.data());
  for (size_t i = 0; i < out.size(); ++i) out[i] = 0.5f * (out[i] + back[i]);
  return out;
}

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
