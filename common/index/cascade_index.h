// File: cascade_index.h
//
// The early-jump-out cascade of Chen et al. 2003, sec. 3.2, as a second ShardIndex. Every
// model is first compared with a cheap partial distance; after each of stages 1-4 the
// candidates whose stage distance exceeds the mean over the stage's candidates are
// rejected, and only the survivors reach the exact 8-bit comparison:
//   1. query light fields {0, 1} x all 10 of the model x 60 rotations, 3 views of each
//      query light field (kStage1Views), the first 8 Zernike moments at 4 bits;
//   2. query light fields 0-4, 5 views (kStage2Views), the first 16 Zernike at 4 bits;
//   3. query light fields 0-6, all 10 views, the first 16 Zernike at 4 bits;
//   4. all 10 x 10 light fields x 60 rotations, all 35 Zernike at 4 bits; the 16 best
//      alignments (query light field, model light field, rotation) are kept per model;
//   5+6. the full 8-bit records (35 Zernike + 10 Fourier) over those 16 alignments. The
//      paper adds the Fourier coefficients as a separate 6th step; without a rejection
//      between them both are one 48-byte SAD, so they are fused.
// The final distance is ModelDistance restricted to the 16 kept alignments, hence >= the
// exhaustive ModelDistance (equal when its best alignment is among the 16).
//
// Deviation from the paper: a stage never leaves fewer than
// max(k, min_survivors_factor * k) candidates; when the mean cut would, every candidate
// whose stage distance is <= that many-th smallest one survives.
//
// Each stage reads its own contiguous slot-major plane (4-bit values packed two per
// byte): 400, 800 and 1,800 bytes per model for stages 1, 2-3 and 4, plus the
// 4,800-byte descriptor for stages 5-6 and sketches. Work within a stage is split over
// threads; the mean is taken over all candidates after the stage, so results do not
// depend on the thread count. Thread-safe like FlatIndex (reader lock for searches).
//
// Measured (lightbone-bench-cascade, one thread, this 2-core AVX2 machine): on the 395
// real furniture-dev descriptors, each queried against the rest, recall@10 against
// FlatIndex is 0.963 (0.931 with the mean cut alone, 0.988 with no rejection at all: the
// 16-alignment restriction alone loses 1.2%); stages 1-4 keep 54%, 50%, 46%, 86% of
// their input (the floor dominates stage 4 at this size). At 10k models (real ones
// replicated with small byte perturbations) stages keep 54%, 51%, 44%, 36%, about 4% of
// the models reach stages 5-6, and a search takes 30 ms against FlatIndex's 83 ms
// (1k: 2.9 vs 8.1 ms); stage 4 (~11 us per candidate, as costly as one ModelDistance)
// takes 40% of it. Memory: 7.9 kB per model against FlatIndex's 4.9 kB.
#ifndef LIGHTBONE_COMMON_INDEX_CASCADE_INDEX_H_
#define LIGHTBONE_COMMON_INDEX_CASCADE_INDEX_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/synchronization/mutex.h"
#include "common/index/flat_index.h"
#include "common/index/topk.h"
#include "common/lfd/layout.h"

namespace lightbone::index {

inline constexpr int kCascadeRejectStages = 4;  // stages 1-4 reject
inline constexpr int kKeptAlignments = 16;

// Views of each query light field compared in stages 1 and 2 (stage 3 uses all 10):
// chosen greedily from view 0 so each next view has the smallest largest |cos| to those
// already chosen (the most spread directions of the dodecahedron).
const std::array<int, 3>& Stage1Views();
const std::array<int, 5>& Stage2Views();

struct CascadeOptions {
  // A stage keeps at least max(k, min_survivors_factor * k) candidates (0: mean cut only,
  // still never fewer than k).
  size_t min_survivors_factor = 4;
  // Below this many candidates per thread a stage runs on one thread.
  size_t min_per_thread = 64;
};

// How many candidates each stage saw and kept (for tests and benchmarks).
struct CascadeStats {
  size_t candidates = 0;                            // scored by stage 1
  std::array<size_t, kCascadeRejectStages> kept{};  // survivors after stages 1..4
  std::array<double, 5> ms{};  // wall time of stages 1, 2, 3, 4 (with their cuts), 5-6
};

// One alignment: light field j of the query, light field k of the model, rotation r
// (view v of the query corresponds to view RotationPermutations()[r][v] of the model).
struct Alignment {
  uint16_t sum = 0;  // stage-4 distance (4-bit Zernike)
  uint8_t j = 0, k = 0, r = 0;
};

class CascadeIndex final : public ShardIndex {
 public:
  CascadeIndex() = default;
  explicit CascadeIndex(const CascadeOptions& options) : options_(options) {}

  void Add(const std::string& id, const uint8_t* descriptor) override;
  bool Remove(const std::string& id) override;
  void Reserve(size_t models) override;
  size_t size() const override;
  size_t MemoryBytes() const override;
  std::vector<SearchHit> SearchModel(const uint8_t* query,
                                     const SearchOptions& options) const override;
  // Exhaustive over the 8-bit records, as FlatIndex.
  std::vector<SearchHit> SearchSketch(const uint8_t* sketch, int count,
                                      const SearchOptions& options) const override;

  // SearchModel, also reporting the stage counts (stats may be null).
  std::vector<SearchHit> SearchModel(const uint8_t* query, const SearchOptions& options,
                                     CascadeStats* stats) const;

  // Whether the planes of every slot equal what Add derives from its descriptor and the
  // id maps agree (for tests after Add/Remove sequences).
  bool PlanesConsistent() const;

 private:
  CascadeOptions options_;
  mutable absl::Mutex mu_;
  std::vector<uint8_t> plane1_ ABSL_GUARDED_BY(mu_);  // stage 1: 100 x 4 bytes per slot
  std::vector<uint8_t> plane2_ ABSL_GUARDED_BY(mu_);  // stages 2-3: 100 x 8 bytes
  std::vector<uint8_t> plane4_ ABSL_GUARDED_BY(mu_);  // stage 4: 100 x 18 bytes
  std::vector<uint8_t> full_ ABSL_GUARDED_BY(mu_);    // stages 5-6: kDescriptorBytes
  std::vector<std::string> ids_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, size_t> slots_ ABSL_GUARDED_BY(mu_);
};

// Exposed for tests and benchmarks.
namespace internal {
// Bytes per image of the packed planes of stages 1, 2-3 and 4.
inline constexpr int kPacked1 = 4, kPacked2 = 8, kPacked4 = 18;
// Packs the first 2 * bytes Zernike values of each image (8-bit >> 4) into `out`
// (kImages * bytes): byte i of an image holds value i in its low and value i + bytes in
// its high nibble (values >= 35 are 0).
void PackPlane(const uint8_t* descriptor, int bytes, uint8_t* out);
// The 16 best stage-4 alignments of `model` for `query` (ascending sum, ties in
// (j, r, k) scan order) and the stage distances of stages 1-3, computed from full
// descriptors with the kernels of `level`: 0 scalar, 1 SSE2, 2 SSE2 fills with AVX2
// reductions (1 without AVX2); all must agree exactly. SearchModel uses 2, or 1 when the
// environment variable LIGHTBONE_INDEX_NO_AVX2 is set, or 0 with LIGHTBONE_INDEX_NO_SIMD.
struct PairStages {
  std::array<uint32_t, 3> stage{};  // stages 1-3
  std::array<Alignment, kKeptAlignments> top{};
  uint32_t final_distance = 0;  // min over `top` of the full 8-bit distance
};
PairStages ComparePair(const uint8_t* query, const uint8_t* model, int level);
}  // namespace internal

}  // namespace lightbone::index

#endif  // LIGHTBONE_COMMON_INDEX_CASCADE_INDEX_H_
