// File: cascade_index.cc
//
// The early-jump-out cascade (Chen et al. 2003, sec. 3.2); the stages are listed in
// cascade_index.h. Per candidate and stage:
//   - the model's packed 4-bit plane record (100 images) is unpacked into bytes;
//   - a table T[q][w][k] of SADs between the stage's query images q and view w of model
//     light field k (k innermost, padded to 16 lanes) is filled (SSE2 _mm_sad_epu8, or
//     scalar loops);
//   - for each query light field j and rotation r the rows T[q(j, v)][perm[r][v]] of the
//     stage's views v are summed lane-wise (saturating 16-bit adds; the sums are at most
//     10 * 35 * 15 = 5,250, so they never saturate and equal the scalar 32-bit sums),
//     giving the 10 alignments (j, k = 0..9, r) at once; stages 1-3 keep the minimum,
//     stage 4 the 16 smallest (a signed compare against the 16th best skips most rows).
// The scalar path does the same arithmetic in the same order, so both give identical
// results (tested).
#include "common/index/cascade_index.h"

#include "common/index/id_table.h"
#include "common/lfd/cpu_features.h"

#include <emmintrin.h>
#include <immintrin.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <limits>
#include <memory>
#include <queue>
#include <thread>
#include <utility>

#include "common/lfd/cameras.h"
#include "common/lfd/match.h"

namespace lightbone::index {
namespace {

using lfd::kDescriptorBytes;
using lfd::kImageStride;
using lfd::kImages;
using lfd::kLightFields;
using lfd::kRotations;
using lfd::kViews;
using lfd::kZernike;
using internal::kPacked1;
using internal::kPacked2;
using internal::kPacked4;

constexpr int kLanes = 16;
constexpr int kStride4 = 48;  // unpacked stage-4 image: 35 values, zero padded

constexpr size_t kPlane1Bytes = size_t{kImages} * kPacked1;
constexpr size_t kPlane2Bytes = size_t{kImages} * kPacked2;
constexpr size_t kPlane4Bytes = size_t{kImages} * kPacked4;

// Greedy spread of `n` views starting at view 0.
std::vector<int> SpreadViews(int n) {
  const auto& dirs = lfd::DodecahedronViews();
  std::vector<int> chosen = {0};
  while (static_cast<int>(chosen.size()) < n) {
    int best = -1;
    double best_cos = 2;
    for (int v = 0; v < kViews; ++v) {
      if (std::find(chosen.begin(), chosen.end(), v) != chosen.end()) continue;
      double worst = 0;
      for (int c : chosen) {
        const auto& a = dirs[v];
        const auto& b = dirs[c];
        worst = std::max(worst, std::abs(static_cast<double>(a[0]) * b[0] +
                                         static_cast<double>(a[1]) * b[1] +
                                         static_cast<double>(a[2]) * b[2]));
      }
      if (worst < best_cos - 1e-9) {
        best_cos = worst;
        best = v;
      }
    }
    chosen.push_back(best);
  }
  return chosen;
}

struct alignas(64) Table {
  uint16_t d[kImages][kViews][kLanes];  // [query image of the stage][model view][model LF]
};

struct Scratch {
  alignas(16) uint8_t model[kImages * kStride4];  // unpacked model images
  Table table;
};

// The query's unpacked images for each stage.
struct Query {
  const uint8_t* full = nullptr;
  int nj[4] = {2, 5, 7, kLightFields};     // query light fields per stage
  int nv[4] = {3, 5, kViews, kViews};      // views per light field per stage
  int stride[4] = {8, 16, 16, kStride4};   // unpacked bytes per image
  int views[4][kViews];                    // the stage's views
  std::vector<uint8_t> images[4];          // [j * nv + v][stride]
};

Query PrepareQuery(const uint8_t* q) {
  Query out;
  out.full = q;
  for (int s = 0; s < 4; ++s) {
    for (int v = 0; v < kViews; ++v) out.views[s][v] = v;
  }
  for (int i = 0; i < 3; ++i) out.views[0][i] = Stage1Views()[i];
  for (int i = 0; i < 5; ++i) out.views[1][i] = Stage2Views()[i];
  const int values[4] = {8, 16, 16, kZernike};
  for (int s = 0; s < 4; ++s) {
    out.images[s].assign(size_t(out.nj[s]) * out.nv[s] * out.stride[s], 0);
    for (int j = 0; j < out.nj[s]; ++j) {
      for (int vi = 0; vi < out.nv[s]; ++vi) {
        const uint8_t* rec = q + (j * kViews + out.views[s][vi]) * kImageStride;
        uint8_t* dst = out.images[s].data() + (j * out.nv[s] + vi) * out.stride[s];
        for (int c = 0; c < values[s]; ++c) dst[c] = rec[c] >> 4;
      }
    }
  }
  return out;
}

// Unpacks a plane record of `bytes` per image into `stride` bytes per image.
void Unpack(const uint8_t* packed, int bytes, int stride, uint8_t* out) {
  for (int i = 0; i < kImages; ++i) {
    const uint8_t* p = packed + i * bytes;
    uint8_t* o = out + i * stride;
    for (int b = 0; b < bytes; ++b) {
      o[b] = p[b] & 0x0F;
      o[b + bytes] = p[b] >> 4;
    }
    for (int b = 2 * bytes; b < stride; ++b) o[b] = 0;
  }
}

inline uint32_t SadScalar(const uint8_t* a, const uint8_t* b, int stride) {
  uint32_t sum = 0;
  for (int i = 0; i < stride; ++i) sum += static_cast<uint32_t>(std::abs(a[i] - b[i]));
  return sum;
}

// Unpacks with SSE2; same bytes as Unpack.
void UnpackSse2(const uint8_t* packed, int bytes, uint8_t* out) {
  const __m128i nib = _mm_set1_epi8(0x0F);
  if (bytes == kPacked1) {  // 4 images per 16 bytes -> 8 unpacked bytes each
    for (int i = 0; i < kImages / 4; ++i) {
      const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(packed + 16 * i));
      const __m128i lo = _mm_and_si128(x, nib), hi = _mm_and_si128(_mm_srli_epi16(x, 4), nib);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 32 * i), _mm_unpacklo_epi32(lo, hi));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 32 * i + 16), _mm_unpackhi_epi32(lo, hi));
    }
  } else if (bytes == kPacked2) {  // 2 images per 16 bytes -> 16 unpacked bytes each
    for (int i = 0; i < kImages / 2; ++i) {
      const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(packed + 16 * i));
      const __m128i lo = _mm_and_si128(x, nib), hi = _mm_and_si128(_mm_srli_epi16(x, 4), nib);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 32 * i), _mm_unpacklo_epi64(lo, hi));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(out + 32 * i + 16), _mm_unpackhi_epi64(lo, hi));
    }
  } else {  // 18 packed bytes -> 48 (36 values, zero padded); the last load ends at 1,798
    for (int i = 0; i < kImages; ++i) {
      const uint8_t* p = packed + i * kPacked4;
      uint8_t* o = out + i * kStride4;
      const __m128i x = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(o + 32), _mm_setzero_si128());
      _mm_storeu_si128(reinterpret_cast<__m128i*>(o), _mm_and_si128(x, nib));
      _mm_storeu_si128(reinterpret_cast<__m128i*>(o + 18),
                       _mm_and_si128(_mm_srli_epi16(x, 4), nib));
      o[16] = p[16] & 0x0F;
      o[17] = p[17] & 0x0F;
      o[34] = p[16] >> 4;
      o[35] = p[17] >> 4;
    }
  }
}

// [sum of a's two 64-bit halves, sum of b's]: the two SADs of 16-byte blocks.
inline __m128i PairSums(__m128i a, __m128i b) {
  return _mm_add_epi64(_mm_unpacklo_epi64(a, b), _mm_unpackhi_epi64(a, b));
}

// Four vectors of two 64-bit sums (each < 32768) -> eight 16-bit lanes in order.
inline __m128i Lanes8(__m128i x01, __m128i x23, __m128i x45, __m128i x67) {
  return _mm_packs_epi32(_mm_packs_epi32(x01, x23), _mm_packs_epi32(x45, x67));
}

// Lanes 8..15 of a row: light fields 8 and 9, then the 0xFFFF padding.
inline __m128i Lanes89(__m128i x89) {
  const __m128i pad = _mm_set_epi16(-1, -1, -1, -1, -1, -1, 0, 0);
  const __m128i z = _mm_setzero_si128();
  return _mm_or_si128(_mm_packs_epi32(_mm_packs_epi32(x89, z), z), pad);
}

inline __m128i Load(const uint8_t* p) { return _mm_loadu_si128(reinterpret_cast<const __m128i*>(p)); }

// SADs of `a` against the model images of view w in light fields k and k + 1, as two
// 64-bit sums.
template <int kStride>
inline __m128i SadPair(const __m128i* a, const uint8_t* model, int k, int w) {
  const uint8_t* b0 = model + (k * kViews + w) * kStride;
  const uint8_t* b1 = b0 + kViews * kStride;
  if constexpr (kStride == 8) {
    const __m128i b = _mm_castpd_si128(_mm_loadh_pd(
        _mm_castsi128_pd(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(b0))),
        reinterpret_cast<const double*>(b1)));
    return _mm_sad_epu8(a[0], b);
  } else {
    __m128i s0 = _mm_sad_epu8(a[0], Load(b0)), s1 = _mm_sad_epu8(a[0], Load(b1));
    for (int o = 1; o < kStride / 16; ++o) {
      s0 = _mm_add_epi64(s0, _mm_sad_epu8(a[o], Load(b0 + 16 * o)));
      s1 = _mm_add_epi64(s1, _mm_sad_epu8(a[o], Load(b1 + 16 * o)));
    }
    return PairSums(s0, s1);
  }
}

template <int kStride>
void FillTableSse2(const Query& q, int s, const uint8_t* model, Table* t) {
  const int nq = q.nj[s] * q.nv[s];
  for (int qi = 0; qi < nq; ++qi) {
    const uint8_t* a = q.images[s].data() + qi * kStride;
    __m128i av[kStride == 8 ? 1 : kStride / 16];
    if constexpr (kStride == 8) {
      const __m128i x = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(a));
      av[0] = _mm_unpacklo_epi64(x, x);
    } else {
      for (int o = 0; o < kStride / 16; ++o) av[o] = Load(a + 16 * o);
    }
    auto& rows = t->d[qi];
    for (int w = 0; w < kViews; ++w) {
      const __m128i lo = Lanes8(SadPair<kStride>(av, model, 0, w), SadPair<kStride>(av, model, 2, w),
                                SadPair<kStride>(av, model, 4, w), SadPair<kStride>(av, model, 6, w));
      _mm_store_si128(reinterpret_cast<__m128i*>(rows[w]), lo);
      _mm_store_si128(reinterpret_cast<__m128i*>(rows[w] + 8),
                      Lanes89(SadPair<kStride>(av, model, 8, w)));
    }
  }
}

// AVX2: two query images per ymm (one per 128-bit half) against each model image
// broadcast to both halves; each half then follows the SSE2 code above exactly.
template <int kStride>
__attribute__((target("avx2"))) inline __m256i SadPairAvx2(const __m256i* a, const uint8_t* model,
                                                            int k, int w) {
  const uint8_t* b0 = model + (k * kViews + w) * kStride;
  const uint8_t* b1 = b0 + kViews * kStride;
  if constexpr (kStride == 8) {
    const __m128i b = _mm_castpd_si128(_mm_loadh_pd(
        _mm_castsi128_pd(_mm_loadl_epi64(reinterpret_cast<const __m128i*>(b0))),
        reinterpret_cast<const double*>(b1)));
    return _mm256_sad_epu8(a[0], _mm256_broadcastsi128_si256(b));
  } else {
    __m256i s0 = _mm256_sad_epu8(a[0], _mm256_broadcastsi128_si256(Load(b0)));
    __m256i s1 = _mm256_sad_epu8(a[0], _mm256_broadcastsi128_si256(Load(b1)));
    for (int o = 1; o < kStride / 16; ++o) {
      s0 = _mm256_add_epi64(s0, _mm256_sad_epu8(a[o], _mm256_broadcastsi128_si256(Load(b0 + 16 * o))));
      s1 = _mm256_add_epi64(s1, _mm256_sad_epu8(a[o], _mm256_broadcastsi128_si256(Load(b1 + 16 * o))));
    }
    return _mm256_add_epi64(_mm256_unpacklo_epi64(s0, s1), _mm256_unpackhi_epi64(s0, s1));
  }
}

template <int kStride>
__attribute__((target("avx2"))) void FillTableAvx2(const Query& q, int s, const uint8_t* model,
                                                    Table* t) {
  const int nq = q.nj[s] * q.nv[s];
  const __m256i pad = _mm256_set_epi16(-1, -1, -1, -1, -1, -1, 0, 0, -1, -1, -1, -1, -1, -1, 0, 0);
  const __m256i z = _mm256_setzero_si256();
  int qi = 0;
  for (; qi + 1 < nq; qi += 2) {
    const uint8_t* a0 = q.images[s].data() + qi * kStride;
    const uint8_t* a1 = a0 + kStride;
    __m256i av[kStride == 8 ? 1 : kStride / 16];
    if constexpr (kStride == 8) {
      const __m128i x = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(a0));
      const __m128i y = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(a1));
      av[0] = _mm256_set_m128i(_mm_unpacklo_epi64(y, y), _mm_unpacklo_epi64(x, x));
    } else {
      for (int o = 0; o < kStride / 16; ++o) av[o] = _mm256_set_m128i(Load(a1 + 16 * o), Load(a0 + 16 * o));
    }
    auto& rows0 = t->d[qi];
    auto& rows1 = t->d[qi + 1];
    for (int w = 0; w < kViews; ++w) {
      const __m256i lo = _mm256_packs_epi32(
          _mm256_packs_epi32(SadPairAvx2<kStride>(av, model, 0, w), SadPairAvx2<kStride>(av, model, 2, w)),
          _mm256_packs_epi32(SadPairAvx2<kStride>(av, model, 4, w), SadPairAvx2<kStride>(av, model, 6, w)));
      const __m256i hi = _mm256_or_si256(
          _mm256_packs_epi32(_mm256_packs_epi32(SadPairAvx2<kStride>(av, model, 8, w), z), z), pad);
      _mm_store_si128(reinterpret_cast<__m128i*>(rows0[w]), _mm256_castsi256_si128(lo));
      _mm_store_si128(reinterpret_cast<__m128i*>(rows1[w]), _mm256_extracti128_si256(lo, 1));
      _mm_store_si128(reinterpret_cast<__m128i*>(rows0[w] + 8), _mm256_castsi256_si128(hi));
      _mm_store_si128(reinterpret_cast<__m128i*>(rows1[w] + 8), _mm256_extracti128_si256(hi, 1));
    }
  }
  if (qi < nq) {  // odd count: the last image with SSE2
    const uint8_t* a = q.images[s].data() + qi * kStride;
    __m128i av[kStride == 8 ? 1 : kStride / 16];
    if constexpr (kStride == 8) {
      const __m128i x = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(a));
      av[0] = _mm_unpacklo_epi64(x, x);
    } else {
      for (int o = 0; o < kStride / 16; ++o) av[o] = Load(a + 16 * o);
    }
    auto& rows = t->d[qi];
    for (int w = 0; w < kViews; ++w) {
      _mm_store_si128(reinterpret_cast<__m128i*>(rows[w]),
                      Lanes8(SadPair<kStride>(av, model, 0, w), SadPair<kStride>(av, model, 2, w),
                             SadPair<kStride>(av, model, 4, w), SadPair<kStride>(av, model, 6, w)));
      _mm_store_si128(reinterpret_cast<__m128i*>(rows[w] + 8), Lanes89(SadPair<kStride>(av, model, 8, w)));
    }
  }
}

bool HaveAvx2();

void FillTable(const Query& q, int s, const uint8_t* model, bool simd, bool avx2, Table* t) {
  if (simd && avx2) {
    if (q.stride[s] == 8) {
      FillTableAvx2<8>(q, s, model, t);
    } else if (q.stride[s] == 16) {
      FillTableAvx2<16>(q, s, model, t);
    } else {
      FillTableAvx2<kStride4>(q, s, model, t);
    }
    return;
  }
  if (simd) {
    if (q.stride[s] == 8) {
      FillTableSse2<8>(q, s, model, t);
    } else if (q.stride[s] == 16) {
      FillTableSse2<16>(q, s, model, t);
    } else {
      FillTableSse2<kStride4>(q, s, model, t);
    }
    return;
  }
  const int nq = q.nj[s] * q.nv[s];
  const int stride = q.stride[s];
  for (int qi = 0; qi < nq; ++qi) {
    const uint8_t* a = q.images[s].data() + qi * stride;
    for (int k = 0; k < kLightFields; ++k) {
      for (int w = 0; w < kViews; ++w) {
        t->d[qi][w][k] = static_cast<uint16_t>(SadScalar(a, model + (k * kViews + w) * stride, stride));
      }
    }
    for (int w = 0; w < kViews; ++w) {
      for (int k = kLightFields; k < kLanes; ++k) t->d[qi][w][k] = 0xFFFF;
    }
  }
}

inline __m128i MinU16(__m128i a, __m128i b) { return _mm_sub_epi16(a, _mm_subs_epu16(a, b)); }

// Minimum over (j, k, r) of the stage-s partial distance.
uint32_t ReduceMin(const Query& q, int s, const Table& t, bool simd) {
  const auto& perms = lfd::RotationPermutations();
  const int nv = q.nv[s];
  if (simd) {
    __m128i best_lo = _mm_set1_epi16(-1), best_hi = _mm_set1_epi16(-1);
    for (int j = 0; j < q.nj[s]; ++j) {
      for (int r = 0; r < kRotations; ++r) {
        __m128i lo = _mm_setzero_si128(), hi = _mm_setzero_si128();
        for (int vi = 0; vi < nv; ++vi) {
          const __m128i* row = reinterpret_cast<const __m128i*>(
              t.d[j * nv + vi][perms[r][q.views[s][vi]]]);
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
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (int j = 0; j < q.nj[s]; ++j) {
    for (int r = 0; r < kRotations; ++r) {
      for (int k = 0; k < kLightFields; ++k) {
        uint32_t sum = 0;
        for (int vi = 0; vi < nv; ++vi) sum += t.d[j * nv + vi][perms[r][q.views[s][vi]]][k];
        best = std::min(best, sum);
      }
    }
  }
  return best;
}

// The 16 smallest stage-4 alignments, ascending; an equal sum found later ranks after.
struct Top {
  std::array<Alignment, kKeptAlignments> a;
  int n = 0;
  uint16_t Threshold() const { return n < kKeptAlignments ? 0x7FFF : a[kKeptAlignments - 1].sum; }
  void Insert(uint16_t sum, int j, int k, int r) {
    if (sum >= Threshold()) return;
    int p = n < kKeptAlignments ? n : kKeptAlignments - 1;
    while (p > 0 && a[p - 1].sum > sum) {
      a[p] = a[p - 1];
      --p;
    }
    a[p] = Alignment{sum, static_cast<uint8_t>(j), static_cast<uint8_t>(k),
                     static_cast<uint8_t>(r)};
    if (n < kKeptAlignments) ++n;
  }
};

void ReduceTop(const Query& q, const Table& t, bool simd, Top* top) {
  const auto& perms = lfd::RotationPermutations();
  constexpr int s = 3;
  for (int j = 0; j < kLightFields; ++j) {
    for (int r = 0; r < kRotations; ++r) {
      const uint8_t* p = perms[r].data();
      if (simd) {
        __m128i lo = _mm_setzero_si128(), hi = _mm_setzero_si128();
        for (int v = 0; v < kViews; ++v) {
          const __m128i* row = reinterpret_cast<const __m128i*>(t.d[j * kViews + v][p[v]]);
          lo = _mm_adds_epu16(lo, _mm_load_si128(row));
          hi = _mm_adds_epu16(hi, _mm_load_si128(row + 1));
        }
        // Real lanes are <= 5,250, so a signed compare is exact; padding lanes masked.
        const __m128i thr = _mm_set1_epi16(static_cast<int16_t>(top->Threshold()));
        const int mask = _mm_movemask_epi8(_mm_cmplt_epi16(lo, thr)) |
                         ((_mm_movemask_epi8(_mm_cmplt_epi16(hi, thr)) & 0xF) << 16);
        if (mask == 0) continue;
        alignas(16) uint16_t lanes[kLanes];
        _mm_store_si128(reinterpret_cast<__m128i*>(lanes), lo);
        _mm_store_si128(reinterpret_cast<__m128i*>(lanes + 8), hi);
        for (int k = 0; k < kLightFields; ++k) {
          if (mask & (1 << (2 * k))) top->Insert(lanes[k], j, k, r);
        }
      } else {
        for (int k = 0; k < kLightFields; ++k) {
          uint32_t sum = 0;
          for (int v = 0; v < kViews; ++v) sum += t.d[j * kViews + v][p[v]][k];
          top->Insert(static_cast<uint16_t>(sum), j, k, r);
        }
      }
    }
  }
  (void)s;
}

__attribute__((target("avx2"))) uint32_t ReduceMinAvx2(const Query& q, int s, const Table& t) {
  const auto& perms = lfd::RotationPermutations();
  const int nv = q.nv[s];
  __m256i best = _mm256_set1_epi16(-1);
  for (int j = 0; j < q.nj[s]; ++j) {
    for (int r = 0; r < kRotations; ++r) {
      __m256i acc = _mm256_setzero_si256();
      for (int vi = 0; vi < nv; ++vi) {
        acc = _mm256_adds_epu16(acc, _mm256_load_si256(reinterpret_cast<const __m256i*>(
                                         t.d[j * nv + vi][perms[r][q.views[s][vi]]])));
      }
      best = _mm256_min_epu16(best, acc);
    }
  }
  alignas(32) uint16_t lanes[kLanes];
  _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), best);
  return *std::min_element(lanes, lanes + kLightFields);
}

__attribute__((target("avx2"))) void ReduceTopAvx2(const Table& t, Top* top) {
  const auto& perms = lfd::RotationPermutations();
  for (int j = 0; j < kLightFields; ++j) {
    for (int r = 0; r < kRotations; ++r) {
      const uint8_t* p = perms[r].data();
      __m256i acc = _mm256_load_si256(reinterpret_cast<const __m256i*>(t.d[j * kViews][p[0]]));
      for (int v = 1; v < kViews; ++v) {
        acc = _mm256_adds_epu16(
            acc, _mm256_load_si256(reinterpret_cast<const __m256i*>(t.d[j * kViews + v][p[v]])));
      }
      // Real lanes are <= 5,250, so a signed compare is exact; padding lanes masked.
      const __m256i thr = _mm256_set1_epi16(static_cast<int16_t>(top->Threshold()));
      const int mask = _mm256_movemask_epi8(_mm256_cmpgt_epi16(thr, acc)) & 0xFFFFF;
      if (mask == 0) continue;
      alignas(32) uint16_t lanes[kLanes];
      _mm256_store_si256(reinterpret_cast<__m256i*>(lanes), acc);
      for (int k = 0; k < kLightFields; ++k) {
        if (mask & (1 << (2 * k))) top->Insert(lanes[k], j, k, r);
      }
    }
  }
}

bool HaveAvx2() {
  static const bool have = !lfd::DisabledByEnv("LIGHTBONE_INDEX_NO_AVX2") && lfd::CpuHasAvx2();
  return have;
}

// Stage s (0-based, 0..2) partial distance from the model's packed plane record.
uint32_t StagePartial(const Query& q, int s, const uint8_t* plane, bool simd, bool avx2,
                      Scratch* scratch) {
  if (simd) {
    UnpackSse2(plane, s == 0 ? kPacked1 : kPacked2, scratch->model);
  } else {
    Unpack(plane, s == 0 ? kPacked1 : kPacked2, q.stride[s], scratch->model);
  }
  FillTable(q, s, scratch->model, simd, avx2, &scratch->table);
  if (simd && avx2) return ReduceMinAvx2(q, s, scratch->table);
  return ReduceMin(q, s, scratch->table, simd);
}

void Stage4(const Query& q, const uint8_t* plane, bool simd, bool avx2, Scratch* scratch,
            Top* top) {
  if (simd) {
    UnpackSse2(plane, kPacked4, scratch->model);
  } else {
    Unpack(plane, kPacked4, kStride4, scratch->model);
  }
  FillTable(q, 3, scratch->model, simd, avx2, &scratch->table);
  top->n = 0;
  if (simd && avx2) {
    ReduceTopAvx2(scratch->table, top);
  } else {
    ReduceTop(q, scratch->table, simd, top);
  }
}

uint32_t FinalDistance(const uint8_t* query, const uint8_t* model, const Top& top) {
  const auto& perms = lfd::RotationPermutations();
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (int i = 0; i < top.n; ++i) {
    const Alignment& a = top.a[i];
    uint32_t sum = 0;
    for (int v = 0; v < kViews; ++v) {
      sum += lfd::ImageDistance(query + (a.j * kViews + v) * kImageStride,
                                model + (a.k * kViews + perms[a.r][v]) * kImageStride);
    }
    best = std::min(best, sum);
  }
  return best;
}

bool UseSimd() {
  static const bool use = !lfd::DisabledByEnv("LIGHTBONE_INDEX_NO_SIMD") && lfd::CpuHasSse2();
  return use;
}

size_t ThreadCount(int requested, size_t n, size_t min_per_thread) {
  size_t threads = requested > 0 ? static_cast<size_t>(requested)
                                 : std::max(1u, std::thread::hardware_concurrency());
  return std::max<size_t>(1, std::min(threads, n / std::max<size_t>(1, min_per_thread)));
}

// Runs fn(begin, end, worker) over [0, n) in `threads` contiguous chunks.
template <typename Fn>
void ParallelFor(size_t n, size_t threads, Fn fn) {
  if (threads <= 1) {
    fn(size_t{0}, n, size_t{0});
    return;
  }
  const size_t chunk = (n + threads - 1) / threads;
  std::vector<std::thread> workers;
  workers.reserve(threads - 1);
  for (size_t t = 1; t < threads; ++t) {
    const size_t begin = std::min(n, t * chunk), end = std::min(n, begin + chunk);
    workers.emplace_back([&fn, begin, end, t] { fn(begin, end, t); });
  }
  fn(0, std::min(n, chunk), 0);
  for (auto& w : workers) w.join();
}

// Positions of the candidates that survive the mean cut (distance <= mean), never fewer
// than `floor` (then all with distance <= the floor-th smallest).
std::vector<size_t> Cut(const std::vector<uint32_t>& dist, size_t floor) {
  const size_t n = dist.size();
  std::vector<size_t> kept;
  if (n <= floor) {
    kept.resize(n);
    for (size_t i = 0; i < n; ++i) kept[i] = i;
    return kept;
  }
  uint64_t sum = 0;
  for (uint32_t d : dist) sum += d;
  for (size_t i = 0; i < n; ++i) {
    if (uint64_t{dist[i]} * n <= sum) kept.push_back(i);
  }
  if (kept.size() >= floor) return kept;
  std::vector<uint32_t> sorted = dist;
  std::nth_element(sorted.begin(), sorted.begin() + (floor - 1), sorted.end());
  const uint32_t limit = sorted[floor - 1];
  kept.clear();
  for (size_t i = 0; i < n; ++i) {
    if (dist[i] <= limit) kept.push_back(i);
  }
  return kept;
}

void PackInto(const uint8_t* descriptor, std::vector<uint8_t>* plane, size_t slot, int bytes) {
  internal::PackPlane(descriptor, bytes, plane->data() + slot * kImages * bytes);
}

}  // namespace

const std::array<int, 3>& Stage1Views() {
  static const std::array<int, 3> views = [] {
    const auto v = SpreadViews(3);
    return std::array<int, 3>{v[0], v[1], v[2]};
  }();
  return views;
}

const std::array<int, 5>& Stage2Views() {
  static const std::array<int, 5> views = [] {
    const auto v = SpreadViews(5);
    return std::array<int, 5>{v[0], v[1], v[2], v[3], v[4]};
  }();
  return views;
}

namespace internal {

void PackPlane(const uint8_t* descriptor, int bytes, uint8_t* out) {
  for (int i = 0; i < kImages; ++i) {
    const uint8_t* rec = descriptor + i * kImageStride;
    for (int b = 0; b < bytes; ++b) {
      const uint8_t lo = rec[b] >> 4;
      const uint8_t hi = b + bytes < kZernike ? rec[b + bytes] >> 4 : 0;
      out[i * bytes + b] = static_cast<uint8_t>(lo | (hi << 4));
    }
  }
}

PairStages ComparePair(const uint8_t* query, const uint8_t* model, int level) {
  const bool simd = level >= 1;
  const bool avx2 = level >= 2 && HaveAvx2();
  const Query q = PrepareQuery(query);
  std::vector<uint8_t> p1(kPlane1Bytes), p2(kPlane2Bytes), p4(kPlane4Bytes);
  PackPlane(model, kPacked1, p1.data());
  PackPlane(model, kPacked2, p2.data());
  PackPlane(model, kPacked4, p4.data());
  auto scratch = std::make_unique<Scratch>();
  PairStages out;
  out.stage[0] = StagePartial(q, 0, p1.data(), simd, avx2, scratch.get());
  out.stage[1] = StagePartial(q, 1, p2.data(), simd, avx2, scratch.get());
  out.stage[2] = StagePartial(q, 2, p2.data(), simd, avx2, scratch.get());
  Top top;
  Stage4(q, p4.data(), simd, avx2, scratch.get(), &top);
  out.top = top.a;
  out.final_distance = FinalDistance(query, model, top);
  return out;
}

}  // namespace internal

void CascadeIndex::Add(const std::string& id, const uint8_t* descriptor) {
  absl::MutexLock lock(&mu_);
  auto [it, inserted] = slots_.try_emplace(id, ids_.size());
  const size_t slot = it->second;
  if (inserted) {
    ids_.push_back(id);
    if (full_.size() + kDescriptorBytes > full_.capacity()) {
      // 1/4 growth, as FlatIndex: the planes are most of the memory.
      const size_t want = ids_.size() + ids_.size() / 4 + 64;
      full_.reserve(want * kDescriptorBytes);
      plane1_.reserve(want * kPlane1Bytes);
      plane2_.reserve(want * kPlane2Bytes);
      plane4_.reserve(want * kPlane4Bytes);
    }
    full_.resize(ids_.size() * kDescriptorBytes);
    plane1_.resize(ids_.size() * kPlane1Bytes);
    plane2_.resize(ids_.size() * kPlane2Bytes);
    plane4_.resize(ids_.size() * kPlane4Bytes);
  }
  std::memcpy(full_.data() + slot * kDescriptorBytes, descriptor, kDescriptorBytes);
  PackInto(descriptor, &plane1_, slot, kPacked1);
  PackInto(descriptor, &plane2_, slot, kPacked2);
  PackInto(descriptor, &plane4_, slot, kPacked4);
}

bool CascadeIndex::Remove(const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto it = slots_.find(id);
  if (it == slots_.end()) return false;
  const size_t hole = it->second;
  const size_t last = ids_.size() - 1;
  slots_.erase(it);
  if (hole != last) {
    auto move = [&](std::vector<uint8_t>* v, size_t bytes) {
      std::memcpy(v->data() + hole * bytes, v->data() + last * bytes, bytes);
    };
    move(&full_, kDescriptorBytes);
    move(&plane1_, kPlane1Bytes);
    move(&plane2_, kPlane2Bytes);
    move(&plane4_, kPlane4Bytes);
    ids_[hole] = std::move(ids_[last]);
    slots_[ids_[hole]] = hole;
  }
  ids_.pop_back();
  full_.resize(ids_.size() * kDescriptorBytes);
  plane1_.resize(ids_.size() * kPlane1Bytes);
  plane2_.resize(ids_.size() * kPlane2Bytes);
  plane4_.resize(ids_.size() * kPlane4Bytes);
  return true;
}

void CascadeIndex::Reserve(size_t models) {
  absl::MutexLock lock(&mu_);
  if (models <= ids_.size()) return;
  full_.reserve(models * kDescriptorBytes);
  plane1_.reserve(models * kPlane1Bytes);
  plane2_.reserve(models * kPlane2Bytes);
  plane4_.reserve(models * kPlane4Bytes);
  ids_.reserve(models);
  slots_.reserve(models);
}

size_t CascadeIndex::size() const {
  absl::ReaderMutexLock lock(&mu_);
  return ids_.size();
}

size_t CascadeIndex::MemoryBytes() const {
  absl::ReaderMutexLock lock(&mu_);
  return full_.capacity() + plane1_.capacity() + plane2_.capacity() + plane4_.capacity() +
         IdTableBytes(ids_, slots_);
}

bool CascadeIndex::PlanesConsistent() const {
  absl::ReaderMutexLock lock(&mu_);
  const size_t n = ids_.size();
  if (slots_.size() != n || full_.size() != n * kDescriptorBytes ||
      plane1_.size() != n * kPlane1Bytes || plane2_.size() != n * kPlane2Bytes ||
      plane4_.size() != n * kPlane4Bytes) {
    return false;
  }
  std::vector<uint8_t> p(kPlane4Bytes);
  for (size_t slot = 0; slot < n; ++slot) {
    auto it = slots_.find(ids_[slot]);
    if (it == slots_.end() || it->second != slot) return false;
    const uint8_t* d = full_.data() + slot * kDescriptorBytes;
    internal::PackPlane(d, kPacked1, p.data());
    if (std::memcmp(p.data(), plane1_.data() + slot * kPlane1Bytes, kPlane1Bytes) != 0) return false;
    internal::PackPlane(d, kPacked2, p.data());
    if (std::memcmp(p.data(), plane2_.data() + slot * kPlane2Bytes, kPlane2Bytes) != 0) return false;
    internal::PackPlane(d, kPacked4, p.data());
    if (std::memcmp(p.data(), plane4_.data() + slot * kPlane4Bytes, kPlane4Bytes) != 0) return false;
  }
  return true;
}

std::vector<SearchHit> CascadeIndex::SearchModel(const uint8_t* query,
                                                 const SearchOptions& options) const {
  return SearchModel(query, options, nullptr);
}

std::vector<SearchHit> CascadeIndex::SearchModel(const uint8_t* query,
                                                 const SearchOptions& options,
                                                 CascadeStats* stats) const {
  if (stats != nullptr) *stats = CascadeStats{};
  absl::ReaderMutexLock lock(&mu_);
  const size_t n = ids_.size();
  if (n == 0 || options.k == 0) return {};

  std::vector<char> excluded;
  if (!options.exclude_ids.empty()) {
    excluded.assign(n, 0);
    for (const auto& id : options.exclude_ids) {
      auto it = slots_.find(id);
      if (it != slots_.end()) excluded[it->second] = 1;
    }
  }
  std::vector<uint32_t> cand;
  cand.reserve(n);
  for (size_t slot = 0; slot < n; ++slot) {
    if (excluded.empty() || !excluded[slot]) cand.push_back(static_cast<uint32_t>(slot));
  }
  if (cand.empty()) return {};
  const size_t k = std::min(options.k, cand.size());
  const size_t floor = std::max(k, options_.min_survivors_factor * k);
  if (stats != nullptr) stats->candidates = cand.size();

  const Query q = PrepareQuery(query);
  const bool simd = UseSimd();
  const bool avx2 = simd && HaveAvx2();
  const size_t max_threads = ThreadCount(options.threads, n, 1);
  std::vector<std::unique_ptr<Scratch>> scratch(max_threads);
  for (auto& s : scratch) s = std::make_unique<Scratch>();

  auto clock = std::chrono::steady_clock::now();
  auto lap = [&](int pass) {
    if (stats == nullptr) return;
    const auto now = std::chrono::steady_clock::now();
    stats->ms[pass] = std::chrono::duration<double, std::milli>(now - clock).count();
    clock = now;
  };
  std::vector<uint32_t> dist;
  // Stages 1-3.
  for (int s = 0; s < 3; ++s) {
    dist.assign(cand.size(), 0);
    const std::vector<uint8_t>& plane = s == 0 ? plane1_ : plane2_;
    const size_t record = s == 0 ? kPlane1Bytes : kPlane2Bytes;
    ParallelFor(cand.size(), ThreadCount(options.threads, cand.size(), options_.min_per_thread),
                [&](size_t begin, size_t end, size_t t) {
                  for (size_t i = begin; i < end; ++i) {
                    dist[i] = StagePartial(q, s, plane.data() + cand[i] * record, simd, avx2,
                                           scratch[t].get());
                  }
                });
    const std::vector<size_t> kept = Cut(dist, floor);
    std::vector<uint32_t> next(kept.size());
    for (size_t i = 0; i < kept.size(); ++i) next[i] = cand[kept[i]];
    cand.swap(next);
    if (stats != nullptr) stats->kept[s] = cand.size();
    lap(s);
  }
  // Stage 4: 16 best alignments per candidate.
  std::vector<Top> tops(cand.size());
  dist.assign(cand.size(), 0);
  ParallelFor(cand.size(), ThreadCount(options.threads, cand.size(), options_.min_per_thread / 4),
              [&](size_t begin, size_t end, size_t t) {
                for (size_t i = begin; i < end; ++i) {
                  Stage4(q, plane4_.data() + cand[i] * kPlane4Bytes, simd, avx2, scratch[t].get(),
                         &tops[i]);
                  dist[i] = tops[i].a[0].sum;
                }
              });
  const std::vector<size_t> kept = Cut(dist, floor);
  if (stats != nullptr) stats->kept[3] = kept.size();
  lap(3);
  // Stages 5-6 on the survivors.
  std::vector<uint32_t> final_dist(kept.size());
  ParallelFor(kept.size(), ThreadCount(options.threads, kept.size(), options_.min_per_thread / 4),
              [&](size_t begin, size_t end, size_t) {
                for (size_t i = begin; i < end; ++i) {
                  final_dist[i] = FinalDistance(query, full_.data() + cand[kept[i]] * kDescriptorBytes,
                                                tops[kept[i]]);
                }
              });
  lap(4);

  // Bounded max-heap of the k best (distance, slot), ties by id.
  struct Scored {
    uint32_t distance;
    size_t slot;
  };
  auto before = [this](const Scored& a, const Scored& b) {
    return a.distance != b.distance ? a.distance < b.distance : ids_[a.slot] < ids_[b.slot];
  };
  std::priority_queue<Scored, std::vector<Scored>, decltype(before)> heap(before);
  for (size_t i = 0; i < kept.size(); ++i) {
    const Scored s{final_dist[i], cand[kept[i]]};
    if (heap.size() < k) {
      heap.push(s);
    } else if (before(s, heap.top())) {
      heap.pop();
      heap.push(s);
    }
  }
  std::vector<SearchHit> hits(heap.size());
  for (size_t i = hits.size(); i-- > 0;) {
    hits[i] = SearchHit{ids_[heap.top().slot], heap.top().distance};
    heap.pop();
  }
  return hits;
}

std::vector<SearchHit> CascadeIndex::SearchSketch(const uint8_t* sketch, int count,
                                                  const SearchOptions& options) const {
  if (count <= 0) return {};
  absl::ReaderMutexLock lock(&mu_);
  const size_t n = ids_.size();
  if (n == 0 || options.k == 0) return {};
  std::vector<char> excluded(n, 0);
  for (const auto& id : options.exclude_ids) {
    auto it = slots_.find(id);
    if (it != slots_.end()) excluded[it->second] = 1;
  }
  const size_t min_per_thread = 4096 / static_cast<size_t>(count) + 1;
  const size_t threads = ThreadCount(options.threads, n, min_per_thread);
  std::vector<std::vector<SearchHit>> lists(threads);
  ParallelFor(n, threads, [&](size_t begin, size_t end, size_t t) {
    std::vector<std::pair<uint32_t, size_t>> scored;
    for (size_t slot = begin; slot < end; ++slot) {
      if (excluded[slot]) continue;
      scored.emplace_back(lfd::SketchDistance(sketch, count, full_.data() + slot * kDescriptorBytes),
                          slot);
    }
    // MergeTopK below keeps the global k; each worker hands over only its own k best.
    auto rank = [this](const std::pair<uint32_t, size_t>& a, const std::pair<uint32_t, size_t>& b) {
      return a.first != b.first ? a.first < b.first : ids_[a.second] < ids_[b.second];
    };
    const size_t keep = std::min(options.k, scored.size());
    std::partial_sort(scored.begin(), scored.begin() + keep, scored.end(), rank);
    for (size_t i = 0; i < keep; ++i) lists[t].push_back(SearchHit{ids_[scored[i].second], scored[i].first});
  });
  return MergeTopK(std::move(lists), options.k);
}

}  // namespace lightbone::index
