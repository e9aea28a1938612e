// File: cascade_index.h
//
// The early-jump-out cascade of Chen et al. 2003, sec. 3.2: the default ShardIndex. Every
// model is first compared with a cheap partial distance; after each reject stage only
// the best-ranked candidates go on, and the survivors of the last one get the exact
// LightField distance (lfd::ModelDistance), so every distance it reports is exact and
// the ranking among the survivors is the exhaustive one.
//   1. query light fields {0, 1} x all 10 of the model x 60 rotations, 3 views of each
//      query light field (Stage1Views), the first 8 Zernike moments at 4 bits (the
//      paper's stage 1), from a 448-byte per-model plane scanned front to back;
//   2. query light fields 0-4, 5 views (Stage2Views), the first 16 Zernike moments (the
//      paper's stage 2), read from the 8-bit descriptor itself;
//   3. query light fields 0-6, all 10 views, the first 16 Zernike (the paper's stage 3),
//      also from the 8-bit descriptor;
//   4-6. the full 8-bit match over all 6,000 alignments, Zernike and Fourier together.
// Deviations from the paper, each measured (see BENCHMARKS.md and
// lightbone-bench-cascade):
//   - Stages 2-3 read the 8-bit Zernike bytes of the stored descriptor instead of 4-bit
//     planes of their own: one copy of the data serves them, the final stage and
//     exhaustive search, and the extra memory is the 448-byte stage-1 plane only.
//   - The paper's 4th stage (all alignments at 4-bit Zernike, keeping the top 16 for the
//     8-bit stages 5-6) costs as much as the full 8-bit match here (both are one SAD
//     table of 100 x 100 records), and restricting the 8-bit stages to 16 alignments
//     lost 1.2% of recall@10 on its own, so stages 4-6 are one exact full match.
//   - The cut after a stage is a rank (keep the best max(floor * k, fraction * n) by the
//     stage distance, every tie of the last one kept) rather than the mean: selecting a
//     rank is O(n) like the mean, and unlike the mean it keeps enough candidates in small
//     shards and few in large ones.
//   - When the floors would keep most of a shard (a few hundred models, or k near the
//     shard size, e.g. `lightbone eval` asking for the whole ranking) the stages would
//     cost more than they save and every model is matched exactly instead.
// A query may be several descriptors (the same model under other camera orientations);
// a model's stage and final distances are then the minimum over them.
//
// Measured (lightbone-bench-cascade, one thread, thread CPU, the 2-core AVX2 machine
// under load; catalogues of furniture-dev + CGAL meshes + 3 transformed re-extractions
// each = 2,132 real descriptors, grown with light-field-shuffled, view-rotated, +-24
// noisy copies): recall@10 against exhaustive matching 0.998 on the 2,132 real ones
// alone, 1.000 at 10k and 100k; 10k models 8-9 ms a query (exhaustive 80-100 ms), 100k
// models 68 ms (exhaustive 820 ms); sketches of 2 images 1.4-1.6 ms at 10k; 5.35 kB
// per model with the id table. Stage 1 keeps 12.7% at 10k, stage 2 24% of those,
// stage 3 40% of those: ~120 models get the exact match.
//
// Memory per model: the 4,800-byte descriptor + the 448-byte plane + the id table.
// The kernels use AVX2 when the CPU has it, else portable scalar code (results are
// identical: integer sums in the same order of magnitude with no saturation; tested).
// LIGHTBONE_INDEX_NO_AVX2 or LIGHTBONE_INDEX_NO_SIMD (environment) force the scalar
// path. Work within a stage is split over threads; the cut is taken over all candidates
// after the stage, so results do not depend on the thread count. Thread-safe like
// FlatIndex (reader lock for searches).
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

inline constexpr int kCascadeRejectStages = 3;  // stages 1-3 reject

// Views of each query light field compared in stages 1 and 2 (stage 3 uses all 10):
// chosen greedily from view 0 so each next view has the smallest largest |cos| to those
// already chosen (the most spread directions of the dodecahedron).
const std::array<int, 3>& Stage1Views();
const std::array<int, 5>& Stage2Views();

struct CascadeOptions {
  // Reject stage s keeps the best max(floor_s * k, keep_fraction[s] * n) candidates by
  // its stage distance (n: the models searched; every candidate tying the last kept one
  // is kept too), where floor_s = max(min_survivors_factor, stage_floor_factor[s]).
  // A keep_fraction >= 1 skips the stage. A k of the whole shard never rejects.
  size_t min_survivors_factor = 10;
  std::array<size_t, kCascadeRejectStages> stage_floor_factor = {100, 30, 12};
  std::array<double, kCascadeRejectStages> keep_fraction = {0.12, 0.02, 0.005};
  // Query light fields (0..n-1) and views per light field of stages 1-3 (the paper's
  // 2 x 3, 5 x 5, 7 x 10); views are spread greedily as Stage1Views.
  std::array<int, kCascadeRejectStages> stage_light_fields = {2, 5, 7};
  std::array<int, kCascadeRejectStages> stage_views = {3, 5, 10};
  // Stages 2-3: which 16-byte blocks of each 48-byte record they compare (bit b: bytes
  // 16b..16b+15; 1 = the first 16 Zernike moments, 4 = Zernike 32-34 and the 10 Fourier
  // coefficients). Stage 1: the coefficients its plane holds (indices into the record).
  std::array<int, kCascadeRejectStages> stage_blocks = {0, 5, 5};
  std::array<uint8_t, 8> stage1_coefficients = {0, 1, 2, 3, 4, 5, 6, 7};
  // Sketch queries: the stage-1 plane ranks every model by the sketch distance over the
  // first 8 Zernike moments at 4 bits; the best max(sketch_floor_factor * k,
  // sketch_keep_fraction * n) get the exact sketch distance.
  size_t sketch_floor_factor = 100;
  double sketch_keep_fraction = 0.05;
  // Below this many candidates per thread a stage runs on one thread.
  size_t min_per_thread = 64;
  // False: the portable scalar kernels even where AVX2 exists (tests compare the two).
  bool allow_simd = true;
};

// How many candidates each stage saw and kept, and where the time went (tests, benches).
struct CascadeStats {
  size_t candidates = 0;                            // scored by stage 1
  std::array<size_t, kCascadeRejectStages> kept{};  // survivors after stages 1..3
  // Wall time of stages 1, 2, 3 (each with its cut), the final exact match, and unused.
  std::array<double, 5> ms{};
  // CPU time of the calling thread in the same spans (the stage's CPU time on 1 thread).
  std::array<double, 5> cpu_ms{};
  bool exhaustive = false;  // the search matched every model exactly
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
  // options.exhaustive: the full match on every model (FlatIndex's answer).
  std::vector<SearchHit> SearchModel(const uint8_t* query,
                                     const SearchOptions& options) const override;
  // Distance = min over the query descriptors (at least one).
  std::vector<SearchHit> SearchModels(const std::vector<const uint8_t*>& queries,
                                      const SearchOptions& options) const override;
  // Through the sketch cascade (see CascadeOptions), or exhaustive with
  // options.exhaustive.
  std::vector<SearchHit> SearchSketch(const uint8_t* sketch, int count,
                                      const SearchOptions& options) const override;

  // The same, also reporting the stage counts and times (stats may be null).
  std::vector<SearchHit> SearchModel(const uint8_t* query, const SearchOptions& options,
                                     CascadeStats* stats) const;
  std::vector<SearchHit> SearchModels(const std::vector<const uint8_t*>& queries,
                                      const SearchOptions& options, CascadeStats* stats) const;
  // stats->kept[0]: models that got the exact sketch distance.
  std::vector<SearchHit> SearchSketch(const uint8_t* sketch, int count,
                                      const SearchOptions& options, CascadeStats* stats) const;

  // Whether the plane of every slot equals what Add derives from its descriptor and the
  // id maps agree (for tests after Add/Remove sequences).
  bool PlanesConsistent() const;

  const CascadeOptions& options() const { return options_; }

 private:
  std::vector<SearchHit> Exhaustive(const std::vector<const uint8_t*>& queries,
                                    const SearchOptions& options, CascadeStats* stats) const
      ABSL_SHARED_LOCKS_REQUIRED(mu_);

  CascadeOptions options_;
  mutable absl::Mutex mu_;
  std::vector<uint8_t> plane1_ ABSL_GUARDED_BY(mu_);  // stage 1: kPlaneBytes per slot
  std::vector<uint8_t> full_ ABSL_GUARDED_BY(mu_);    // kDescriptorBytes per slot
  std::vector<std::string> ids_ ABSL_GUARDED_BY(mu_);
  absl::flat_hash_map<std::string, size_t> slots_ ABSL_GUARDED_BY(mu_);
};

// Exposed for tests and benchmarks.
namespace internal {
// Bytes of a model's stage-1 plane: 112 image slots (the 100 images, 12 repeated) x the
// first 8 Zernike moments >> 4, two per byte.
inline constexpr size_t kPlaneBytes = 448;
void PackPlane(const uint8_t* descriptor, uint8_t* out);  // default options
void PackPlane(const uint8_t* descriptor, uint8_t* out, const CascadeOptions& options);
// Whether the AVX2 kernels are used (CPU has AVX2, no environment switch).
bool UseAvx2();
// The stage distances of stages 1-3 (default CascadeOptions) of `model` for `query`, with the AVX2 kernels
// (simd, where the CPU has AVX2) or the scalar ones; both must agree exactly.
std::array<uint32_t, kCascadeRejectStages> StageDistances(const uint8_t* query,
                                                          const uint8_t* model, bool simd);
// The same with the stages of `options`.
std::array<uint32_t, kCascadeRejectStages> StageDistances(const uint8_t* query,
                                                          const uint8_t* model, bool simd,
                                                          const CascadeOptions& options);
// The scalar definition of stage s (0-based), straight from the descriptors: min over
// the stage's query light fields j, model light fields k and rotations r of the sum over
// the stage's views v of the L1 distance of the stage's coefficients.
uint32_t StageDistanceReference(const uint8_t* query, const uint8_t* model, int stage);
// The sketch stage distance (sum over sketches of the min over the 100 images of the
// 4-bit 8-Zernike L1).
uint32_t SketchStageDistance(const uint8_t* sketch, int count, const uint8_t* model, bool simd);
}  // namespace internal

}  // namespace lightbone::index

#endif  // LIGHTBONE_COMMON_INDEX_CASCADE_INDEX_H_
