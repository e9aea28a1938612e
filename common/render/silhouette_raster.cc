// File: silhouette_raster.cc
#include "common/render/silhouette_raster.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <utility>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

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

// The bit pattern of a float; for non-negative floats the integers are in the same order
// as the floats, so a depth buffer keeps them as int32 and takes integer maxima.
inline int32_t Bits(float f) {
  int32_t i;
  std::memcpy(&i, &f, sizeof i);
  return i;
}
inline float FromBits(int32_t i) {
  float f;
  std::memcpy(&f, &i, sizeof f);
  return f;
}

// Fills the pixel centers of one projected triangle (fixed-point corners pa, pb, pc:
// {x, y} or, with kDepth, {x, y, Bits(depth)}); with kDepth also keeps the largest
// interpolated depth of each filled pixel in `zimage` (float bits) and grows box[0..3]
// (x0, x1, y0, y1) to include the triangle's pixel box. cull: 0 draws every face, +1
// skips faces of negative screen area (normal toward the camera), -1 those of positive
// area.
template <bool kDepth>
inline void DrawTriangle(const int32_t* pa, const int32_t* pb, const int32_t* pc, int size,
                         int cull, uint8_t* image, int32_t* zimage, int* box) {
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
  const bool skip = (x0 > x1) | (y0 > y1) | (area == 0) | ((cull * area) < 0);
  if (skip) return;
  float za = 0, zb = 0, zc = 0;
  if constexpr (kDepth) {
    za = FromBits(pa[2]);
    zb = FromBits(pb[2]);
    zc = FromBits(pc[2]);
  }
  if (area < 0) {
    std::swap(bx, cx);
    std::swap(by, cy);
    std::swap(zb, zc);
  }
  if constexpr (kDepth) {
    box[0] = std::min(box[0], x0);
    box[1] = std::max(box[1], x1);
    box[2] = std::min(box[2], y0);
    box[3] = std::max(box[3], y1);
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
  // Depth plane on the fixed-point corners: z at the first pixel center, steps per pixel
  // (float: over at most size steps the error stays near 1e-5, far below a quantization
  // step of the statistics).
  float zrow = 0, dzx = 0, dzy = 0;
  if constexpr (kDepth) {
    const float inv = 1.0f / float(std::abs(area));
    const float ex = float(bx - ax), ey = float(by - ay), fx = float(cx - ax), fy = float(cy - ay);
    const float gx = ((zb - za) * fy - (zc - za) * ey) * inv;
    const float gy = ((zc - za) * ex - (zb - za) * fx) * inv;
    zrow = za + gx * float(sx - ax) + gy * float(sy - ay);
    dzx = gx * kOne;
    dzy = gy * kOne;
  }
  if (x1 - x0 < kSpanWidth) {
    // Narrow: test every pixel of the box row, branch-free.
    for (int y = y0; y <= y1; ++y) {
      int64_t e0 = row0, e1 = row1, e2 = row2;
      uint8_t* line = image + size_t(y) * size;
      int32_t* zline = kDepth ? zimage + size_t(y) * size : nullptr;
      float z = zrow;
      for (int x = x0; x <= x1; ++x) {
        // 255 when no edge function is negative (sign bit clear).
        const int64_t outside = (e0 | e1 | e2) >> 63;
        line[x] |= static_cast<uint8_t>(~outside);
        if constexpr (kDepth) {
          // Outside: 0, which never raises the (non-negative) buffer.
          zline[x] = std::max(zline[x], Bits(z) & ~static_cast<int32_t>(outside));
          z += dzx;
        }
        e0 += dx0;
        e1 += dx1;
        e2 += dx2;
      }
      row0 += dy0;
      row1 += dy1;
      row2 += dy2;
      if constexpr (kDepth) zrow += dzy;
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
    const float z0 = zrow;
    row0 += dy0;
    row1 += dy1;
    row2 += dy2;
    if constexpr (kDepth) zrow += dzy;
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
    if (lo > hi) continue;
    std::memset(image + size_t(y) * size + lo, 255, size_t(hi - lo + 1));
    if constexpr (kDepth) {
      int32_t* zline = zimage + size_t(y) * size;
      int x = lo;
#if defined(__SSE2__)
      // Four pixels at a time; SSE2 has no 32-bit max, so compare and blend.
      const __m128 step = _mm_set1_ps(dzx);
      const __m128 lane = _mm_setr_ps(0, 1, 2, 3);
      for (; x + 4 <= hi + 1; x += 4) {
        const __m128 zv = _mm_add_ps(_mm_set1_ps(z0 + dzx * float(x - x0)), _mm_mul_ps(lane, step));
        const __m128i nz = _mm_castps_si128(zv);
        __m128i* at = reinterpret_cast<__m128i*>(zline + x);
        const __m128i old = _mm_loadu_si128(at);
        const __m128i gt = _mm_cmpgt_epi32(nz, old);
        _mm_storeu_si128(at, _mm_or_si128(_mm_and_si128(gt, nz), _mm_andnot_si128(gt, old)));
      }
#endif
      for (; x <= hi; ++x) zline[x] = std::max(zline[x], Bits(z0 + dzx * float(x - x0)));
    }
  }
}

// Fixed-point screen corners of every vertex in `count` views (RasterizeSilhouettes),
// {x, y} per view, or with kDepth {x, y, Bits((p.d + 1) / 2)}, views side by side per
// vertex.
template <bool kDepth>
void Project(const mesh::TriangleMesh& mesh, const Vec3* dirs, int count, int size,
             std::vector<int32_t>* scratch) {
  // Fixed-point pixel coordinates with kSubBits bits below the pixel: x = (u + 1) / 2 *
  // size, y = (1 - v) / 2 * size (row 0 on top), for `count` views side by side per
  // vertex so that one pass over the faces serves them all. Vertices outside the view
  // are clamped far outside it; int64 edge functions cannot overflow at these sizes.
  constexpr int kPer = kDepth ? 3 : 2;
  const float scale = 0.5f * size * kOne;
  const float limit = 8.0f * size * kOne;
  const size_t nv = mesh.vertices.size();
  const size_t stride = kPer * size_t(count);
  scratch->resize(stride * nv);
  int32_t* xy = scratch->data();
  for (int v = 0; v < count; ++v) {
    Vec3 right, up;
    ViewBasis(dirs[v], &right, &up);
    const Vec3& d = dirs[v];
    for (size_t i = 0; i < nv; ++i) {
      const Vec3& p = mesh.vertices[i];
      float x = (p[0] * right[0] + p[1] * right[1] + p[2] * right[2] + 1.0f) * scale;
      float y = (1.0f - (p[0] * up[0] + p[1] * up[1] + p[2] * up[2])) * scale;
      x = std::min(std::max(x, -limit), limit);  // also maps NaN to -limit
      y = std::min(std::max(y, -limit), limit);
      // Round to nearest: shift positive before truncating.
      int32_t* q = xy + i * stride + kPer * v;
      q[0] = static_cast<int32_t>(x + limit + 0.5f) - static_cast<int32_t>(limit);
      q[1] = static_cast<int32_t>(y + limit + 0.5f) - static_cast<int32_t>(limit);
      if constexpr (kDepth) {
        q[2] = Bits(0.5f * (p[0] * d[0] + p[1] * d[1] + p[2] * d[2] + 1.0f));
      }
    }
  }
}

int CullSign(Cull cull) {
  return cull == Cull::kNone ? 0 : cull == Cull::kFacingCamera ? 1 : -1;
}

}  // namespace

void RasterizeSilhouettes(const mesh::TriangleMesh& mesh, const Vec3* dirs, int count,
                          int size, bool one_orientation, uint8_t* const* images,
                          std::vector<int32_t>* scratch) {
  RasterizeSilhouettesWithDepth(mesh, dirs, count, size,
                                one_orientation ? Cull::kFacingCamera : Cull::kNone, images,
                                nullptr, scratch, nullptr);
}

void RasterizeSilhouettesWithDepth(const mesh::TriangleMesh& mesh, const Vec3* dirs, int count,
                                   int size, Cull cull, uint8_t* const* images,
                                   int32_t* const* depths, std::vector<int32_t>* scratch,
                                   int* boxes) {
  const int sign = CullSign(cull);
  if (depths == nullptr) {
    Project<false>(mesh, dirs, count, size, scratch);
    const int32_t* xy = scratch->data();
    const size_t stride = 2 * size_t(count);
    for (const mesh::Face& f : mesh.faces) {
      const int32_t* pa = xy + stride * f[0];
      const int32_t* pb = xy + stride * f[1];
      const int32_t* pc = xy + stride * f[2];
      for (int v = 0; v < count; ++v) {
        DrawTriangle<false>(pa + 2 * v, pb + 2 * v, pc + 2 * v, size, sign, images[v], nullptr,
                            nullptr);
      }
    }
    return;
  }
  Project<true>(mesh, dirs, count, size, scratch);
  const int32_t* xyz = scratch->data();
  const size_t stride = 3 * size_t(count);
  for (int v = 0; v < count; ++v) {
    boxes[4 * v] = boxes[4 * v + 2] = size;
    boxes[4 * v + 1] = boxes[4 * v + 3] = -1;
  }
  for (const mesh::Face& f : mesh.faces) {
    const int32_t* pa = xyz + stride * f[0];
    const int32_t* pb = xyz + stride * f[1];
    const int32_t* pc = xyz + stride * f[2];
    for (int v = 0; v < count; ++v) {
      DrawTriangle<true>(pa + 3 * v, pb + 3 * v, pc + 3 * v, size, sign, images[v], depths[v],
                         boxes + 4 * v);
    }
  }
}

double SignedVolume6(const mesh::TriangleMesh& mesh) {
  double v = 0;
  for (const mesh::Face& f : mesh.faces) {
    const Vec3& a = mesh.vertices[f[0]];
    const Vec3& b = mesh.vertices[f[1]];
    const Vec3& c = mesh.vertices[f[2]];
    const double cx = double(b[1]) * c[2] - double(b[2]) * c[1];
    const double cy = double(b[2]) * c[0] - double(b[0]) * c[2];
    const double cz = double(b[0]) * c[1] - double(b[1]) * c[0];
    v += a[0] * cx + a[1] * cy + a[2] * cz;
  }
  return v;
}

void RasterizeSilhouette(const mesh::TriangleMesh& mesh, const Vec3& d, int size,
                         bool one_orientation, uint8_t* image,
                         std::vector<int32_t>* scratch) {
  RasterizeSilhouettes(mesh, &d, 1, size, one_orientation, &image, scratch);
}

}  // namespace lightbone::render
