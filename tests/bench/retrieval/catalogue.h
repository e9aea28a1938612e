// File: catalogue.h
//
// Benchmark catalogues of any size grown from real LightField descriptors.
//
// 1. The real set (RealSet): every model of the labelled furniture catalogue
//    (furniture-dev.tsv) and every CGAL sample mesh (data/cgal/meshes/*.off) that loads,
//    described with lfd::ExtractDescriptor, plus `variants` transformed copies of each,
//    re-rendered and described again (common/mesh/perturb.h): copy t uses
//    t % 4 == 1: a random similarity (rotation, translation, scale, mirror);
//    t % 4 == 2: +-1% per-axis vertex noise, then a similarity;
//    t % 4 == 3: 20% of the faces deleted, then a similarity;
//    t % 4 == 0: a similarity (another seed).
//    The copies of one mesh form a "family". The set is cached in a file (it costs a few
//    minutes of CPU) and is the same on every run with the same data and variant count.
// 2. The catalogue of N models (Catalogue): model i < |real| is real descriptor i; model
//    i >= |real| is synthetic, a pure function of (seed, i): a parent drawn uniformly
//    from the real set; its 10 light fields put in a random order; each light field's 10
//    views permuted by one of the 60 rotations of the dodecahedron (drawn per light
//    field); and every Zernike and Fourier byte moved by an independent offset uniform in
//    [-a, +a] (clamped to 0..255; the padding stays 0), with the model's amplitude a drawn
//    log-uniformly in [noise / 2, 2 * noise]. The reordering and the
//    view permutation leave every LightField distance unchanged (the match minimizes
//    over light-field pairs and the 60 rotations) but make the bytes differ from the
//    parent's everywhere, so no layout shortcut (or the cascade's choice of views) sees a
//    copy; the noise puts the copy at a distance from its parent like that of a real
//    transformed re-extraction. DistanceStats prints the evidence.
// Ids are "m" + 7 digits (the index), short enough for std::string's inline buffer.
#ifndef LIGHTBONE_TESTS_BENCH_RETRIEVAL_CATALOGUE_H_
#define LIGHTBONE_TESTS_BENCH_RETRIEVAL_CATALOGUE_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/lfd/layout.h"
#include "nlohmann/json.hpp"

namespace lightbone::bench {

struct RealSet {
  std::vector<std::string> names;  // "furniture:Scopia/...obj#t" / "cgal:pig.off#t"
  std::vector<uint32_t> family;    // which mesh a descriptor comes from
  std::vector<uint8_t> variant;    // 0 = the mesh as stored, t >= 1 = transformed copy t
  std::vector<uint8_t> bytes;      // size() * kDescriptorBytes
  size_t size() const { return names.size(); }
  const uint8_t* at(size_t i) const { return bytes.data() + i * lfd::kDescriptorBytes; }
  double extract_cpu_s = 0;  // when extracted in this run (0 when read from the cache)
  std::string source;        // cache file path
};

struct RealOptions {
  std::string data_dir;      // the repository's data/ (furniture/, cgal/meshes/)
  std::string tsv;           // furniture-dev.tsv
  std::string cache_dir;     // where the cache file lives (created)
  int variants = 8;          // transformed copies per mesh
  int threads = 2;           // extraction threads
};

// Reads the cache file for these options, or extracts and writes it. Progress on stderr.
absl::StatusOr<RealSet> LoadOrExtractRealSet(const RealOptions& options);

class Catalogue {
 public:
  Catalogue(const RealSet* real, size_t models, uint64_t seed, int noise)
      : real_(real), models_(models), seed_(seed), noise_(noise) {}
  size_t size() const { return models_; }
  // Writes model i's kDescriptorBytes bytes into out; returns its real parent (itself
  // for a real model).
  size_t Fill(size_t i, uint8_t* out) const;
  // Model i's real parent (itself for a real model), without generating it.
  size_t Parent(size_t i) const;
  static std::string Id(size_t i);
  bool IsReal(size_t i) const { return i < real_->size(); }
  const RealSet& real() const { return *real_; }
  uint64_t seed() const { return seed_; }
  int noise() const { return noise_; }

 private:
  const RealSet* real_;
  size_t models_;
  uint64_t seed_;
  int noise_;
};

// Distance distributions of the real set against a synthetic set of the same size
// (models |real| .. 2|real|-1 of an unbounded catalogue with the same seed and noise),
// for `queries` real originals spread over the set: nearest, 10th nearest and median
// distance of each query to each set (itself excluded), and the distances of real
// variants to their original against those of synthetic models to their parent. JSON.
nlohmann::json DistanceStats(const Catalogue& catalogue, size_t queries, int threads);

// Percentiles of a sample (nearest rank), as {"n","mean","p10","p50","p90","p99","max"}.
nlohmann::json Summary(std::vector<double> values);

}  // namespace lightbone::bench

#endif  // LIGHTBONE_TESTS_BENCH_RETRIEVAL_CATALOGUE_H_
