// File: match.cc
//
// LightField descriptor distances (Chen et al. 2003, sec. 3.1, eq. 1, 2 and 4).
//
// D_B(a, b) = min over light fields j of a, k of b and the 60 rotations r of
//   sum_v d(a[j][v], b[k][perm[r][v]]),  d = L1 over the 45 coefficients.
// d = L1 over the 45 coefficients + kDepthWeight x L1 over the depth bytes [45, 48)
// (layout.h; byte 47 is zero on both sides).
// Instead of the paper's per-coefficient table look-up, the fast path
//   1. computes all 100 x 100 image distances once with _mm_sad_epu8 (three 16-byte
//      blocks per 48-byte record, the depth bytes of the third one summed apart and
//      shifted by log2 kDepthWeight), stored as uint16 (a record distance is at most
//      45 * 255 + 4 * 3 * 255 = 14535) in the layout
//      T[j][v][w][k] (k, the light field of b, innermost and padded to 16 lanes);
//   2. for each (j, r) sums the 10 rows T[j][v][perm[r][v]][0..15] with saturating
//      16-bit adds, which gives the 10 alignments (j, k = 0..9, r) at once, and keeps the
//      lane-wise minimum.
// A sum of 10 image distances can exceed 65535; then the saturated minimum is 65535 and
// the exact minimum is recomputed from the table in 32 bits, so the result always equals
// the scalar reference. An AVX2 variant of both steps is chosen at run time when the CPU
// has it.
#include "common/lfd/match.h"

#include <emmintrin.h>
#include <immintrin.h>

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <limits>

#include "common/lfd/cameras.h"
#include "common/lfd/cpu_features.h"

namespace lightbone::lfd {
namespace {

constexpr int kLanes = 16;  // light fields of b, padded
static_assert(kDepthWeight == 4, "the kernels shift the depth SAD by 2");
static_assert(kDepthOffset == 32 + 13, "the depth bytes are bytes 13-15 of the third block");

// Bytes 13-15 of the third 16-byte block of a record: the depth bytes.
inline __m128i DepthMask() { return _mm_set_epi8(-1, -1, -1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0); }

// SAD of the third blocks with the depth bytes weighted: coefficients + 4 x depth.
inline __m128i Sad3(__m128i a_coef, __m128i a_depth, __m128i b) {
  const __m128i m = DepthMask();
  const __m128i c = _mm_sad_epu8(a_coef, _mm_andnot_si128(m, b));
  const __m128i d = _mm_sad_epu8(a_depth, _mm_and_si128(m, b));
  return _mm_add_epi64(c, _mm_slli_epi64(d, 2));
}

// T[j][v][w][k]: distance between image v of light field j of a and image w of light
// field k of b.
struct alignas(64) Table {
  uint16_t d[kLightFields][kViews][kViews][kLanes];
};

inline uint32_t Sad48(const uint8_t* a, const uint8_t* b) {
  const __m128i* pa = reinterpret_cast<const __m128i*>(a);
  const __m128i* pb = reinterpret_cast<const __m128i*>(b);
  const __m128i a2 = _mm_loadu_si128(pa + 2);
  __m128i s = _mm_sad_epu8(_mm_loadu_si128(pa), _mm_loadu_si128(pb));
  s = _mm_add_epi64(s, _mm_sad_epu8(_mm_loadu_si128(pa + 1), _mm_loadu_si128(pb + 1)));
  s = _mm_add_epi64(s, Sad3(_mm_andnot_si128(DepthMask(), a2), _mm_and_si128(DepthMask(), a2),
                            _mm_loadu_si128(pb + 2)));
  s = _mm_add_epi64(s, _mm_srli_si128(s, 8));
  return static_cast<uint32_t>(_mm_cvtsi128_si32(s));
}

// L1 over the 45 coefficients only (sketch records have no depth).
inline uint32_t Sad45(const uint8_t* a, const uint8_t* b) {
  const __m128i* pa = reinterpret_cast<const __m128i*>(a);
  const __m128i* pb = reinterpret_cast<const __m128i*>(b);
  const __m128i m = DepthMask();
  __m128i s = _mm_sad_epu8(_mm_loadu_si128(pa), _mm_loadu_si128(pb));
  s = _mm_add_epi64(s, _mm_sad_epu8(_mm_loadu_si128(pa + 1), _mm_loadu_si128(pb + 1)));
  s = _mm_add_epi64(s, _mm_sad_epu8(_mm_andnot_si128(m, _mm_loadu_si128(pa + 2)),
                                    _mm_andnot_si128(m, _mm_loadu_si128(pb + 2))));
  s = _mm_add_epi64(s, _mm_srli_si128(s, 8));
  return static_cast<uint32_t>(_mm_cvtsi128_si32(s));
}

void FillTableSse2(const uint8_t* a, const uint8_t* b, Table* t) {
  for (int j = 0; j < kLightFields; ++j) {
    for (int v = 0; v < kViews; ++v) {
      const uint8_t* ra = a + (j * kViews + v) * kImageStride;
      const __m128i a0 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(ra));
      const __m128i a1 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(ra + 16));
      const __m128i a2 = _mm_loadu_si128(reinterpret_cast<const __m128i*>(ra + 32));
      const __m128i a2c = _mm_andnot_si128(DepthMask(), a2);
      const __m128i a2d = _mm_and_si128(DepthMask(), a2);
      for (int k = 0; k < kLightFields; ++k) {
        for (int w = 0; w < kViews; ++w) {
          const __m128i* pb =
              reinterpret_cast<const __m128i*>(b + (k * kViews + w) * kImageStride);
          __m128i s = _mm_sad_epu8(a0, _mm_loadu_si128(pb));
          s = _mm_add_epi64(s, _mm_sad_epu8(a1, _mm_loadu_si128(pb + 1)));
          s = _mm_add_epi64(s, Sad3(a2c, a2d, _mm_loadu_si128(pb + 2)));
          s = _mm_add_epi64(s, _mm_srli_si128(s, 8));
          t->d[j][v][w][k] = static_cast<uint16_t>(_mm_cvtsi128_si32(s));
        }
      }
      for (int w = 0; w < kViews; ++w) {
        for (int k = kLightFields; k < kLanes; ++k) t->d[j][v][w][k] = 0xFFFF;
      }
    }
  }
}

// Unsigned 16-bit minimum with SSE2 only: a - saturate(a - b).
inline __m128i MinU16(__m128i a, __m128i b) { return _mm_sub_epi16(a, _mm_subs_epu16(a, b)); }

uint32_t ReduceSse2(const Table& t) {
  const auto& perms = RotationPermutations();
  __m128i best_lo = _mm_set1_epi16(-1), best_hi = _mm_set1_epi16(-1);
  for (int j = 0; j < kLightFields; ++j) {
    for (int r = 0; r < kRotations; ++r) {
      const uint8_t* p = perms[r].data();
      __m128i lo = _mm_setzero_si128(), hi = _mm_setzero_si128();
      for (int v = 0; v < kViews; ++v) {
        const __m128i* row = reinterpret_cast<const __m128i*>(t.d[j][v][p[v]]);
        lo = _mm_adds_epu16(lo, _mm_load_si128(row));
        hi = _mm_adds_epu16(hi, _mm_load_si128(row + 1));
      }
      best_lo = MinU16(best_lo, lo);
      best_hi = MinU16(best_hi, hi);
    }
  }
  alignas(16) uint16_t lanes[kLanes];
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes), best_lo);
  _mm_store_si128(reinterpret_cast<__m128i*>(lanes + 8), best_hi);
  return *std::min_element(lanes, lanes + kLightFields);
}

__attribute__((target("avx2"))) void FillTableAvx2(const uint8_t* a, const uint8_t* b,
                                                    Table* t) {
  // Two records of b per step: the 32-byte halves of a ymm hold block i of b[w] and of
  // b[w + 1] against block i of a broadcast to both halves.
  for (int j = 0; j < kLightFields; ++j) {
    for (int v = 0; v < kViews; ++v) {
      const uint8_t* ra = a + (j * kViews + v) * kImageStride;
      const __m256i a0 = _mm256_broadcastsi128_si256(
          _mm_loadu_si128(reinterpret_cast<const __m128i*>(ra)));
      const __m256i a1 = _mm256_broadcastsi128_si256(
          _mm_loadu_si128(reinterpret_cast<const __m128i*>(ra + 16)));
      const __m256i a2 = _mm256_broadcastsi128_si256(
          _mm_loadu_si128(reinterpret_cast<const __m128i*>(ra + 32)));
      const __m256i m = _mm256_broadcastsi128_si256(DepthMask());
      const __m256i a2c = _mm256_andnot_si256(m, a2);
      const __m256i a2d = _mm256_and_si256(m, a2);
      for (int k = 0; k < kLightFields; ++k) {
        const uint8_t* rb = b + k * kViews * kImageStride;
        for (int w = 0; w < kViews; w += 2) {
          const uint8_t* b0 = rb + w * kImageStride;
          const uint8_t* b1 = b0 + kImageStride;
          const __m256i x0 = _mm256_loadu2_m128i(reinterpret_cast<const __m128i*>(b1),
                                                 reinterpret_cast<const __m128i*>(b0));
          const __m256i x1 = _mm256_loadu2_m128i(reinterpret_cast<const __m128i*>(b1 + 16),
                                                 reinterpret_cast<const __m128i*>(b0 + 16));
          const __m256i x2 = _mm256_loadu2_m128i(reinterpret_cast<const __m128i*>(b1 + 32),
                                                 reinterpret_cast<const __m128i*>(b0 + 32));
          __m256i s = _mm256_sad_epu8(a0, x0);
          s = _mm256_add_epi64(s, _mm256_sad_epu8(a1, x1));
          s = _mm256_add_epi64(s, _mm256_sad_epu8(a2c, _mm256_andnot_si256(m, x2)));
          s = _mm256_add_epi64(
              s, _mm256_slli_epi64(_mm256_sad_epu8(a2d, _mm256_and_si256(m, x2)), 2));
          // 64-bit lanes: [w lo, w hi, w+1 lo, w+1 hi].
          s = _mm256_add_epi64(s, _mm256_srli_si256(s, 8));
          t->d[j][v][w][k] = static_cast<uint16_t>(_mm256_extract_epi16(s, 0));
          t->d[j][v][w + 1][k] = static_cast<uint16_t>(_mm256_extract_epi16(s, 8));
        }
      }
      for (int w = 0; w < kViews; ++w) {
        for (int k = kLightFields; k < kLanes; ++k) t->d[j][v][w][k] = 0xFFFF;
      }
    }
  }
}

__attribute__((target("avx2"))) uint32_t ReduceAvx2(const Table& t) {
  const auto& perms = RotationPermutations();
  __m256i best = _mm256_set1_epi16(-1);
  for (int j = 0; j < kLightFields; ++j) {
    for (int r = 0; r < kRotations; ++r) {
      const uint8_t* p = perms[r].data();
      __m256i acc = _mm256_load_si256(reinterpret_cast<const __m256i*>(t.d[j][0][p[0]]));
      for (int v = 1; v < kViews; ++v) {
        acc = _mm256_adds_epu16(
            acc, _mm256_load_si256(reinterpret_cast<const __m256i*>(t.d[j][v][p[v]])));
      }
      best = _mm256_min_epu16(best, acc);
    }
  }
  alignas(32) uint16_t lanes[kLanes];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), best);
  return *std::min_element(lanes, lanes + kLightFields);
}

// Exact 32-bit minimum from the table, for when the 16-bit sums saturate.
uint32_t ReduceExact(const Table& t) {
  const auto& perms = RotationPermutations();
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (int j = 0; j < kLightFields; ++j) {
    for (int r = 0; r < kRotations; ++r) {
      const uint8_t* p = perms[r].data();
      for (int k = 0; k < kLightFields; ++k) {
        uint32_t sum = 0;
        for (int v = 0; v < kViews; ++v) sum += t.d[j][v][p[v]][k];
        best = std::min(best, sum);
      }
    }
  }
  return best;
}

bool UseAvx2() {
  static const bool use = !DisabledByEnv("LIGHTBONE_LFD_NO_AVX2") && CpuHasAvx2();
  return use;
}

uint32_t ModelDistanceWith(const uint8_t* a, const uint8_t* b, bool avx2) {
  Table t;
  uint32_t d;
  if (avx2) {
    FillTableAvx2(a, b, &t);
    d = ReduceAvx2(t);
  } else {
    FillTableSse2(a, b, &t);
    d = ReduceSse2(t);
  }
  return d < 0xFFFF ? d : ReduceExact(t);
}

}  // namespace

uint32_t ImageDistance(const uint8_t* a, const uint8_t* b) { return Sad48(a, b); }

uint32_t ModelDistance(const uint8_t* a, const uint8_t* b) {
  return ModelDistanceWith(a, b, UseAvx2());
}

uint32_t SketchDistance(const uint8_t* sketch, int count, const uint8_t* model) {
  uint32_t total = 0;
  for (int s = 0; s < count; ++s) {
    const uint8_t* q = sketch + s * kImageStride;
    uint32_t best = std::numeric_limits<uint32_t>::max();
    for (int i = 0; i < kImages; ++i) best = std::min(best, Sad45(q, model + i * kImageStride));
    total += best;
  }
  return total;
}

namespace internal {

uint32_t ImageDistanceScalar(const uint8_t* a, const uint8_t* b) {
  // All 48 bytes once (a loop the compiler vectorizes), then the depth bytes' extra weight.
  uint32_t sum = 0, depth = 0;
  for (int i = 0; i < kImageStride; ++i) sum += static_cast<uint32_t>(std::abs(a[i] - b[i]));
  for (int i = kDepthOffset; i < kImageStride; ++i) depth += static_cast<uint32_t>(std::abs(a[i] - b[i]));
  return sum + (kDepthWeight - 1) * depth;
}

uint32_t ModelDistanceScalar(const uint8_t* a, const uint8_t* b) {
  const auto& perms = RotationPermutations();
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (int j = 0; j < kLightFields; ++j) {
    for (int k = 0; k < kLightFields; ++k) {
      for (int r = 0; r < kRotations; ++r) {
        uint32_t sum = 0;
        for (int v = 0; v < kViews; ++v) {
          sum += ImageDistanceScalar(a + (j * kViews + v) * kImageStride,
                                     b + (k * kViews + perms[r][v]) * kImageStride);
        }
        best = std::min(best, sum);
      }
    }
  }
  return best;
}

uint32_t ModelDistanceSse2(const uint8_t* a, const uint8_t* b) {
  return ModelDistanceWith(a, b, false);
}

uint32_t ModelDistanceAvx2(const uint8_t* a, const uint8_t* b) {
  return UseAvx2() ? ModelDistanceWith(a, b, true) : ModelDistanceWith(a, b, false);
}

bool HasAvx2() { return UseAvx2(); }

}  // namespace internal
}  // namespace lightbone::lfd
