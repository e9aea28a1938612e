// CascadeIndex on real LightField descriptors (a spread subset of the furniture-dev
// catalogue plus CGAL sample meshes, extracted here with lightbone_lfd) against
// FlatIndex's exhaustive ranking and an independent scalar recomputation of the cascade's
// last stages.
#include "common/index/cascade_index.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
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
};

const std::vector<std::string> kCgal = {"pig.off",   "cow.off",      "camel.off", "elephant.off",
                                        "bull.off",  "hand.off",     "bunny00.off", "dino.off",
                                        "cactus.off", "armadillo.off"};

bool Describe(const std::string& path, std::vector<uint8_t>* out) {
  auto mesh = mesh::LoadMeshFile(path);
  if (!mesh.ok()) return false;
  auto renderer = render::ThreadRenderer();
  if (!renderer.ok()) return false;
  auto d = lfd::ExtractDescriptor(*mesh, *renderer);
  if (!d.ok()) return false;
  *out = *d;
  return true;
}

// Every 6th furniture model (about 66, all classes) and the CGAL meshes, extracted once.
const Corpus& RealCorpus() {
  static const Corpus corpus = [] {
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
      std::vector<uint8_t> d;
      if (Describe(testing::FurnitureRoot() + "/" + model, &d)) {
        c.ids.push_back(id);
        c.descriptors.push_back(std::move(d));
      }
    }
    for (const auto& name : kCgal) {
      std::vector<uint8_t> d;
      if (Describe(testing::CgalMesh(name), &d)) {
        c.ids.push_back("cgal#" + name);
        c.descriptors.push_back(std::move(d));
      }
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
    ASSERT_GE(c.ids.size(), 60u);
  }
  static void Fill(ShardIndex* index) {
    const Corpus& c = RealCorpus();
    for (size_t i = 0; i < c.ids.size(); ++i) index->Add(c.ids[i], c.descriptors[i].data());
  }
};

// Independent scalar recomputation: the 4-bit Zernike distance of alignment (j, k, r).
uint32_t Stage4Sum(const uint8_t* q, const uint8_t* m, int j, int k, int r) {
  const auto& perms = lfd::RotationPermutations();
  uint32_t sum = 0;
  for (int v = 0; v < kViews; ++v) {
    const uint8_t* a = q + (j * kViews + v) * kImageStride;
    const uint8_t* b = m + (k * kViews + perms[r][v]) * kImageStride;
    for (int c = 0; c < lfd::kZernike; ++c) sum += std::abs((a[c] >> 4) - (b[c] >> 4));
  }
  return sum;
}

uint32_t FullSum(const uint8_t* q, const uint8_t* m, int j, int k, int r) {
  const auto& perms = lfd::RotationPermutations();
  uint32_t sum = 0;
  for (int v = 0; v < kViews; ++v) {
    sum += lfd::internal::ImageDistanceScalar(q + (j * kViews + v) * kImageStride,
                                              m + (k * kViews + perms[r][v]) * kImageStride);
  }
  return sum;
}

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

TEST_F(CascadeRealTest, FinalDistanceIsModelDistanceOverTheSixteenKeptAlignments) {
  CascadeIndex index;
  Fill(&index);
  const Corpus& c = RealCorpus();
  SearchOptions options;
  options.k = 10;
  for (size_t qi = 0; qi < c.ids.size(); qi += 7) {
    const uint8_t* q = c.descriptors[qi].data();
    const auto hits = index.SearchModel(q, options);
    ASSERT_EQ(hits.size(), 10u);
    for (const auto& hit : hits) {
      const size_t mi = std::find(c.ids.begin(), c.ids.end(), hit.id) - c.ids.begin();
      ASSERT_LT(mi, c.ids.size());
      const uint8_t* m = c.descriptors[mi].data();
      const auto pair = internal::ComparePair(q, m, 2);
      EXPECT_EQ(pair.final_distance, hit.distance);
      // The kept alignments are the 16 smallest of the 6,000 4-bit Zernike sums.
      std::vector<uint32_t> all;
      for (int j = 0; j < 10; ++j)
        for (int k = 0; k < 10; ++k)
          for (int r = 0; r < 60; ++r) all.push_back(Stage4Sum(q, m, j, k, r));
      std::sort(all.begin(), all.end());
      uint32_t restricted = UINT32_MAX;
      for (int a = 0; a < kKeptAlignments; ++a) {
        const Alignment& al = pair.top[a];
        EXPECT_EQ(al.sum, Stage4Sum(q, m, al.j, al.k, al.r));
        EXPECT_EQ(al.sum, all[a]) << "alignment " << a;
        restricted = std::min(restricted, FullSum(q, m, al.j, al.k, al.r));
      }
      EXPECT_EQ(hit.distance, restricted);
      EXPECT_GE(hit.distance, lfd::ModelDistance(q, m));
    }
  }
}

TEST_F(CascadeRealTest, SimdAndScalarStagesAgree) {
  const Corpus& c = RealCorpus();
  for (size_t a = 0; a < c.ids.size(); a += 5) {
    const size_t b = (a * 7 + 3) % c.ids.size();
    const auto t = internal::ComparePair(c.descriptors[a].data(), c.descriptors[b].data(), 0);
    for (int level : {1, 2}) {
      const auto s = internal::ComparePair(c.descriptors[a].data(), c.descriptors[b].data(), level);
      EXPECT_EQ(s.stage, t.stage) << level;
      EXPECT_EQ(s.final_distance, t.final_distance) << level;
      for (int i = 0; i < kKeptAlignments; ++i) {
        EXPECT_EQ(s.top[i].sum, t.top[i].sum);
        EXPECT_EQ(s.top[i].j, t.top[i].j);
        EXPECT_EQ(s.top[i].k, t.top[i].k);
        EXPECT_EQ(s.top[i].r, t.top[i].r);
      }
    }
  }
}

TEST_F(CascadeRealTest, ResultsIdenticalAcrossThreadCounts) {
  CascadeOptions copts;
  copts.min_per_thread = 4;  // so 2 and 3 threads really split the ~76 models
  CascadeIndex index(copts);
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

// Recall@10 of the cascade against the exhaustive ranking, each model queried against the
// rest, and the stage rejection rates (printed and recorded as test properties).
TEST_F(CascadeRealTest, RecallAgainstExhaustiveAndRejection) {
  CascadeIndex cascade;
  FlatIndex flat;
  Fill(&cascade);
  Fill(&flat);
  const Corpus& c = RealCorpus();
  constexpr size_t kK = 10;
  size_t found = 0, wanted = 0;
  std::array<double, kCascadeRejectStages> kept_frac{};
  for (size_t qi = 0; qi < c.ids.size(); ++qi) {
    SearchOptions options;
    options.k = kK;
    options.exclude_ids = {c.ids[qi]};
    CascadeStats stats;
    const auto got = cascade.SearchModel(c.descriptors[qi].data(), options, &stats);
    const auto want = flat.SearchModel(c.descriptors[qi].data(), options);
    ASSERT_EQ(got.size(), want.size());
    ASSERT_EQ(stats.candidates, c.ids.size() - 1);
    size_t prev = stats.candidates;
    for (int s = 0; s < kCascadeRejectStages; ++s) {
      EXPECT_LE(stats.kept[s], prev);
      EXPECT_GE(stats.kept[s], std::min(prev, 4 * kK));
      kept_frac[s] += static_cast<double>(stats.kept[s]) / prev;
      prev = stats.kept[s];
    }
    // Recall by distance: a cascade hit whose exact distance ties the k-th exhaustive one
    // counts (ties may order other ids first).
    const uint32_t kth = want.back().distance;
    for (const auto& h : got) {
      const size_t mi = std::find(c.ids.begin(), c.ids.end(), h.id) - c.ids.begin();
      if (lfd::ModelDistance(c.descriptors[qi].data(), c.descriptors[mi].data()) <= kth) ++found;
    }
    wanted += want.size();
    // Every cascade distance is an upper bound of the exhaustive one.
    EXPECT_GE(got[0].distance, want[0].distance);
  }
  const double recall = static_cast<double>(found) / wanted;
  std::printf("models %zu recall@10 %.4f; kept fraction per stage:", c.ids.size(), recall);
  for (int s = 0; s < kCascadeRejectStages; ++s) {
    kept_frac[s] /= c.ids.size();
    std::printf(" %.3f", kept_frac[s]);
    RecordProperty("kept_stage" + std::to_string(s + 1), std::to_string(kept_frac[s]));
  }
  std::printf("\n");
  RecordProperty("recall_at_10", std::to_string(recall));
  // With ~76 models the 40-candidate floor dominates; the cascade must still find most
  // of the exhaustive top 10.
  EXPECT_GE(recall, 0.8);
}

TEST_F(CascadeRealTest, SketchSearchEqualsFlat) {
  CascadeIndex cascade;
  FlatIndex flat;
  Fill(&cascade);
  Fill(&flat);
  const Corpus& c = RealCorpus();
  // Two silhouette records of a model as a sketch.
  std::vector<uint8_t> sketch(c.descriptors[3].begin(), c.descriptors[3].begin() + 2 * kImageStride);
  SearchOptions options;
  options.k = 7;
  const auto a = cascade.SearchSketch(sketch.data(), 2, options);
  const auto b = flat.SearchSketch(sketch.data(), 2, options);
  ASSERT_EQ(a.size(), b.size());
  for (size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].id, b[i].id);
    EXPECT_EQ(a[i].distance, b[i].distance);
  }
  EXPECT_TRUE(cascade.SearchSketch(sketch.data(), 0, options).empty());
}

TEST(CascadeIndexTest, SmallIndexIsExhaustiveOverKeptAlignmentsAndHonoursK) {
  // Fewer candidates than the floor: no rejection; k larger than the index is clamped.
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
  for (size_t i = 1; i < hits.size(); ++i) EXPECT_FALSE(HitBefore(hits[i], hits[i - 1]));
  options.k = 0;
  EXPECT_TRUE(index.SearchModel(ds[4].data(), options).empty());
  EXPECT_EQ(index.MemoryBytes() > 12 * kDescriptorBytes, true);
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
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lightbone::index
