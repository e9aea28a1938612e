// File: cascade_index.cc
//
// The early-jump-out cascade (Chen et al. 2003, sec. 3.2); the stages are listed in
// cascade_index.h. Per candidate and reject stage:
//   - a table T[q][t] (uint16) of the L1 distances between each of the stage's query
//     images q and each model image t is filled; t = w * 10 + k for view w of model
//     light field k, so the 10 light fields of one view are adjacent (positions
//     100..111 repeat images 0..11: padding that loads may read);
//   - for each of the stage's query light fields j and the 60 rotations r, the rows
//     T[q(j, v)][perm[r][v] * 10 ...] of the stage's views v are summed lane-wise, which
//     gives the 10 alignments (j, k = 0..9, r) at once in lanes 0..9 of one vector (lanes
//     10..15 hold sums of other images and are ignored); the stage distance is the
//     minimum over j, r and lanes 0..9.
// Table fill with AVX2: _mm256_sad_epu8 of a query image (broadcast) against 32 bytes of
// model images; four SAD results hold 16 distances in their 64-bit lanes and are merged
// into one vector of 16 uint16 by shifts and ors. Stage 1 reads 8-byte records (8
// Zernike nibbles, unpacked from the plane with one and/shift per 32 bytes), whose slot
// order in the plane is chosen so that the merged lanes come out in t order; stages 2-3
// read the first 16 bytes of the 48-byte records of the descriptor (two records per
// ymm, the two 8-byte halves added after the SAD). No sum can reach 2^16 (stage 1: at
// most 3 x 8 x 15; stages 2-3: at most 10 x 16 x 255 = 40,800), so 16-bit adds are exact
// and the scalar kernels, which add the same integers in 32 bits, give identical
// results.
#include "common/index/cascade_index.h"

#include "common/index/id_table.h"
#include "common/lfd/cpu_features.h"

#include <immintrin.h>
#include <time.h>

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

using internal::kPlaneBytes;
using lfd::kDescriptorBytes;
using lfd::kImageStride;
using lfd::kImages;
using lfd::kLightFields;
using lfd::kRotations;
using lfd::kViews;

constexpr int kPositions = 112;      // table positions t (100 images + 12 repeated)
constexpr int kStage1Coefs = 8;      // Zernike moments of stage 1 (4 bits each)

// Record (light field k, view w) of the image at table position t.
constexpr int RecordOfPosition(int t) {
  const int u = t % kImages;
  return (u % kLightFields) * kViews + u / kLightFields;
}

// Stage-1 plane: slot s = 16g + 4p + l (group g, 32-byte block p of the group, 8-byte
// record l of the block) holds the image of position 16g + 4l + p (the order in which the
// merged SAD lanes come out, see FillPlaneAvx2).
constexpr int PositionOfSlot(int s) {
  const int g = s / 16, p = (s % 16) / 4, l = s % 4;
  return 16 * g + 4 * l + p;
}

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

// One reject stage: which query light fields and views, and which coefficients.
struct StageSpec {
  int nj;              // query light fields 0..nj-1
  int nv;              // views per light field
  int views[kViews];   // the views
  bool plane;          // stage-1 plane (8 coefficients, 4 bits) or the 8-bit descriptor
  int blocks;          // descriptor stages: bit b set = bytes [16b, 16b + 16) of each record
  uint8_t coefs[kStage1Coefs];  // plane stage: the coefficients
};

std::array<StageSpec, kCascadeRejectStages> MakeStages(const CascadeOptions& o) {
  std::array<StageSpec, kCascadeRejectStages> s{};
  for (int i = 0; i < kCascadeRejectStages; ++i) {
    s[i].nj = std::clamp(o.stage_light_fields[i], 1, kLightFields);
    s[i].nv = std::clamp(o.stage_views[i], 1, kViews);
    s[i].plane = i == 0;
    s[i].blocks = i == 0 ? 0 : (o.stage_blocks[i] & 7) != 0 ? (o.stage_blocks[i] & 7) : 1;
    for (int c = 0; c < kStage1Coefs; ++c) {
      s[i].coefs[c] = std::min<uint8_t>(o.stage1_coefficients[c], lfd::kCoefficients - 1);
    }
    const std::vector<int> views = SpreadViews(s[i].nv);
    for (int v = 0; v < s[i].nv; ++v) s[i].views[v] = views[v];
  }
  return s;
}

const std::array<StageSpec, kCascadeRejectStages>& DefaultStages() {
  static const std::array<StageSpec, kCascadeRejectStages> stages = MakeStages(CascadeOptions{});
  return stages;
}

constexpr int kMaxQueryImages = kLightFields * kViews;

// A query descriptor prepared for the stages: each stage's query images as 32-byte
// broadcast vectors (stage 1: the 8 nibbles x 4; stages 2-3: the 16 bytes x 2), and the
// row offsets perm[r][view] * 10 per stage.
struct PreparedQuery {
  const uint8_t* full = nullptr;
  std::array<StageSpec, kCascadeRejectStages> spec;
  alignas(32) uint8_t images[kCascadeRejectStages][kMaxQueryImages][3][32];
  uint8_t offset[kCascadeRejectStages][kRotations][kViews];
};

void Prepare(const uint8_t* q, const std::array<StageSpec, kCascadeRejectStages>& spec,
             PreparedQuery* out) {
  out->full = q;
  out->spec = spec;
  const auto& perms = lfd::RotationPermutations();
  for (int s = 0; s < kCascadeRejectStages; ++s) {
    const StageSpec& st = spec[s];
    for (int j = 0; j < st.nj; ++j) {
      for (int vi = 0; vi < st.nv; ++vi) {
        const uint8_t* rec = q + (j * kViews + st.views[vi]) * kImageStride;
        if (st.plane) {
          uint8_t* dst = out->images[s][j * st.nv + vi][0];
          for (int rep = 0; rep < 4; ++rep) {
            for (int c = 0; c < kStage1Coefs; ++c) dst[rep * 8 + c] = rec[st.coefs[c]] >> 4;
          }
        } else {
          for (int b = 0; b < 3; ++b) {
            uint8_t* dst = out->images[s][j * st.nv + vi][b];
            std::memcpy(dst, rec + 16 * b, 16);
            std::memcpy(dst + 16, rec + 16 * b, 16);
          }
        }
      }
    }
    for (int r = 0; r < kRotations; ++r) {
      for (int vi = 0; vi < st.nv; ++vi) {
        out->offset[s][r][vi] = static_cast<uint8_t>(perms[r][st.views[vi]] * kLightFields);
      }
    }
  }
}

struct alignas(64) Table {
  uint16_t d[kMaxQueryImages][kPositions];
};

// ---- scalar kernels ----

// The stage-1 model image of position t: 8 Zernike nibbles.
void PlaneImageScalar(const uint8_t* plane, int t, uint8_t out[kStage1Coefs]) {
  // Find the slot of position t (inverse of PositionOfSlot: the same 4x4 transpose).
  const int g = t / 16, l = (t % 16) / 4, p = t % 4;
  const int slot = 16 * g + 4 * p + l;
  const int block = slot / 4;  // 32-byte block of the unpacked plane
  const int h = block / 2;     // packed 32-byte block
  const bool high = block % 2 == 1;
  const uint8_t* src = plane + 32 * h + 8 * (slot % 4);
  for (int c = 0; c < kStage1Coefs; ++c) out[c] = high ? src[c] >> 4 : src[c] & 0x0F;
}

void FillScalar(const PreparedQuery& q, int s, const uint8_t* plane, const uint8_t* full,
                Table* t) {
  const StageSpec& st = q.spec[s];
  const int nq = st.nj * st.nv;
  if (st.plane) {
    uint8_t model[kPositions][kStage1Coefs];
    for (int p = 0; p < kPositions; ++p) PlaneImageScalar(plane, p, model[p]);
    for (int qi = 0; qi < nq; ++qi) {
      const uint8_t* a = q.images[s][qi][0];
      for (int p = 0; p < kPositions; ++p) {
        uint32_t sum = 0;
        for (int c = 0; c < kStage1Coefs; ++c) sum += std::abs(a[c] - model[p][c]);
        t->d[qi][p] = static_cast<uint16_t>(sum);
      }
    }
    return;
  }
  for (int qi = 0; qi < nq; ++qi) {
    for (int p = 0; p < kPositions; ++p) {
      const uint8_t* b = full + RecordOfPosition(p) * kImageStride;
      uint32_t sum = 0;
      for (int blk = 0; blk < 3; ++blk) {
        if ((st.blocks >> blk & 1) == 0) continue;
        const uint8_t* a = q.images[s][qi][blk];
        for (int c = 0; c < 16; ++c) sum += std::abs(a[c] - b[16 * blk + c]);
      }
      t->d[qi][p] = static_cast<uint16_t>(sum);
    }
  }
}

uint32_t ReduceScalar(const PreparedQuery& q, int s, const Table& t) {
  const StageSpec& st = q.spec[s];
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (int j = 0; j < st.nj; ++j) {
    for (int r = 0; r < kRotations; ++r) {
      for (int k = 0; k < kLightFields; ++k) {
        uint32_t sum = 0;
        for (int vi = 0; vi < st.nv; ++vi) sum += t.d[j * st.nv + vi][q.offset[s][r][vi] + k];
        best = std::min(best, std::min<uint32_t>(sum, 0xFFFF));  // as the saturating adds
      }
    }
  }
  return best;
}

// ---- AVX2 kernels ----

// Four SAD results (16 sums < 2^16 in their 64-bit lanes) -> 16 uint16: lane 4l + p holds
// lane l of x_p.
__attribute__((target("avx2"))) inline __m256i Merge4(__m256i x0, __m256i x1, __m256i x2,
                                                      __m256i x3) {
  return _mm256_or_si256(_mm256_or_si256(x0, _mm256_slli_epi64(x1, 16)),
                         _mm256_or_si256(_mm256_slli_epi64(x2, 32), _mm256_slli_epi64(x3, 48)));
}

__attribute__((target("avx2"))) void FillPlaneAvx2(const PreparedQuery& q, int s,
                                                    const uint8_t* plane, Table* t) {
  const StageSpec& st = q.spec[s];
  const int nq = st.nj * st.nv;
  const __m256i nib = _mm256_set1_epi8(0x0F);
  for (int g = 0; g < kPositions / 16; ++g) {
    const __m256i p0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(plane + 64 * g));
    const __m256i p1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(plane + 64 * g + 32));
    const __m256i y0 = _mm256_and_si256(p0, nib);
    const __m256i y1 = _mm256_and_si256(_mm256_srli_epi16(p0, 4), nib);
    const __m256i y2 = _mm256_and_si256(p1, nib);
    const __m256i y3 = _mm256_and_si256(_mm256_srli_epi16(p1, 4), nib);
    for (int qi = 0; qi < nq; ++qi) {
      const __m256i a = _mm256_load_si256(reinterpret_cast<const __m256i*>(q.images[s][qi][0]));
      const __m256i m = Merge4(_mm256_sad_epu8(a, y0), _mm256_sad_epu8(a, y1),
                               _mm256_sad_epu8(a, y2), _mm256_sad_epu8(a, y3));
      _mm256_store_si256(reinterpret_cast<__m256i*>(t->d[qi] + 16 * g), m);
    }
  }
}

// Byte offsets of the records loaded for stages 2-3: for group g and quad p, the two
// ymm [rec(16g+p) | rec(16g+8+p)] and [rec(16g+4+p) | rec(16g+12+p)] (after the SAD and
// the fold, 64-bit lane l of quad p holds position 16g + 4l + p).
struct QuadOffsets {
  int lo_a[kPositions / 4], hi_a[kPositions / 4], lo_c[kPositions / 4], hi_c[kPositions / 4];
};
const QuadOffsets& Quads() {
  static const QuadOffsets o = [] {
    QuadOffsets o{};
    for (int g = 0; g < kPositions / 16; ++g) {
      for (int p = 0; p < 4; ++p) {
        const int i = 4 * g + p;
        o.lo_a[i] = RecordOfPosition(16 * g + p) * kImageStride;
        o.hi_a[i] = RecordOfPosition(16 * g + 8 + p) * kImageStride;
        o.lo_c[i] = RecordOfPosition(16 * g + 4 + p) * kImageStride;
        o.hi_c[i] = RecordOfPosition(16 * g + 12 + p) * kImageStride;
      }
    }
    return o;
  }();
  return o;
}

__attribute__((target("avx2"))) inline __m256i Load2(const uint8_t* hi, const uint8_t* lo) {
  return _mm256_inserti128_si256(
      _mm256_castsi128_si256(_mm_loadu_si128(reinterpret_cast<const __m128i*>(lo))),
      _mm_loadu_si128(reinterpret_cast<const __m128i*>(hi)), 1);
}

// SAD of `a` against [A | C] pairs: the two 8-byte halves folded -> [a0, c0, a1, c1] in
// the 64-bit lanes, i.e. positions 16g+p, 16g+4+p, 16g+8+p, 16g+12+p.
__attribute__((target("avx2"))) inline __m256i Fold(__m256i a, __m256i ya, __m256i yc) {
  const __m256i sa = _mm256_sad_epu8(a, ya), sc = _mm256_sad_epu8(a, yc);
  return _mm256_add_epi64(_mm256_unpacklo_epi64(sa, sc), _mm256_unpackhi_epi64(sa, sc));
}

template <int kBlocks>
__attribute__((target("avx2"))) void FillFullAvx2(const PreparedQuery& q, int s,
                                                   const uint8_t* full, Table* t) {
  const StageSpec& st = q.spec[s];
  const int nq = st.nj * st.nv;
  const QuadOffsets& o = Quads();
  for (int g = 0; g < kPositions / 16; ++g) {
    __m256i ya[3][4], yc[3][4];
    for (int b = 0; b < 3; ++b) {
      if ((kBlocks >> b & 1) == 0) continue;
      for (int p = 0; p < 4; ++p) {
        const int i = 4 * g + p;
        ya[b][p] = Load2(full + o.hi_a[i] + 16 * b, full + o.lo_a[i] + 16 * b);
        yc[b][p] = Load2(full + o.hi_c[i] + 16 * b, full + o.lo_c[i] + 16 * b);
      }
    }
    for (int qi = 0; qi < nq; ++qi) {
      __m256i x[4] = {_mm256_setzero_si256(), _mm256_setzero_si256(), _mm256_setzero_si256(),
                      _mm256_setzero_si256()};
      for (int b = 0; b < 3; ++b) {
        if ((kBlocks >> b & 1) == 0) continue;
        const __m256i a = _mm256_load_si256(reinterpret_cast<const __m256i*>(q.images[s][qi][b]));
        for (int p = 0; p < 4; ++p) x[p] = _mm256_add_epi64(x[p], Fold(a, ya[b][p], yc[b][p]));
      }
      _mm256_store_si256(reinterpret_cast<__m256i*>(t->d[qi] + 16 * g), Merge4(x[0], x[1], x[2], x[3]));
    }
  }
}

template <int kNv>
__attribute__((target("avx2"))) uint32_t ReduceAvx2(const PreparedQuery& q, int s, int nj,
                                                     const Table& t) {
  __m256i best = _mm256_set1_epi16(-1);
  for (int j = 0; j < nj; ++j) {
    const uint16_t* rows[kNv];
    for (int vi = 0; vi < kNv; ++vi) rows[vi] = t.d[j * kNv + vi];
    for (int r = 0; r < kRotations; ++r) {
      const uint8_t* off = q.offset[s][r];
      __m256i acc = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rows[0] + off[0]));
      for (int vi = 1; vi < kNv; ++vi) {
        acc = _mm256_adds_epu16(
            acc, _mm256_loadu_si256(reinterpret_cast<const __m256i*>(rows[vi] + off[vi])));
      }
      best = _mm256_min_epu16(best, acc);
    }
  }
  // Lanes 10..15 are other images' sums: mask them, then the horizontal minimum.
  best = _mm256_or_si256(best, _mm256_setr_epi16(0, 0, 0, 0, 0, 0, 0, 0, 0, 0, -1, -1, -1, -1,
                                                 -1, -1));
  const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(best), _mm256_extracti128_si256(best, 1));
  return static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
}

uint32_t StageDistance(const PreparedQuery& q, int s, const uint8_t* plane, const uint8_t* full,
                       bool avx2, Table* t) {
  const StageSpec& st = q.spec[s];
  if (!avx2) {
    FillScalar(q, s, plane, full, t);
    return ReduceScalar(q, s, *t);
  }
  if (st.plane) {
    FillPlaneAvx2(q, s, plane, t);
  } else {
    switch (st.blocks) {
      case 1: FillFullAvx2<1>(q, s, full, t); break;
      case 2: FillFullAvx2<2>(q, s, full, t); break;
      case 3: FillFullAvx2<3>(q, s, full, t); break;
      case 4: FillFullAvx2<4>(q, s, full, t); break;
      case 5: FillFullAvx2<5>(q, s, full, t); break;
      case 6: FillFullAvx2<6>(q, s, full, t); break;
      default: FillFullAvx2<7>(q, s, full, t); break;
    }
  }
  switch (st.nv) {
    case 1:
      return ReduceAvx2<1>(q, s, st.nj, *t);
    case 2:
      return ReduceAvx2<2>(q, s, st.nj, *t);
    case 3:
      return ReduceAvx2<3>(q, s, st.nj, *t);
    case 4:
      return ReduceAvx2<4>(q, s, st.nj, *t);
    case 5:
      return ReduceAvx2<5>(q, s, st.nj, *t);
    case 6:
      return ReduceAvx2<6>(q, s, st.nj, *t);
    case 7:
      return ReduceAvx2<7>(q, s, st.nj, *t);
    case 8:
      return ReduceAvx2<8>(q, s, st.nj, *t);
    case 9:
      return ReduceAvx2<9>(q, s, st.nj, *t);
    default:
      return ReduceAvx2<kViews>(q, s, st.nj, *t);
  }
}

// ---- sketch stage ----

struct PreparedSketch {
  std::vector<std::array<uint8_t, 32>> images;  // 8 nibbles x 4 per sketch record
};

PreparedSketch PrepareSketch(const uint8_t* sketch, int count, const uint8_t* coefs) {
  PreparedSketch out;
  out.images.resize(count);
  for (int i = 0; i < count; ++i) {
    for (int rep = 0; rep < 4; ++rep) {
      for (int c = 0; c < kStage1Coefs; ++c) {
        out.images[i][rep * 8 + c] = sketch[i * kImageStride + coefs[c]] >> 4;
      }
    }
  }
  return out;
}

uint32_t SketchStageScalar(const PreparedSketch& sk, const uint8_t* plane) {
  uint8_t model[kPositions][kStage1Coefs];
  for (int p = 0; p < kPositions; ++p) PlaneImageScalar(plane, p, model[p]);
  uint32_t total = 0;
  for (const auto& a : sk.images) {
    uint32_t best = std::numeric_limits<uint32_t>::max();
    for (int p = 0; p < kPositions; ++p) {
      uint32_t sum = 0;
      for (int c = 0; c < kStage1Coefs; ++c) sum += std::abs(a[c] - model[p][c]);
      best = std::min(best, sum);
    }
    total += best;
  }
  return total;
}

__attribute__((target("avx2"))) uint32_t SketchStageAvx2(const PreparedSketch& sk,
                                                         const uint8_t* plane) {
  const __m256i nib = _mm256_set1_epi8(0x0F);
  __m256i y[kPositions / 4];
  for (int h = 0; h < kPositions / 16; ++h) {
    const __m256i p0 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(plane + 64 * h));
    const __m256i p1 = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(plane + 64 * h + 32));
    y[4 * h] = _mm256_and_si256(p0, nib);
    y[4 * h + 1] = _mm256_and_si256(_mm256_srli_epi16(p0, 4), nib);
    y[4 * h + 2] = _mm256_and_si256(p1, nib);
    y[4 * h + 3] = _mm256_and_si256(_mm256_srli_epi16(p1, 4), nib);
  }
  uint32_t total = 0;
  for (const auto& img : sk.images) {
    const __m256i a = _mm256_loadu_si256(reinterpret_cast<const __m256i*>(img.data()));
    __m256i best = _mm256_set1_epi16(-1);
    for (int g = 0; g < kPositions / 16; ++g) {
      best = _mm256_min_epu16(best, Merge4(_mm256_sad_epu8(a, y[4 * g]), _mm256_sad_epu8(a, y[4 * g + 1]),
                                           _mm256_sad_epu8(a, y[4 * g + 2]),
                                           _mm256_sad_epu8(a, y[4 * g + 3])));
    }
    const __m128i m = _mm_min_epu16(_mm256_castsi256_si128(best), _mm256_extracti128_si256(best, 1));
    total += static_cast<uint32_t>(_mm_cvtsi128_si32(_mm_minpos_epu16(m)) & 0xFFFF);
  }
  return total;
}

// ---- search plumbing ----

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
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

// Positions of the `keep` smallest distances, and every one tying the largest of them
// (all of them when keep >= n), in ascending position order.
std::vector<size_t> Cut(const std::vector<uint32_t>& dist, size_t keep) {
  const size_t n = dist.size();
  std::vector<size_t> kept;
  if (keep >= n) {
    kept.resize(n);
    for (size_t i = 0; i < n; ++i) kept[i] = i;
    return kept;
  }
  std::vector<uint32_t> sorted = dist;
  std::nth_element(sorted.begin(), sorted.begin() + (keep - 1), sorted.end());
  const uint32_t limit = sorted[keep - 1];
  kept.reserve(keep + keep / 8);
  for (size_t i = 0; i < n; ++i) {
    if (dist[i] <= limit) kept.push_back(i);
  }
  return kept;
}

// CPU per candidate of stages 1-3 of the default stages relative to the exact match
// (lightbone-bench-cascade, stage_cpu_ms / candidates: about 0.15, 2.6 and 5.5 us
// against 8.2 us on this 2-core AVX2 machine).
constexpr double kStageCost[kCascadeRejectStages] = {0.02, 0.32, 0.67};
// The sketch stage against the exact sketch distance.
constexpr double kSketchStageCost = 0.15;

size_t KeepCount(size_t floor_factor, double fraction, size_t k, size_t n) {
  const double by_fraction = std::ceil(fraction * static_cast<double>(n));
  return std::max({k, floor_factor * k, static_cast<size_t>(by_fraction)});
}

bool AllowAvx2() {
  static const bool use = !lfd::DisabledByEnv("LIGHTBONE_INDEX_NO_SIMD") &&
                          !lfd::DisabledByEnv("LIGHTBONE_INDEX_NO_AVX2") && lfd::CpuHasAvx2();
  return use;
}

struct Scored {
  uint32_t distance;
  uint32_t slot;
};

// Scores `slots` with score(slot) over `threads` workers, each keeping a bounded max-heap
// of its k best, merged with MergeTopK (ties by id).
template <typename Score>
std::vector<SearchHit> TopK(const std::vector<std::string>& ids, const std::vector<uint32_t>& slots,
                            size_t k, size_t threads, Score score) {
  std::vector<std::vector<SearchHit>> lists(std::max<size_t>(1, threads));
  auto before = [&ids](const Scored& a, const Scored& b) {
    return a.distance != b.distance ? a.distance < b.distance : ids[a.slot] < ids[b.slot];
  };
  ParallelFor(slots.size(), threads, [&](size_t begin, size_t end, size_t t) {
    std::priority_queue<Scored, std::vector<Scored>, decltype(before)> heap(before);
    for (size_t i = begin; i < end; ++i) {
      const Scored s{score(slots[i]), slots[i]};
      if (heap.size() < k) {
        heap.push(s);
      } else if (before(s, heap.top())) {
        heap.pop();
        heap.push(s);
      }
    }
    auto& out = lists[t];
    out.reserve(heap.size());
    while (!heap.empty()) {
      out.push_back(SearchHit{ids[heap.top().slot], heap.top().distance});
      heap.pop();
    }
  });
  return MergeTopK(std::move(lists), k);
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

void PackPlane(const uint8_t* descriptor, uint8_t* out) {
  PackPlane(descriptor, out, CascadeOptions{});
}

void PackPlane(const uint8_t* descriptor, uint8_t* out, const CascadeOptions& options) {
  const StageSpec st = MakeStages(options)[0];
  const uint8_t* coefs = st.coefs;
  // Unpacked: 112 slots x 8 nibbles = 28 blocks of 32 bytes; packed block h holds block
  // 2h in its low and block 2h + 1 in its high nibbles.
  uint8_t unpacked[kPositions * kStage1Coefs];
  for (int slot = 0; slot < kPositions; ++slot) {
    const uint8_t* rec = descriptor + RecordOfPosition(PositionOfSlot(slot)) * kImageStride;
    for (int c = 0; c < kStage1Coefs; ++c) unpacked[slot * kStage1Coefs + c] = rec[coefs[c]] >> 4;
  }
  for (int h = 0; h < static_cast<int>(kPlaneBytes) / 32; ++h) {
    for (int b = 0; b < 32; ++b) {
      out[32 * h + b] = static_cast<uint8_t>(unpacked[64 * h + b] | (unpacked[64 * h + 32 + b] << 4));
    }
  }
}

bool UseAvx2() { return AllowAvx2(); }

std::array<uint32_t, kCascadeRejectStages> StageDistances(const uint8_t* query,
                                                          const uint8_t* model, bool simd) {
  return StageDistances(query, model, simd, CascadeOptions{});
}

std::array<uint32_t, kCascadeRejectStages> StageDistances(const uint8_t* query,
                                                          const uint8_t* model, bool simd,
                                                          const CascadeOptions& options) {
  auto q = std::make_unique<PreparedQuery>();
  Prepare(query, MakeStages(options), q.get());
  uint8_t plane[kPlaneBytes];
  PackPlane(model, plane, options);
  auto t = std::make_unique<Table>();
  std::array<uint32_t, kCascadeRejectStages> out{};
  for (int s = 0; s < kCascadeRejectStages; ++s) {
    out[s] = StageDistance(*q, s, plane, model, simd && AllowAvx2(), t.get());
  }
  return out;
}

uint32_t StageDistanceReference(const uint8_t* query, const uint8_t* model, int stage) {
  const StageSpec& st = DefaultStages()[stage];
  const auto& perms = lfd::RotationPermutations();
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (int j = 0; j < st.nj; ++j) {
    for (int k = 0; k < kLightFields; ++k) {
      for (int r = 0; r < kRotations; ++r) {
        uint32_t sum = 0;
        for (int vi = 0; vi < st.nv; ++vi) {
          const int v = st.views[vi];
          const uint8_t* a = query + (j * kViews + v) * kImageStride;
          const uint8_t* b = model + (k * kViews + perms[r][v]) * kImageStride;
          if (st.plane) {
            for (int c = 0; c < kStage1Coefs; ++c) {
              sum += std::abs((a[st.coefs[c]] >> 4) - (b[st.coefs[c]] >> 4));
            }
          } else {
            for (int c = 0; c < kImageStride; ++c) {
              if (st.blocks >> (c / 16) & 1) sum += std::abs(a[c] - b[c]);
            }
          }
        }
        best = std::min(best, std::min<uint32_t>(sum, 0xFFFF));
      }
    }
  }
  return best;
}

uint32_t SketchStageDistance(const uint8_t* sketch, int count, const uint8_t* model, bool simd) {
  uint8_t plane[kPlaneBytes];
  PackPlane(model, plane);
  const PreparedSketch sk = PrepareSketch(sketch, count, DefaultStages()[0].coefs);
  return simd && AllowAvx2() ? SketchStageAvx2(sk, plane) : SketchStageScalar(sk, plane);
}

}  // namespace internal

void CascadeIndex::Add(const std::string& id, const uint8_t* descriptor) {
  absl::MutexLock lock(&mu_);
  auto [it, inserted] = slots_.try_emplace(id, ids_.size());
  const size_t slot = it->second;
  if (inserted) {
    ids_.push_back(id);
    if (full_.size() + kDescriptorBytes > full_.capacity()) {
      // Grow by 1/4 rather than doubling, as FlatIndex: the arrays are most of the
      // memory. (Bulk loads call Reserve first.)
      const size_t want = ids_.size() + ids_.size() / 4 + 64;
      full_.reserve(want * kDescriptorBytes);
      plane1_.reserve(want * kPlaneBytes);
    }
    full_.resize(ids_.size() * kDescriptorBytes);
    plane1_.resize(ids_.size() * kPlaneBytes);
  }
  std::memcpy(full_.data() + slot * kDescriptorBytes, descriptor, kDescriptorBytes);
  internal::PackPlane(descriptor, plane1_.data() + slot * kPlaneBytes, options_);
}

bool CascadeIndex::Remove(const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto it = slots_.find(id);
  if (it == slots_.end()) return false;
  const size_t hole = it->second;
  const size_t last = ids_.size() - 1;
  slots_.erase(it);
  if (hole != last) {
    std::memcpy(full_.data() + hole * kDescriptorBytes, full_.data() + last * kDescriptorBytes,
                kDescriptorBytes);
    std::memcpy(plane1_.data() + hole * kPlaneBytes, plane1_.data() + last * kPlaneBytes,
                kPlaneBytes);
    ids_[hole] = std::move(ids_[last]);
    slots_[ids_[hole]] = hole;
  }
  ids_.pop_back();
  full_.resize(ids_.size() * kDescriptorBytes);
  plane1_.resize(ids_.size() * kPlaneBytes);
  return true;
}

void CascadeIndex::Reserve(size_t models) {
  absl::MutexLock lock(&mu_);
  if (models <= ids_.size()) return;
  full_.reserve(models * kDescriptorBytes);
  plane1_.reserve(models * kPlaneBytes);
  ids_.reserve(models);
  slots_.reserve(models);
}

size_t CascadeIndex::size() const {
  absl::ReaderMutexLock lock(&mu_);
  return ids_.size();
}

size_t CascadeIndex::MemoryBytes() const {
  absl::ReaderMutexLock lock(&mu_);
  return full_.capacity() + plane1_.capacity() + IdTableBytes(ids_, slots_);
}

bool CascadeIndex::PlanesConsistent() const {
  absl::ReaderMutexLock lock(&mu_);
  const size_t n = ids_.size();
  if (slots_.size() != n || full_.size() != n * kDescriptorBytes ||
      plane1_.size() != n * kPlaneBytes) {
    return false;
  }
  uint8_t p[kPlaneBytes];
  for (size_t slot = 0; slot < n; ++slot) {
    auto it = slots_.find(ids_[slot]);
    if (it == slots_.end() || it->second != slot) return false;
    internal::PackPlane(full_.data() + slot * kDescriptorBytes, p, options_);
    if (std::memcmp(p, plane1_.data() + slot * kPlaneBytes, kPlaneBytes) != 0) return false;
  }
  return true;
}

std::vector<SearchHit> CascadeIndex::SearchModel(const uint8_t* query,
                                                 const SearchOptions& options) const {
  return SearchModels(std::vector<const uint8_t*>{query}, options, nullptr);
}

std::vector<SearchHit> CascadeIndex::SearchModel(const uint8_t* query, const SearchOptions& options,
                                                 CascadeStats* stats) const {
  return SearchModels(std::vector<const uint8_t*>{query}, options, stats);
}

std::vector<SearchHit> CascadeIndex::SearchModels(const std::vector<const uint8_t*>& queries,
                                                  const SearchOptions& options) const {
  return SearchModels(queries, options, nullptr);
}

namespace {

// The candidate slots: every slot not excluded.
std::vector<uint32_t> Candidates(const std::vector<std::string>& ids,
                                 const absl::flat_hash_map<std::string, size_t>& slots,
                                 const SearchOptions& options) {
  const size_t n = ids.size();
  std::vector<char> excluded;
  if (!options.exclude_ids.empty()) {
    excluded.assign(n, 0);
    for (const auto& id : options.exclude_ids) {
      auto it = slots.find(id);
      if (it != slots.end()) excluded[it->second] = 1;
    }
  }
  std::vector<uint32_t> cand;
  cand.reserve(n);
  for (size_t slot = 0; slot < n; ++slot) {
    if (excluded.empty() || !excluded[slot]) cand.push_back(static_cast<uint32_t>(slot));
  }
  return cand;
}

uint32_t ExactDistance(const std::vector<const uint8_t*>& queries, const uint8_t* model,
                       bool simd) {
  uint32_t best = std::numeric_limits<uint32_t>::max();
  for (const uint8_t* q : queries) {
    best = std::min(best, simd ? lfd::ModelDistance(q, model)
                               : lfd::internal::ModelDistanceScalar(q, model));
  }
  return best;
}

}  // namespace

std::vector<SearchHit> CascadeIndex::Exhaustive(const std::vector<const uint8_t*>& queries,
                                                const SearchOptions& options,
                                                CascadeStats* stats) const {
  const std::vector<uint32_t> cand = Candidates(ids_, slots_, options);
  if (cand.empty()) return {};
  if (stats != nullptr) {
    stats->exhaustive = true;
    stats->candidates = cand.size();
    stats->kept.fill(cand.size());
  }
  const bool simd = options_.allow_simd;
  return TopK(ids_, cand, std::min(options.k, cand.size()),
              ThreadCount(options.threads, cand.size(), 32 / queries.size() + 1),
              [&](uint32_t slot) {
                return ExactDistance(queries, full_.data() + size_t{slot} * kDescriptorBytes, simd);
              });
}

std::vector<SearchHit> CascadeIndex::SearchModels(const std::vector<const uint8_t*>& queries,
                                                  const SearchOptions& options,
                                                  CascadeStats* stats) const {
  if (stats != nullptr) *stats = CascadeStats{};
  if (queries.empty()) return {};
  absl::ReaderMutexLock lock(&mu_);
  const size_t n = ids_.size();
  if (n == 0 || options.k == 0) return {};
  if (options.exhaustive) return Exhaustive(queries, options, stats);

  std::vector<uint32_t> cand = Candidates(ids_, slots_, options);
  if (cand.empty()) return {};
  const size_t k = std::min(options.k, cand.size());
  // When the floors keep most of the shard (a small shard, or a k near its size), the
  // stages cost more than they save: match everything exactly instead (same answer).
  std::array<size_t, kCascadeRejectStages> keep{};
  {
    double cost = 0;
    size_t left = cand.size();
    for (int s = 0; s < kCascadeRejectStages; ++s) {
      const size_t floor = std::max(options_.min_survivors_factor, options_.stage_floor_factor[s]);
      keep[s] = options_.keep_fraction[s] >= 1.0 ? left : KeepCount(floor, options_.keep_fraction[s], k, n);
      if (keep[s] < left) {
        cost += static_cast<double>(left) * kStageCost[s];
        left = keep[s];
      }
    }
    cost += static_cast<double>(left);
    if (cost >= static_cast<double>(cand.size())) return Exhaustive(queries, options, stats);
  }
  if (stats != nullptr) stats->candidates = cand.size();

  const bool avx2 = options_.allow_simd && AllowAvx2();
  const auto spec = MakeStages(options_);
  std::vector<std::unique_ptr<PreparedQuery>> prepared;
  for (const uint8_t* q : queries) {
    prepared.push_back(std::make_unique<PreparedQuery>());
    Prepare(q, spec, prepared.back().get());
  }
  const size_t max_threads = ThreadCount(options.threads, n, 1);
  std::vector<std::unique_ptr<Table>> tables(max_threads);
  for (auto& t : tables) t = std::make_unique<Table>();

  auto clock = std::chrono::steady_clock::now();
  double cpu = ThreadCpuMs();
  auto lap = [&](int pass) {
    if (stats == nullptr) return;
    const auto now = std::chrono::steady_clock::now();
    const double now_cpu = ThreadCpuMs();
    stats->ms[pass] = std::chrono::duration<double, std::milli>(now - clock).count();
    stats->cpu_ms[pass] = now_cpu - cpu;
    clock = now;
    cpu = now_cpu;
  };
  std::vector<uint32_t> dist;
  for (int s = 0; s < kCascadeRejectStages; ++s) {
    if (keep[s] >= cand.size()) {
      if (stats != nullptr) stats->kept[s] = cand.size();
      lap(s);
      continue;
    }
    dist.assign(cand.size(), 0);
    ParallelFor(cand.size(), ThreadCount(options.threads, cand.size(), options_.min_per_thread),
                [&](size_t begin, size_t end, size_t t) {
                  Table* table = tables[t].get();
                  for (size_t i = begin; i < end; ++i) {
                    const size_t slot = cand[i];
                    const uint8_t* plane = plane1_.data() + slot * kPlaneBytes;
                    const uint8_t* full = full_.data() + slot * kDescriptorBytes;
                    uint32_t d = std::numeric_limits<uint32_t>::max();
                    for (const auto& q : prepared) {
                      d = std::min(d, StageDistance(*q, s, plane, full, avx2, table));
                    }
                    dist[i] = d;
                  }
                });
    const std::vector<size_t> kept = Cut(dist, keep[s]);
    std::vector<uint32_t> next(kept.size());
    for (size_t i = 0; i < kept.size(); ++i) next[i] = cand[kept[i]];
    cand.swap(next);
    if (stats != nullptr) stats->kept[s] = cand.size();
    lap(s);
  }
  const bool simd = options_.allow_simd;
  auto hits = TopK(ids_, cand, k,
                   ThreadCount(options.threads, cand.size(), 16 / queries.size() + 1),
                   [&](uint32_t slot) {
                     return ExactDistance(queries, full_.data() + size_t{slot} * kDescriptorBytes,
                                          simd);
                   });
  lap(kCascadeRejectStages);
  return hits;
}

std::vector<SearchHit> CascadeIndex::SearchSketch(const uint8_t* sketch, int count,
                                                  const SearchOptions& options) const {
  return SearchSketch(sketch, count, options, nullptr);
}

std::vector<SearchHit> CascadeIndex::SearchSketch(const uint8_t* sketch, int count,
                                                  const SearchOptions& options,
                                                  CascadeStats* stats) const {
  if (stats != nullptr) *stats = CascadeStats{};
  if (count <= 0) return {};
  absl::ReaderMutexLock lock(&mu_);
  const size_t n = ids_.size();
  if (n == 0 || options.k == 0) return {};
  std::vector<uint32_t> cand = Candidates(ids_, slots_, options);
  if (cand.empty()) return {};
  const size_t k = std::min(options.k, cand.size());
  if (stats != nullptr) stats->candidates = cand.size();
  const bool avx2 = options_.allow_simd && AllowAvx2();
  // One sketch record against 100 images is ~0.1 us: threads need thousands of models.
  const size_t min_per_thread = 4096 / static_cast<size_t>(count) + 1;
  auto clock = std::chrono::steady_clock::now();
  const size_t keep = KeepCount(options_.sketch_floor_factor, options_.sketch_keep_fraction, k, n);
  const bool pays = static_cast<double>(keep) + kSketchStageCost * static_cast<double>(cand.size()) <
                    static_cast<double>(cand.size());
  if (!options.exhaustive && pays) {
    const PreparedSketch sk = PrepareSketch(sketch, count, MakeStages(options_)[0].coefs);
    std::vector<uint32_t> dist(cand.size());
    ParallelFor(cand.size(), ThreadCount(options.threads, cand.size(), 4 * min_per_thread),
                [&](size_t begin, size_t end, size_t) {
                  for (size_t i = begin; i < end; ++i) {
                    const uint8_t* plane = plane1_.data() + size_t{cand[i]} * kPlaneBytes;
                    dist[i] = avx2 ? SketchStageAvx2(sk, plane) : SketchStageScalar(sk, plane);
                  }
                });
    const std::vector<size_t> kept = Cut(dist, keep);
    std::vector<uint32_t> next(kept.size());
    for (size_t i = 0; i < kept.size(); ++i) next[i] = cand[kept[i]];
    cand.swap(next);
  } else if (stats != nullptr) {
    stats->exhaustive = true;
  }
  if (stats != nullptr) {
    stats->kept[0] = cand.size();
    stats->ms[0] = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - clock).count();
  }
  auto hits = TopK(ids_, cand, k, ThreadCount(options.threads, cand.size(), min_per_thread),
                   [&](uint32_t slot) {
                     return lfd::SketchDistance(sketch, count,
                                                full_.data() + size_t{slot} * kDescriptorBytes);
                   });
  if (stats != nullptr) {
    stats->ms[kCascadeRejectStages] =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - clock).count() -
        stats->ms[0];
  }
  return hits;
}

}  // namespace lightbone::index
