// CascadeIndex on real LightField descriptors (a spread subset of the furniture-dev
// catalogue plus CGAL sample meshes, extracted here with lightbone_lfd) against
// FlatIndex's exhaustive ranking and an independent scalar recomputation of the cascade's
// last stages.
#include "common/index/cascade_index.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/index/flat_index.h"
#include "common/lfd/cameras.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/match.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/render/renderer.h"
#include "services/shard/handlers.h"
#include "tests/util/test_data.h"

namespace lightbone::index {
namespace {

using lfd::kDescriptorBytes;
using lfd::kImageStride;
using lfd::kViews;

struct Corpus {
  std::vector<std::string> ids;
  std::vector<std::vector<uint8_t>> descriptors;
  std::vector<size_t> family;
};

const std::vector<std::string> kCgal = {"pig.off",   "cow.off",      "camel.off", "elephant.off",
                                        "bull.off",  "hand.off",     "bunny00.off", "dino.off",
                                        "cactus.off", "armadillo.off"};

// Every 6th furniture model (about 66, all classes), the CGAL meshes, and re-extracted
// transformed copies (random rotation, translation, scale, mirror; common/mesh/perturb.h)
// of every other furniture model and two of each CGAL mesh, so that true nearest
// neighbours are other renderings of the same shape, found under other alignments.
// family[i]: index of the descriptor i is a copy of (itself for an original).
bool DescribeMesh(const mesh::TriangleMesh& m, std::vector<uint8_t>* out) {
  auto renderer = render::ThreadRenderer();
  if (!renderer.ok()) return false;
  auto d = lfd::ExtractDescriptor(m, *renderer);
  if (!d.ok()) return false;
  *out = *d;
  return true;
}

void AddWithCopies(Corpus* c, const std::string& id, const std::string& path, int copies,
                   uint64_t seed) {
  auto m = mesh::LoadMeshFile(path);
  if (!m.ok()) return;
  std::vector<uint8_t> d;
  if (!DescribeMesh(*m, &d)) return;
  const size_t original = c->ids.size();
  c->ids.push_back(id);
  c->descriptors.push_back(std::move(d));
  c->family.push_back(original);
  for (int t = 1; t <= copies; ++t) {
    auto moved = mesh::RandomSimilarity(*m, seed * 31 + t);
    if (!moved.ok() || !DescribeMesh(*moved, &d)) continue;
    c->ids.push_back(id + "#" + std::to_string(t));
    c->descriptors.push_back(std::move(d));
    c->family.push_back(original);
  }
}

// The corpus costs ~6 s of CPU to extract and every test case runs in its own process
// (gtest_discover_tests), so it is cached in the temp folder, keyed by the descriptor
// version and the size and time of every source file; a missing or unreadable cache is
// rebuilt (written to a temporary name, then renamed, so parallel tests never read half
// a file).
std::string CorpusKey(const std::vector<std::string>& paths) {
  std::string key = "v" + std::to_string(lfd::kDescriptorVersion);
  for (const auto& p : paths) {
    std::error_code ec;
    const auto size = std::filesystem::file_size(p, ec);
    const auto time = std::filesystem::last_write_time(p, ec).time_since_epoch().count();
    key += "|" + p + ":" + std::to_string(size) + ":" + std::to_string(time);
  }
  return key;
}

bool ReadCorpus(const std::string& file, const std::string& key, Corpus* c) {
  std::ifstream in(file, std::ios::binary);
  std::string stored;
  if (!std::getline(in, stored) || stored != key) return false;
  std::string id;
  size_t family;
  while (std::getline(in, id)) {
    std::vector<uint8_t> d(kDescriptorBytes);
    if (!in.read(reinterpret_cast<char*>(&family), sizeof(family)) ||
        !in.read(reinterpret_cast<char*>(d.data()), kDescriptorBytes)) {
      return false;
    }
    c->ids.push_back(id);
    c->family.push_back(family);
    c->descriptors.push_back(std::move(d));
  }
  return !c->ids.empty();
}

void WriteCorpus(const std::string& file, const std::string& key, const Corpus& c) {
  const std::string tmp = file + "." + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary);
    out << key << "\n";
    for (size_t i = 0; i < c.ids.size(); ++i) {
      out << c.ids[i] << "\n";
      out.write(reinterpret_cast<const char*>(&c.family[i]), sizeof(size_t));
      out.write(reinterpret_cast<const char*>(c.descriptors[i].data()), kDescriptorBytes);
    }
  }
  std::error_code ec;
  std::filesystem::rename(tmp, file, ec);
}

const Corpus& RealCorpus() {
  static const Corpus corpus = [] {
    std::vector<std::string> paths = {testing::FurnitureLabels()};
    for (const auto& name : kCgal) paths.push_back(testing::CgalMesh(name));
    const std::string key = CorpusKey(paths);
    const std::string file =
        (std::filesystem::temp_directory_path() / "lightbone_cascade_test_corpus.bin").string();
    Corpus cached;
    if (ReadCorpus(file, key, &cached)) return cached;
    Corpus c;
    std::ifstream tsv(testing::FurnitureLabels());
    std::string line;
    std::getline(tsv, line);  // header
    int row = 0;
    while (std::getline(tsv, line)) {
      if (row++ % 6 != 0) continue;
      std::stringstream ss(line);
      std::string catalog, id, name, cls, model;
      std::getline(ss, catalog, '\t');
      std::getline(ss, id, '\t');
      std::getline(ss, name, '\t');
      std::getline(ss, cls, '\t');
      std::getline(ss, model, '\t');
      AddWithCopies(&c, id, testing::FurnitureRoot() + "/" + model, (row / 6) % 2, row);
    }
    for (size_t i = 0; i < kCgal.size(); ++i) {
      AddWithCopies(&c, "cgal#" + kCgal[i], testing::CgalMesh(kCgal[i]), 2, 1000 + i);
    }
    WriteCorpus(file, key, c);
    return c;
  }();
  return corpus;
}

// A cascade scaled down to this ~140-model corpus: with the defaults (floors of 100, 30
// and 12 times k) a shard this small is never cut, so these floors keep the stages'
// ratio of survivors to k of a 10k-model shard: stage 1 keeps 8k, stage 2 4k, stage 3
// 2k of the candidates.
CascadeOptions SmallShardOptions() {
  CascadeOptions o;
  o.min_survivors_factor = 2;
  o.stage_floor_factor = {8, 4, 2};
  o.keep_fraction = {0, 0, 0};
  o.sketch_floor_factor = 4;
  o.sketch_keep_fraction = 0;
  o.min_per_thread = 4;
  return o;
}

// A 2,000-model catalogue: the real corpus, then copies of random real descriptors with
// their light fields reordered, each light field's views turned by one of the 60
// dodecahedron rotations (neither changes any LightField distance, but every byte moves)
// and every coefficient shifted by up to +-24 (about the distance of a re-extracted
// transformed copy). With k = 10 the default cascade cuts it at every stage (floors of
// 1,000, 300 and 120).
const Corpus& LargeCorpus() {
  static const Corpus corpus = [] {
    Corpus c = RealCorpus();
    std::mt19937 rng(12345);
    const auto& perms = lfd::RotationPermutations();
    const size_t real = c.ids.size();
    while (c.ids.size() < 2000) {
      const size_t parent = rng() % real;
      std::vector<int> order(lfd::kLightFields);
      for (int k = 0; k < lfd::kLightFields; ++k) order[k] = k;
      std::shuffle(order.begin(), order.end(), rng);
      std::vector<uint8_t> d(kDescriptorBytes, 0);
      for (int k = 0; k < lfd::kLightFields; ++k) {
        const auto& p = perms[rng() % lfd::kRotations];
        for (int w = 0; w < kViews; ++w) {
          const uint8_t* src = c.descriptors[parent].data() + (order[k] * kViews + p[w]) * kImageStride;
          uint8_t* dst = d.data() + (k * kViews + w) * kImageStride;
          for (int co = 0; co < lfd::kCoefficients; ++co) {
            dst[co] = static_cast<uint8_t>(std::clamp(int{src[co]} + static_cast<int>(rng() % 49) - 24, 0, 255));
          }
        }
      }
      c.ids.push_back("synthetic#" + std::to_string(c.ids.size()));
      c.descriptors.push_back(std::move(d));
      c.family.push_back(parent);
    }
    return c;
  }();
  return corpus;
}

class CascadeRealTest : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!testing::HaveSharedDir()) GTEST_SKIP() << "no shared folder with furniture-dev.tsv";
    ASSERT_TRUE(testing::Exists(testing::FurnitureRoot())) << testing::MissingDataHint(testing::FurnitureRoot());
    const Corpus& c = RealCorpus();
    ASSERT_GE(c.ids.size(), 120u);
  }
  static void Fill(ShardIndex* index) {
    const Corpus& c = RealCorpus();
    for (size_t i = 0; i < c.ids.size(); ++i) index->Add(c.ids[i], c.descriptors[i].data());
  }
};

TEST(CascadeViewsTest, SubsetsAreDistinctViewsNested) {
  const auto& v1 = Stage1Views();
  const auto& v2 = Stage2Views();
  for (int i = 0; i < 3; ++i) EXPECT_EQ(v1[i], v2[i]);
  std::vector<int> all(v2.begin(), v2.end());
  std::sort(all.begin(), all.end());
  EXPECT_EQ(std::unique(all.begin(), all.end()), all.end());
  for (int v : all) {
    EXPECT_GE(v, 0);
    EXPECT_LT(v, kViews);
  }
}

TEST_F(CascadeRealTest, SelfQueryReturnsItselfFirstWithZero) {
  CascadeIndex index;
  Fill(&index);
  const Corpus& c = RealCorpus();
  SearchOptions options;
  options.k = 10;
  for (size_t i = 0; i < c.ids.size(); ++i) {
    const auto hits = index.SearchModel(c.descriptors[i].data(), options);
    ASSERT_FALSE(hits.empty());
    EXPECT_EQ(hits[0].distance, 0u) << c.ids[i];
    // Another model with an identical descriptor may tie at 0 and sort first by id.
    bool found = false;
    for (const auto& h : hits) found |= h.id == c.ids[i] && h.distance == 0;
    EXPECT_TRUE(found) << c.ids[i];
  }
}

TEST_F(CascadeRealTest, ResultsIdenticalAcrossThreadCounts) {
  CascadeIndex index(SmallShardOptions());  // 4 per thread: 2 and 3 threads really split
  Fill(&index);
  const Corpus& c = RealCorpus();
  for (size_t qi = 0; qi < c.ids.size(); qi += 9) {
    SearchOptions options;
    options.k = 5;
    options.exclude_ids = {c.ids[qi]};
    options.threads = 1;
    CascadeStats s1;
    const auto one = index.SearchModel(c.descriptors[qi].data(), options, &s1);
    for (int threads : {2, 3}) {
      options.threads = threads;
      CascadeStats st;
      const auto many = index.SearchModel(c.descriptors[qi].data(), options, &st);
      ASSERT_EQ(one.size(), many.size());
      for (size_t i = 0; i < one.size(); ++i) {
        EXPECT_EQ(one[i].id, many[i].id);
        EXPECT_EQ(one[i].distance, many[i].distance);
      }
      EXPECT_EQ(s1.kept, st.kept);
    }
    for (const auto& h : one) EXPECT_NE(h.id, c.ids[qi]);
  }
}

TEST_F(CascadeRealTest, RemoveAndAddKeepPlanesConsistent) {
  CascadeIndex index;
  Fill(&index);
  const Corpus& c = RealCorpus();
  std::mt19937 rng(7);
  std::vector<bool> present(c.ids.size(), true);
  for (int step = 0; step < 300; ++step) {
    const size_t i = rng() % c.ids.size();
    const size_t other = rng() % c.ids.size();
    switch (rng() % 3) {
      case 0:
        EXPECT_EQ(index.Remove(c.ids[i]), present[i]);
        present[i] = false;
        break;
      case 1:
        index.Add(c.ids[i], c.descriptors[i].data());
        present[i] = true;
        break;
      default:  // replace i's descriptor with another's, then back
        if (present[i]) {
          index.Add(c.ids[i], c.descriptors[other].data());
          index.Add(c.ids[i], c.descriptors[i].data());
        }
    }
  }
  ASSERT_TRUE(index.PlanesConsistent());
  // Same content built fresh (other slot order) answers identically.
  CascadeIndex fresh;
  size_t count = 0;
  for (size_t i = 0; i < c.ids.size(); ++i) {
    if (present[i]) {
      fresh.Add(c.ids[i], c.descriptors[i].data());
      ++count;
    }
  }
  ASSERT_EQ(index.size(), count);
  SearchOptions options;
  options.k = 8;
  for (size_t qi = 0; qi < c.ids.size(); qi += 11) {
    const auto a = index.SearchModel(c.descriptors[qi].data(), options);
    const auto b = fresh.SearchModel(c.descriptors[qi].data(), options);
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) {
      EXPECT_EQ(a[i].id, b[i].id);
      EXPECT_EQ(a[i].distance, b[i].distance);
    }
  }
  for (size_t i = 0; i < c.ids.size(); ++i) index.Remove(c.ids[i]);
  EXPECT_EQ(index.size(), 0u);
  EXPECT_TRUE(index.PlanesConsistent());
  EXPECT_TRUE(index.SearchModel(c.descriptors[0].data(), options).empty());
}

// Brute force: every model of the corpus but `exclude` scored by score(descriptor),
// sorted by HitBefore, cut at k.
template <typename Score>
std::vector<SearchHit> BruteForce(const Corpus& c, size_t k, const std::string& exclude,
                                  Score score) {
  std::vector<SearchHit> all;
  for (size_t i = 0; i < c.ids.size(); ++i) {
    if (c.ids[i] != exclude) all.push_back({c.ids[i], score(c.descriptors[i].data())});
  }
  std::sort(all.begin(), all.end(), HitBefore);
  if (all.size() > k) all.resize(k);
  return all;
}

void ExpectSameHits(const std::vector<SearchHit>& want, const std::vector<SearchHit>& got,
                    const std::string& what) {
  ASSERT_EQ(want.size(), got.size()) << what;
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(want[i].id, got[i].id) << what << " rank " << i;
    EXPECT_EQ(want[i].distance, got[i].distance) << what << " rank " << i;
  }
}

size_t IndexOf(const Corpus& c, const std::string& id) {
  return std::find(c.ids.begin(), c.ids.end(), id) - c.ids.begin();
}

TEST_F(CascadeRealTest, StageKernelsAvx2EqualScalarAndTheDefinition) {
  const Corpus& c = RealCorpus();
  if (!internal::UseAvx2()) std::printf("no AVX2 here: both paths are the scalar one\n");
  for (size_t a = 0; a < c.ids.size(); a += 9) {
    const size_t b = (a * 7 + 3) % c.ids.size();
    const uint8_t* qa = c.descriptors[a].data();
    const uint8_t* mb = c.descriptors[b].data();
    const auto simd = internal::StageDistances(qa, mb, true);
    const auto scalar = internal::StageDistances(qa, mb, false);
    EXPECT_EQ(simd, scalar) << c.ids[a] << " vs " << c.ids[b];
    for (int s = 0; s < kCascadeRejectStages; ++s) {
      EXPECT_EQ(scalar[s], internal::StageDistanceReference(qa, mb, s)) << "stage " << s + 1;
    }
    // A model is at stage distance 0 from itself.
    EXPECT_EQ(internal::StageDistances(qa, qa, true), (std::array<uint32_t, 3>{0, 0, 0}));
    // Sketch stage: 1 and 3 records of model b's own silhouettes against model a.
    for (int count : {1, 3}) {
      std::vector<uint8_t> sketch(count * kImageStride);
      for (int i = 0; i < count; ++i) {
        std::memcpy(sketch.data() + i * kImageStride, mb + ((i * 37 + 5) % lfd::kImages) * kImageStride,
                    kImageStride);
      }
      uint32_t want = 0;
      for (int i = 0; i < count; ++i) {
        uint32_t best = UINT32_MAX;
        for (int img = 0; img < lfd::kImages; ++img) {
          uint32_t sum = 0;
          for (int co = 0; co < 8; ++co) {
            sum += std::abs((sketch[i * kImageStride + co] >> 4) - (qa[img * kImageStride + co] >> 4));
          }
          best = std::min(best, sum);
        }
        want += best;
      }
      EXPECT_EQ(internal::SketchStageDistance(sketch.data(), count, qa, true), want);
      EXPECT_EQ(internal::SketchStageDistance(sketch.data(), count, qa, false), want);
      EXPECT_EQ(internal::SketchStageDistance(sketch.data(), count, mb, true), 0u);
    }
  }
}

// The whole search with the scalar kernels forced (CascadeOptions::allow_simd = false)
// answers exactly as with AVX2, stage counts included.
TEST_F(CascadeRealTest, ForcedScalarSearchEqualsSimdSearch) {
  CascadeIndex simd(SmallShardOptions());
  CascadeOptions so = SmallShardOptions();
  so.allow_simd = false;
  CascadeIndex scalar(so);
  Fill(&simd);
  Fill(&scalar);
  const Corpus& c = RealCorpus();
  for (size_t qi = 0; qi < c.ids.size(); qi += 13) {
    SearchOptions options;
    options.k = 10;
    options.threads = 1;
    options.exclude_ids = {c.ids[qi]};
    CascadeStats s1, s2;
    const auto a = simd.SearchModel(c.descriptors[qi].data(), options, &s1);
    const auto b = scalar.SearchModel(c.descriptors[qi].data(), options, &s2);
    ExpectSameHits(a, b, c.ids[qi]);
    EXPECT_EQ(s1.kept, s2.kept);
    EXPECT_LT(s1.kept[2], s1.candidates);  // the stages did cut
    const auto sa = simd.SearchSketch(c.descriptors[qi].data(), 2, options, &s1);
    const auto sb = scalar.SearchSketch(c.descriptors[qi].data(), 2, options, &s2);
    ExpectSameHits(sa, sb, c.ids[qi] + " sketch");
    EXPECT_EQ(s1.kept[0], s2.kept[0]);
  }
}

// Recall@10 of the cascade against exhaustive matching. With the default options a shard
// of the real corpus alone (~130 models) is never cut: the answer is the exhaustive one.
// On the 2,000-model catalogue every stage cuts, and each real model queried against the
// (every second one) must still find at least 99% of its exhaustive top 10 (a hit tying the 10th
// distance counts), every reported distance being the exact one.
TEST_F(CascadeRealTest, TopTenEqualsExhaustiveOnRealDescriptors) {
  const Corpus& c = RealCorpus();
  {
    CascadeIndex defaults;
    FlatIndex flat;
    Fill(&defaults);
    Fill(&flat);
    for (size_t qi = 0; qi < c.ids.size(); qi += 3) {
      SearchOptions options;
      options.k = 10;
      options.exclude_ids = {c.ids[qi]};
      ExpectSameHits(flat.SearchModel(c.descriptors[qi].data(), options),
                     defaults.SearchModel(c.descriptors[qi].data(), options), c.ids[qi]);
    }
  }
  const Corpus& large = LargeCorpus();
  CascadeIndex cascade;
  for (size_t i = 0; i < large.ids.size(); ++i) cascade.Add(large.ids[i], large.descriptors[i].data());
  constexpr size_t kK = 10;
  size_t found = 0, wanted = 0, dropped = 0;
  std::array<double, kCascadeRejectStages> kept_frac{};
  size_t queries = 0;
  for (size_t qi = 0; qi < c.ids.size(); qi += 2, ++queries) {
    SearchOptions options;
    options.k = kK;
    options.exclude_ids = {c.ids[qi]};
    const uint8_t* q = c.descriptors[qi].data();
    CascadeStats stats;
    const auto got = cascade.SearchModel(q, options, &stats);
    options.exhaustive = true;
    const auto want = cascade.SearchModel(q, options);
    ASSERT_EQ(got.size(), kK);
    ASSERT_EQ(want.size(), kK);
    ASSERT_EQ(stats.candidates, large.ids.size() - 1);
    EXPECT_LT(stats.kept[2], stats.kept[1]);
    EXPECT_LT(stats.kept[1], stats.kept[0]);
    EXPECT_LT(stats.kept[0], stats.candidates);
    size_t prev = stats.candidates;
    for (int s = 0; s < kCascadeRejectStages; ++s) {
      EXPECT_GE(stats.kept[s], std::min(prev, CascadeOptions().stage_floor_factor[s] * kK));
      kept_frac[s] += static_cast<double>(stats.kept[s]) / prev;
      prev = stats.kept[s];
    }
    size_t here = 0;
    for (const auto& h : got) {
      const size_t mi = IndexOf(large, h.id);
      ASSERT_LT(mi, large.ids.size());
      EXPECT_EQ(h.distance, lfd::ModelDistance(q, large.descriptors[mi].data())) << h.id;
      here += h.distance <= want.back().distance;  // ties of the 10th count
    }
    found += std::min(here, kK);
    wanted += kK;
    dropped += here < kK;
  }
  const double recall = static_cast<double>(found) / wanted;
  std::printf("models %zu, %zu queries: recall@10 %.4f, queries with a drop %zu; kept fraction "
              "per stage:", large.ids.size(), queries, recall, dropped);
  for (int s = 0; s < kCascadeRejectStages; ++s) {
    kept_frac[s] /= queries;
    std::printf(" %.3f", kept_frac[s]);
    RecordProperty("kept_stage" + std::to_string(s + 1), std::to_string(kept_frac[s]));
  }
  std::printf("\n");
  RecordProperty("recall_at_10", std::to_string(recall));
  EXPECT_GE(recall, 0.99);
}

TEST_F(CascadeRealTest, ExhaustiveOptionMatchesEveryModelFully) {
  CascadeIndex small(SmallShardOptions());
  FlatIndex flat;
  Fill(&small);
  Fill(&flat);
  const Corpus& c = RealCorpus();
  for (size_t qi = 0; qi < c.ids.size(); qi += 5) {
    SearchOptions options;
    options.k = 12;  // the scaled-down stages cut at this k (stage 3 keeps 24)
    options.exclude_ids = {c.ids[qi]};
    CascadeStats cut;
    small.SearchModel(c.descriptors[qi].data(), options, &cut);
    EXPECT_FALSE(cut.exhaustive);
    options.exhaustive = true;
    CascadeStats full;
    const auto got = small.SearchModel(c.descriptors[qi].data(), options, &full);
    EXPECT_TRUE(full.exhaustive);
    EXPECT_EQ(full.kept[2], full.candidates);
    ExpectSameHits(flat.SearchModel(c.descriptors[qi].data(), options), got, c.ids[qi]);
    // Sketches too: exhaustive equals FlatIndex.
    std::vector<uint8_t> sketch(c.descriptors[qi].begin(), c.descriptors[qi].begin() + 2 * kImageStride);
    ExpectSameHits(flat.SearchSketch(sketch.data(), 2, options),
                   small.SearchSketch(sketch.data(), 2, options), c.ids[qi] + " sketch");
  }
}

// Query-side extra orientations: a model's distance is the minimum over all the query
// descriptors, in FlatIndex, in the cascade (its hits carry that minimum) and in its
// exhaustive mode.
TEST_F(CascadeRealTest, ExtraQueryDescriptorsTakeTheMinimum) {
  CascadeIndex defaults;
  CascadeIndex small(SmallShardOptions());
  FlatIndex flat;
  Fill(&defaults);
  Fill(&small);
  Fill(&flat);
  const Corpus& c = RealCorpus();
  for (size_t qi = 0; qi < c.ids.size(); qi += 11) {
    // Two unrelated shapes as one query: each one's neighbours must show up.
    const size_t other = (qi * 17 + 40) % c.ids.size();
    const std::vector<const uint8_t*> queries = {c.descriptors[qi].data(),
                                                 c.descriptors[other].data()};
    SearchOptions options;
    options.k = 12;
    options.exclude_ids = {c.ids[qi]};
    const auto want = BruteForce(c, options.k, c.ids[qi], [&](const uint8_t* m) {
      return std::min(lfd::ModelDistance(queries[0], m), lfd::ModelDistance(queries[1], m));
    });
    ExpectSameHits(want, flat.SearchModels(queries, options), "flat");
    ExpectSameHits(want, defaults.SearchModels(queries, options), "cascade");
    const auto cut = small.SearchModels(queries, options);
    ASSERT_EQ(cut.size(), options.k);
    for (const auto& h : cut) {
      const uint8_t* m = c.descriptors[IndexOf(c, h.id)].data();
      EXPECT_EQ(h.distance, std::min(lfd::ModelDistance(queries[0], m), lfd::ModelDistance(queries[1], m)));
    }
    // `other` itself is among the candidates at distance 0 through the second query.
    EXPECT_EQ(cut[0].distance, 0u);
    options.exhaustive = true;
    ExpectSameHits(want, small.SearchModels(queries, options), "exhaustive");
    // One query: the same as SearchModel; none: nothing.
    options.exhaustive = false;
    ExpectSameHits(small.SearchModel(queries[0], options), small.SearchModels({queries[0]}, options),
                   "single");
    EXPECT_TRUE(small.SearchModels({}, options).empty());
  }
}

// Sketches through the cascade: with the defaults a shard of the real corpus alone is
// exact (FlatIndex's answer); on the 2,000-model catalogue the stage-1 plane cuts (700 of
// 2,000 get the exact sketch distance for k = 7) and at least 99% of the exhaustive top 7
// are still found, with exact distances.
TEST_F(CascadeRealTest, SketchSearchThroughTheCascade) {
  CascadeIndex defaults;
  FlatIndex flat;
  Fill(&defaults);
  Fill(&flat);
  const Corpus& c = RealCorpus();
  const Corpus& large = LargeCorpus();
  CascadeIndex cascade;
  for (size_t i = 0; i < large.ids.size(); ++i) cascade.Add(large.ids[i], large.descriptors[i].data());
  size_t found = 0, wanted = 0;
  for (size_t qi = 0; qi < c.ids.size(); qi += 2) {
    // Two silhouettes of the model (other light fields and views) as a drawing.
    const uint8_t* d = c.descriptors[qi].data();
    std::vector<uint8_t> sketch(2 * kImageStride);
    std::memcpy(sketch.data(), d + 13 * kImageStride, kImageStride);
    std::memcpy(sketch.data() + kImageStride, d + 58 * kImageStride, kImageStride);
    SearchOptions options;
    options.k = 7;
    ExpectSameHits(flat.SearchSketch(sketch.data(), 2, options),
                   defaults.SearchSketch(sketch.data(), 2, options), "defaults");
    CascadeStats stats;
    const auto got = cascade.SearchSketch(sketch.data(), 2, options, &stats);
    options.exhaustive = true;
    const auto want = cascade.SearchSketch(sketch.data(), 2, options);
    ASSERT_EQ(got.size(), want.size());
    EXPECT_LT(stats.kept[0], stats.candidates);
    EXPECT_EQ(got[0].distance, 0u);
    size_t here = 0;
    for (const auto& h : got) {
      EXPECT_EQ(h.distance,
                lfd::SketchDistance(sketch.data(), 2, large.descriptors[IndexOf(large, h.id)].data()));
      here += h.distance <= want.back().distance;
    }
    found += std::min(here, want.size());
    wanted += want.size();
  }
  const double recall = static_cast<double>(found) / wanted;
  std::printf("sketch recall@7 on %zu models: %.4f\n", large.ids.size(), recall);
  EXPECT_GE(recall, 0.99);
  SearchOptions options;
  EXPECT_TRUE(cascade.SearchSketch(c.descriptors[0].data(), 0, options).empty());
}

TEST(CascadeIndexTest, SmallIndexIsExactAndHonoursK) {
  // Fewer candidates than the floors: no rejection; k larger than the index is clamped.
  std::mt19937 rng(3);
  CascadeIndex index;
  std::vector<std::vector<uint8_t>> ds;
  for (int i = 0; i < 12; ++i) {
    std::vector<uint8_t> d(kDescriptorBytes, 0);
    for (int rec = 0; rec < lfd::kImages; ++rec)
      for (int c = 0; c < lfd::kCoefficients; ++c) d[rec * kImageStride + c] = rng() & 0xff;
    index.Add("m" + std::to_string(i), d.data());
    ds.push_back(d);
  }
  SearchOptions options;
  options.k = 50;
  CascadeStats stats;
  const auto hits = index.SearchModel(ds[4].data(), options, &stats);
  ASSERT_EQ(hits.size(), 12u);
  EXPECT_EQ(hits[0].id, "m4");
  EXPECT_EQ(hits[0].distance, 0u);
  for (int s = 0; s < kCascadeRejectStages; ++s) EXPECT_EQ(stats.kept[s], 12u);
  EXPECT_TRUE(stats.exhaustive);  // the stages would cost more than they save
  for (size_t i = 1; i < hits.size(); ++i) EXPECT_FALSE(HitBefore(hits[i], hits[i - 1]));
  for (const auto& h : hits) {
    EXPECT_EQ(h.distance, lfd::ModelDistance(ds[4].data(), ds[std::stoi(h.id.substr(1))].data()));
  }
  options.k = 0;
  EXPECT_TRUE(index.SearchModel(ds[4].data(), options).empty());
  // Memory: the descriptor, the 448-byte plane and the ids, under 6 KB a model.
  EXPECT_GE(index.MemoryBytes(), 12 * (kDescriptorBytes + internal::kPlaneBytes));
}

// lightbone-shard --index=cascade: the shard builds a CascadeIndex, rebuilds it from the
// store on reopen, and answers searches through the handlers with it.
TEST_F(CascadeRealTest, ShardWithCascadeIndexSearchesAndRebuilds) {
  EXPECT_EQ(*shard::ParseIndexKind("flat"), shard::IndexKind::kFlat);
  EXPECT_EQ(*shard::ParseIndexKind("cascade"), shard::IndexKind::kCascade);
  EXPECT_FALSE(shard::ParseIndexKind("Cascade").ok());
  const Corpus& c = RealCorpus();
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("lightbone_cascade_shard_" + std::to_string(::getpid()))).string();
  std::filesystem::remove_all(dir);
  const size_t n = 30;
  for (int round = 0; round < 2; ++round) {
    auto state = shard::OpenShard(dir, shard::IndexKind::kCascade);
    ASSERT_TRUE(state.ok()) << state.status();
    ASSERT_NE(dynamic_cast<CascadeIndex*>((*state)->index.get()), nullptr);
    if (round == 0) {
      for (size_t i = 0; i < n; ++i) {
        v1::PutRequest put;
        put.mutable_meta()->set_id(c.ids[i]);
        put.mutable_meta()->set_name(c.ids[i]);
        put.mutable_meta()->set_filename("m.off");
        put.set_original("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n");
        put.mutable_lfd()->set_data(c.descriptors[i].data(), kDescriptorBytes);
        put.mutable_lfd()->set_version(lfd::kDescriptorVersion);
        v1::PutResponse response;
        ASSERT_TRUE(shard::HandlePut(state->get(), put, &response).ok());
      }
    }
    EXPECT_EQ((*state)->index->size(), n);
    v1::ShardSearchRequest search;
    search.mutable_lfd()->set_data(c.descriptors[5].data(), kDescriptorBytes);
    search.mutable_lfd()->set_version(lfd::kDescriptorVersion);
    search.set_k(3);
    v1::ShardSearchResponse response;
    const absl::Status st = shard::HandleSearch(state->get(), search, &response);
    ASSERT_TRUE(st.ok()) << st;
    ASSERT_EQ(response.hits_size(), 3);
    EXPECT_EQ(response.hits(0).distance(), 0u);

    // extra_lfd: model 9's descriptor as a second orientation of the query: both 5 and 9
    // come first at distance 0, and every distance is the minimum over the two.
    *search.add_extra_lfd() = search.lfd();
    search.mutable_extra_lfd(0)->set_data(c.descriptors[9].data(), kDescriptorBytes);
    search.set_k(n);
    response.Clear();
    ASSERT_TRUE(shard::HandleSearch(state->get(), search, &response).ok());
    ASSERT_EQ(response.hits_size(), static_cast<int>(n));
    std::vector<std::string> first = {response.hits(0).id(), response.hits(1).id()};
    std::sort(first.begin(), first.end());
    std::vector<std::string> expect_first = {c.ids[5], c.ids[9]};
    std::sort(expect_first.begin(), expect_first.end());
    EXPECT_EQ(first, expect_first);
    for (const auto& hit : response.hits()) {
      const uint8_t* m = c.descriptors[IndexOf(c, hit.id())].data();
      EXPECT_EQ(hit.distance(), std::min(lfd::ModelDistance(c.descriptors[5].data(), m),
                                         lfd::ModelDistance(c.descriptors[9].data(), m)));
    }
    // exhaustive: the full match on every model, the same answer here.
    search.set_exhaustive(true);
    v1::ShardSearchResponse full;
    ASSERT_TRUE(shard::HandleSearch(state->get(), search, &full).ok());
    ASSERT_EQ(full.hits_size(), response.hits_size());
    for (int i = 0; i < full.hits_size(); ++i) {
      EXPECT_EQ(full.hits(i).id(), response.hits(i).id());
      EXPECT_EQ(full.hits(i).distance(), response.hits(i).distance());
    }
    // A malformed extra descriptor, or extras with a sketch, are refused.
    search.mutable_extra_lfd(0)->set_data("short");
    full.Clear();
    absl::Status bad = shard::HandleSearch(state->get(), search, &full);
    EXPECT_EQ(bad.code(), absl::StatusCode::kInvalidArgument);
    EXPECT_NE(bad.message().find("extra_lfd 0"), std::string::npos) << bad;
    search.mutable_extra_lfd(0)->set_data(c.descriptors[9].data(), kDescriptorBytes);
    search.mutable_sketch()->set_data(c.descriptors[9].data(), kImageStride);
    search.mutable_sketch()->set_image_count(1);
    search.mutable_sketch()->set_version(lfd::kDescriptorVersion);
    EXPECT_EQ(shard::HandleSearch(state->get(), search, &full).code(),
              absl::StatusCode::kInvalidArgument);
  }
  {
    // The default index of a shard is the cascade.
    auto state = shard::OpenShard(dir);
    ASSERT_TRUE(state.ok()) << state.status();
    EXPECT_NE(dynamic_cast<CascadeIndex*>((*state)->index.get()), nullptr);
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lightbone::index
