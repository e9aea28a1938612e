// File: silhouette_raster.cc
#include "common/render/silhouette_raster.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

namespace lightbone::render {
namespace {

using mesh::Vec3;

Vec3 Cross(const Vec3& a, const Vec3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}

}  // namespace

void ViewBasis(const Vec3& d, Vec3* right, Vec3* up) {
  const Vec3 world_up = std::fabs(d[1]) > 0.99f ? Vec3{0, 0, 1} : Vec3{0, 1, 0};
  Vec3 r = Cross(world_up, d);
  const float n = std::sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2]);
  r = {r[0] / n, r[1] / n, r[2] / n};
  *right = r;
  *up = Cross(d, r);
}

bool IsClosedOriented(const mesh::TriangleMesh& mesh) {
  // Bucket every edge by its smaller vertex (counting sort), then within each bucket
  // compare the uses of lo->hi and hi->lo per other vertex.
  const size_t nv = mesh.vertices.size();
  std::vector<uint32_t> start(nv + 1, 0);
  for (const mesh::Face& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = f[k], j = f[k == 2 ? 0 : k + 1];
      if (i != j) ++start[std::min(i, j) + 1];
    }
  }
  for (size_t v = 0; v < nv; ++v) start[v + 1] += start[v];
  std::vector<uint64_t> entries(start[nv]);
  std::vector<uint32_t> fill(start.begin(), start.end() - 1);
  for (const mesh::Face& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t i = f[k], j = f[k == 2 ? 0 : k + 1];
      if (i == j) continue;
      // (other vertex, direction) with direction 1 for lo->hi.
      entries[fill[std::min(i, j)]++] = (uint64_t(std::max(i, j)) << 1) | (i < j ? 1 : 0);
    }
  }
  for (size_t v = 0; v < nv; ++v) {
    uint64_t* first = entries.data() + start[v];
    uint64_t* last = entries.data() + start[v + 1];
    std::sort(first, last);
    for (uint64_t* p = first; p != last;) {
      const uint64_t other = *p >> 1;
      int64_t balance = 0;
      for (; p != last && (*p >> 1) == other; ++p) balance += (*p & 1) ? 1 : -1;
      if (balance != 0) return false;
    }
  }
  return !mesh.faces.empty();
}

namespace {

constexpr int kSubBits = 8;
constexpr int32_t kOne = 1 << kSubBits;
constexpr int32_t kHalf = kOne / 2;
// Boxes at least this many pixels wide are filled by spans, narrower ones pixel by pixel
// (a span costs a few multiplications per edge and row).
constexpr int kSpanWidth = 8;

// Fills the pixel centers of one projected triangle (fixed-point corners pa, pb, pc).
inline void DrawTriangle(const int32_t* pa, const int32_t* pb, const int32_t* pc, int size,
                         bool one_orientation, uint8_t* image) {
  const int last = size - 1;
    // Pixel columns/rows i whose centers i * kOne + kHalf lie within the bounding box.
  // Most triangles of a detailed mesh cover no pixel center at 256^2 and stop here.
  // (>> of a negative int is an arithmetic shift, i.e. floor division, with GCC/Clang.)
  const int32_t minx = std::min(pa[0], std::min(pb[0], pc[0]));
  const int32_t maxx = std::max(pa[0], std::max(pb[0], pc[0]));
  const int32_t miny = std::min(pa[1], std::min(pb[1], pc[1]));
  const int32_t maxy = std::max(pa[1], std::max(pb[1], pc[1]));
  int x0 = std::max((minx - kHalf + kOne - 1) >> kSubBits, 0);
  int x1 = std::min((maxx - kHalf) >> kSubBits, last);
  int y0 = std::max((miny - kHalf + kOne - 1) >> kSubBits, 0);
  int y1 = std::min((maxy - kHalf) >> kSubBits, last);
  int64_t ax = pa[0], ay = pa[1], bx = pb[0], by = pb[1], cx = pc[0], cy = pc[1];
  const int64_t area = (bx - ax) * (cy - ay) - (by - ay) * (cx - ax);
  // One (mostly unpredictable) branch for all the reasons to skip a triangle: no
  // pixel center in its clipped box, no area, or culled by orientation.
  const bool skip = (x0 > x1) | (y0 > y1) | (area == 0) | (one_orientation & (area < 0));
  if (skip) return;
  if (area < 0) {
    std::swap(bx, cx);
    std::swap(by, cy);
  }
  // E_ij(p) = (xj - xi)(py - yi) - (yj - yi)(px - xi) >= 0 inside, for the edges ab,
  // bc, ca; centers exactly on an edge count as inside (a silhouette is a union, so
  // double coverage is harmless and no crack can open between neighbours).
  const int64_t sx = int64_t(x0) * kOne + kHalf, sy = int64_t(y0) * kOne + kHalf;
  int64_t row0 = (bx - ax) * (sy - ay) - (by - ay) * (sx - ax);
  int64_t row1 = (cx - bx) * (sy - by) - (cy - by) * (sx - bx);
  int64_t row2 = (ax - cx) * (sy - cy) - (ay - cy) * (sx - cx);
  const int64_t dx0 = -(by - ay) * kOne, dy0 = (bx - ax) * kOne;
  const int64_t dx1 = -(cy - by) * kOne, dy1 = (cx - bx) * kOne;
  const int64_t dx2 = -(ay - cy) * kOne, dy2 = (ax - cx) * kOne;
  if (x1 - x0 < kSpanWidth) {
    // Narrow: test every pixel of the box row, branch-free.
    for (int y = y0; y <= y1; ++y) {
      int64_t e0 = row0, e1 = row1, e2 = row2;
      uint8_t* line = image + size_t(y) * size;
      for (int x = x0; x <= x1; ++x) {
        // 255 when no edge function is negative (sign bit clear).
        line[x] |= static_cast<uint8_t>(~((e0 | e1 | e2) >> 63));
        e0 += dx0;
        e1 += dx1;
        e2 += dx2;
      }
      row0 += dy0;
      row1 += dy1;
      row2 += dy2;
    }
    return;
  }
  // Wide: per row, each edge bounds the inside interval from one side; find the
  // bounds exactly and fill the span.
  const int64_t dxs[3] = {dx0, dx1, dx2};
  double inv[3];
  for (int k = 0; k < 3; ++k) inv[k] = dxs[k] != 0 ? 1.0 / double(dxs[k]) : 0.0;
  for (int y = y0; y <= y1; ++y) {
    const int64_t es[3] = {row0, row1, row2};
    row0 += dy0;
    row1 += dy1;
    row2 += dy2;
    int lo = x0, hi = x1;
    for (int k = 0; k < 3 && lo <= hi; ++k) {
      const int64_t e = es[k], dx = dxs[k];
      if (dx > 0) {
        if (e >= 0) continue;
        // Smallest n with e + n dx >= 0.
        int64_t n = static_cast<int64_t>(double(-e) * inv[k]);
        while (e + n * dx < 0) ++n;
        while (n > 0 && e + (n - 1) * dx >= 0) --n;
        if (n > int64_t(hi - x0)) {
          lo = hi + 1;
        } else {
          lo = std::max(lo, x0 + static_cast<int>(n));
        }
      } else if (dx < 0) {
        if (e < 0) {
          lo = hi + 1;
          continue;
        }
        // Largest n with e + n dx >= 0.
        int64_t n = static_cast<int64_t>(double(e) * -inv[k]);
        while (e + n * dx < 0) --n;
        while (e + (n + 1) * dx >= 0 && n < int64_t(hi - x0)) ++n;
        if (n < int64_t(hi - x0)) hi = std::min(hi, x0 + static_cast<int>(n));
      } else if (e < 0) {
        lo = hi + 1;
      }
    }
    if (lo <= hi) std::memset(image + size_t(y) * size + lo, 255, size_t(hi - lo + 1));
  }
}

}  // namespace

void RasterizeSilhouettes(const mesh::TriangleMesh& mesh, const Vec3* dirs, int count,
                          int size, bool one_orientation, uint8_t* const* images,
                          std::vector<int32_t>* scratch) {
  // Fixed-point pixel coordinates with kSubBits bits below the pixel: x = (u + 1) / 2 *
  // size, y = (1 - v) / 2 * size (row 0 on top), for `count` views side by side per
  // vertex so that one pass over the faces serves them all. Vertices outside the view
  // are clamped far outside it; int64 edge functions cannot overflow at these sizes.
  const float scale = 0.5f * size * kOne;
  const float limit = 8.0f * size * kOne;
  const size_t nv = mesh.vertices.size();
  const size_t stride = 2 * size_t(count);
  scratch->resize(stride * nv);
  int32_t* xy = scratch->data();
  for (int v = 0; v < count; ++v) {
    Vec3 right, up;
    ViewBasis(dirs[v], &right, &up);
    for (size_t i = 0; i < nv; ++i) {
      const Vec3& p = mesh.vertices[i];
      float x = (p[0] * right[0] + p[1] * right[1] + p[2] * right[2] + 1.0f) * scale;
      float y = (1.0f - (p[0] * up[0] + p[1] * up[1] + p[2] * up[2])) * scale;
      x = std::min(std::max(x, -limit), limit);  // also maps NaN to -limit
      y = std::min(std::max(y, -limit), limit);
      // Round to nearest: shift positive before truncating.
      int32_t* q = xy + i * stride + 2 * v;
      q[0] = static_cast<int32_t>(x + limit + 0.5f) - static_cast<int32_t>(limit);
      q[1] = static_cast<int32_t>(y + limit + 0.5f) - static_cast<int32_t>(limit);
    }
  }
  for (const mesh::Face& f : mesh.faces) {
    const int32_t* pa = xy + stride * f[0];
    const int32_t* pb = xy + stride * f[1];
    const int32_t* pc = xy + stride * f[2];
    for (int v = 0; v < count; ++v) {
      DrawTriangle(pa + 2 * v, pb + 2 * v, pc + 2 * v, size, one_orientation, images[v]);
    }
  }
}

void RasterizeSilhouette(const mesh::TriangleMesh& mesh, const Vec3& d, int size,
                         bool one_orientation, uint8_t* image,
                         std::vector<int32_t>* scratch) {
  RasterizeSilhouettes(mesh, &d, 1, size, one_orientation, &image, scratch);
}

}  // namespace lightbone::render
