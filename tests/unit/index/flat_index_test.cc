// FlatIndex against a brute-force ranking with lfd::ModelDistance / SketchDistance.
// Descriptors are random bytes in the real layout (45 coefficients, 3 zero padding bytes
// per record): to the index a descriptor is only bytes and a distance.
#include "common/index/flat_index.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "common/lfd/match.h"

namespace lightbone::index {
namespace {

using lfd::kDescriptorBytes;
using lfd::kImageStride;

std::vector<uint8_t> RandomDescriptor(std::mt19937* rng) {
  std::vector<uint8_t> d(kDescriptorBytes, 0);
  for (size_t rec = 0; rec < size_t{lfd::kImages}; ++rec) {
    for (int c = 0; c < lfd::kCoefficients; ++c) d[rec * kImageStride + c] = (*rng)() & 0xff;
  }
  return d;
}

std::string Id(int i) { return "model-" + std::to_string(i); }

struct Corpus {
  std::vector<std::string> ids;
  std::vector<std::vector<uint8_t>> descriptors;
};

Corpus MakeCorpus(int n, uint32_t seed) {
  std::mt19937 rng(seed);
  Corpus c;
  for (int i = 0; i < n; ++i) {
    c.ids.push_back(Id(i));
    c.descriptors.push_back(RandomDescriptor(&rng));
  }
  return c;
}

void AddAll(const Corpus& c, FlatIndex* index) {
  for (size_t i = 0; i < c.ids.size(); ++i) index->Add(c.ids[i], c.descriptors[i].data());
}

// The reference: score everything, sort by HitBefore, cut at k.
template <typename Score>
std::vector<SearchHit> BruteForce(const Corpus& c, size_t k, Score score,
                                  const absl::flat_hash_set<std::string>& exclude = {}) {
  std::vector<SearchHit> all;
  for (size_t i = 0; i < c.ids.size(); ++i) {
    if (exclude.contains(c.ids[i])) continue;
    all.push_back({c.ids[i], score(c.descriptors[i].data())});
  }
  std::sort(all.begin(), all.end(), HitBefore);
  if (all.size() > k) all.resize(k);
  return all;
}

void ExpectSameHits(const std::vector<SearchHit>& want, const std::vector<SearchHit>& got) {
  ASSERT_EQ(want.size(), got.size());
  for (size_t i = 0; i < want.size(); ++i) {
    EXPECT_EQ(want[i].id, got[i].id) << "rank " << i;
    EXPECT_EQ(want[i].distance, got[i].distance) << "rank " << i;
  }
}

SearchOptions Options(size_t k, int threads) {
  SearchOptions o;
  o.k = k;
  o.threads = threads;
  return o;
}

TEST(FlatIndexTest, EmptyIndexFindsNothing) {
  FlatIndex index;
  std::mt19937 rng(1);
  const auto q = RandomDescriptor(&rng);
  EXPECT_EQ(index.size(), 0u);
  EXPECT_TRUE(index.SearchModel(q.data(), Options(10, 1)).empty());
  EXPECT_TRUE(index.SearchSketch(q.data(), 2, Options(10, 1)).empty());
  EXPECT_FALSE(index.Remove("nothing"));
}

TEST(FlatIndexTest, SelfDistanceZeroRanksTheModelFirst) {
  const Corpus c = MakeCorpus(120, 7);
  FlatIndex index;
  AddAll(c, &index);
  ASSERT_EQ(index.size(), 120u);
  for (int i : {0, 1, 59, 119}) {
    const auto hits = index.SearchModel(c.descriptors[i].data(), Options(5, 2));
    ASSERT_EQ(hits.size(), 5u);
    EXPECT_EQ(hits[0].id, c.ids[i]);
    EXPECT_EQ(hits[0].distance, 0u);
    EXPECT_GT(hits[1].distance, 0u);  // random descriptors are far apart
  }
}

TEST(FlatIndexTest, EqualsBruteForceRankingForOneAndFourThreads) {
  const Corpus c = MakeCorpus(300, 11);
  FlatIndex index;
  AddAll(c, &index);
  std::mt19937 rng(99);
  for (int q = 0; q < 3; ++q) {
    const auto query = RandomDescriptor(&rng);
    for (size_t k : {size_t{1}, size_t{17}, size_t{300}, size_t{1000}}) {
      const auto want =
          BruteForce(c, k, [&](const uint8_t* m) { return lfd::ModelDistance(query.data(), m); });
      const auto one = index.SearchModel(query.data(), Options(k, 1));
      const auto four = index.SearchModel(query.data(), Options(k, 4));
      ExpectSameHits(want, one);
      ExpectSameHits(want, four);
    }
  }
}

// Several query descriptors (query-side orientations): a model's distance is the minimum
// over them, from the one-scan FlatIndex::SearchModels and from the ShardIndex default
// (one search per query, merged), which must agree.
TEST(FlatIndexTest, SearchModelsTakesTheMinimumOverTheQueries) {
  const Corpus c = MakeCorpus(200, 21);
  FlatIndex index;
  AddAll(c, &index);
  std::mt19937 rng(4);
  const auto q0 = RandomDescriptor(&rng);
  const auto q2 = RandomDescriptor(&rng);
  // The second query is a stored model: it must come first at distance 0.
  const std::vector<const uint8_t*> queries = {q0.data(), c.descriptors[57].data(), q2.data()};
  for (size_t k : {size_t{1}, size_t{9}, size_t{250}}) {
    for (int threads : {1, 3}) {
      const auto want = BruteForce(c, k, [&](const uint8_t* m) {
        uint32_t d = UINT32_MAX;
        for (const uint8_t* q : queries) d = std::min(d, lfd::ModelDistance(q, m));
        return d;
      });
      const auto got = index.SearchModels(queries, Options(k, threads));
      ExpectSameHits(want, got);
      ASSERT_FALSE(got.empty());
      EXPECT_EQ(got[0].id, c.ids[57]);
      EXPECT_EQ(got[0].distance, 0u);
      ExpectSameHits(want, index.ShardIndex::SearchModels(queries, Options(k, threads)));
    }
  }
  ExpectSameHits(index.SearchModel(q0.data(), Options(5, 1)),
                 index.SearchModels({q0.data()}, Options(5, 1)));
  EXPECT_TRUE(index.SearchModels({}, Options(5, 1)).empty());
  // The exhaustive flag changes nothing for the flat index.
  SearchOptions o = Options(7, 2);
  o.exhaustive = true;
  ExpectSameHits(index.SearchModel(q0.data(), Options(7, 2)), index.SearchModel(q0.data(), o));
}

TEST(FlatIndexTest, TiesAreOrderedById) {
  std::mt19937 rng(5);
  const auto shared = RandomDescriptor(&rng);
  FlatIndex index;
  for (const char* id : {"delta", "alpha", "charlie", "bravo"}) index.Add(id, shared.data());
  for (int i = 0; i < 100; ++i) index.Add(Id(i), RandomDescriptor(&rng).data());
  for (int threads : {1, 4}) {
    const auto hits = index.SearchModel(shared.data(), Options(3, threads));
    ASSERT_EQ(hits.size(), 3u);
    EXPECT_EQ(hits[0].id, "alpha");
    EXPECT_EQ(hits[1].id, "bravo");
    EXPECT_EQ(hits[2].id, "charlie");
    for (const auto& h : hits) EXPECT_EQ(h.distance, 0u);
  }
}

TEST(FlatIndexTest, ExcludedIdsAreSkipped) {
  const Corpus c = MakeCorpus(100, 3);
  FlatIndex index;
  AddAll(c, &index);
  SearchOptions o = Options(10, 4);
  o.exclude_ids = {c.ids[42], c.ids[7], "not-indexed"};
  const auto hits = index.SearchModel(c.descriptors[42].data(), o);
  const auto want = BruteForce(
      c, 10, [&](const uint8_t* m) { return lfd::ModelDistance(c.descriptors[42].data(), m); },
      o.exclude_ids);
  ExpectSameHits(want, hits);
  for (const auto& h : hits) {
    EXPECT_NE(h.id, c.ids[42]);
    EXPECT_NE(h.id, c.ids[7]);
  }
  // Excluding everything leaves nothing.
  SearchOptions all = Options(10, 1);
  for (const auto& id : c.ids) all.exclude_ids.insert(id);
  EXPECT_TRUE(index.SearchModel(c.descriptors[0].data(), all).empty());
}

TEST(FlatIndexTest, RemoveKeepsTheOthersFindable) {
  Corpus c = MakeCorpus(90, 13);
  FlatIndex index;
  AddAll(c, &index);
  // The first slot, the last slot, and some in between.
  const std::vector<int> removed = {0, 89, 44, 45, 10, 88};
  for (int i : removed) EXPECT_TRUE(index.Remove(c.ids[i]));
  EXPECT_FALSE(index.Remove(c.ids[44]));
  EXPECT_EQ(index.size(), 90u - removed.size());

  Corpus rest;
  for (int i = 0; i < 90; ++i) {
    if (std::find(removed.begin(), removed.end(), i) != removed.end()) continue;
    rest.ids.push_back(c.ids[i]);
    rest.descriptors.push_back(c.descriptors[i]);
  }
  for (size_t i = 0; i < rest.ids.size(); ++i) {
    const auto hits = index.SearchModel(rest.descriptors[i].data(), Options(1, 1));
    ASSERT_EQ(hits.size(), 1u);
    EXPECT_EQ(hits[0].id, rest.ids[i]);
    EXPECT_EQ(hits[0].distance, 0u);
  }
  const auto everything = index.SearchModel(c.descriptors[0].data(), Options(1000, 4));
  ExpectSameHits(
      BruteForce(rest, 1000,
                 [&](const uint8_t* m) { return lfd::ModelDistance(c.descriptors[0].data(), m); }),
      everything);
  // A removed id can come back.
  index.Add(c.ids[0], c.descriptors[0].data());
  const auto back = index.SearchModel(c.descriptors[0].data(), Options(1, 1));
  ASSERT_EQ(back.size(), 1u);
  EXPECT_EQ(back[0].id, c.ids[0]);
}

TEST(FlatIndexTest, AddOfAnExistingIdReplacesItsDescriptor) {
  Corpus c = MakeCorpus(50, 17);
  FlatIndex index;
  AddAll(c, &index);
  std::mt19937 rng(1000);
  const auto fresh = RandomDescriptor(&rng);
  index.Add(c.ids[20], fresh.data());
  EXPECT_EQ(index.size(), 50u);
  auto hits = index.SearchModel(fresh.data(), Options(1, 1));
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_EQ(hits[0].id, c.ids[20]);
  EXPECT_EQ(hits[0].distance, 0u);
  hits = index.SearchModel(c.descriptors[20].data(), Options(1, 1));
  ASSERT_EQ(hits.size(), 1u);
  EXPECT_GT(hits[0].distance, 0u);  // the old descriptor is gone
}

TEST(FlatIndexTest, SketchSearchEqualsBruteForce) {
  const Corpus c = MakeCorpus(200, 21);
  FlatIndex index;
  AddAll(c, &index);
  // Two silhouettes of model 33 as the "drawings": it must come first at distance 0.
  std::vector<uint8_t> sketch(2 * kImageStride);
  std::copy_n(c.descriptors[33].data() + 5 * kImageStride, kImageStride, sketch.data());
  std::copy_n(c.descriptors[33].data() + 71 * kImageStride, kImageStride,
              sketch.data() + kImageStride);
  const auto want =
      BruteForce(c, 25, [&](const uint8_t* m) { return lfd::SketchDistance(sketch.data(), 2, m); });
  for (int threads : {1, 4}) {
    const auto hits = index.SearchSketch(sketch.data(), 2, Options(25, threads));
    ExpectSameHits(want, hits);
    ASSERT_FALSE(hits.empty());
    EXPECT_EQ(hits[0].id, c.ids[33]);
    EXPECT_EQ(hits[0].distance, 0u);
  }
}

TEST(FlatIndexTest, MemoryBytesCountsTheDescriptorArray) {
  FlatIndex index;
  const size_t empty = index.MemoryBytes();
  const Corpus c = MakeCorpus(64, 2);
  AddAll(c, &index);
  const size_t full = index.MemoryBytes();
  EXPECT_GE(full - empty, 64 * kDescriptorBytes);
  // Ids and the map add some, but far less than the descriptors themselves.
  EXPECT_LT(full, 64 * kDescriptorBytes * 2 + 64 * 256);
}

TEST(FlatIndexTest, ReserveMakesRoomWithoutChangingContents) {
  const Corpus c = MakeCorpus(40, 8);
  FlatIndex index;
  AddAll(c, &index);
  index.Reserve(1000);
  EXPECT_GE(index.MemoryBytes(), 1000 * kDescriptorBytes);
  EXPECT_EQ(index.size(), 40u);
  index.Reserve(10);  // smaller than the contents: no effect
  EXPECT_EQ(index.size(), 40u);
  for (int i : {0, 39}) {
    const auto hits = index.SearchModel(c.descriptors[i].data(), Options(1, 1));
    ASSERT_EQ(hits.size(), 1u);
    EXPECT_EQ(hits[0].id, c.ids[i]);
    EXPECT_EQ(hits[0].distance, 0u);
  }
}

TEST(FlatIndexTest, ConcurrentAddRemoveAndSearch) {
  const Corpus c = MakeCorpus(100, 31);
  FlatIndex index;
  AddAll(c, &index);
  std::mt19937 rng(77);
  std::vector<std::vector<uint8_t>> extra;
  for (int i = 0; i < 60; ++i) extra.push_back(RandomDescriptor(&rng));

  std::atomic<bool> stop{false};
  std::atomic<int> wrong{0}, searches{0};
  std::vector<std::thread> readers;
  for (int r = 0; r < 2; ++r) {
    readers.emplace_back([&, r] {
      // Model r*10 is never touched by the writer: it must always be found, first.
      const auto& q = c.descriptors[r * 10];
      while (!stop.load()) {
        const auto hits = index.SearchModel(q.data(), Options(3, 2));
        if (hits.empty() || hits[0].id != c.ids[r * 10] || hits[0].distance != 0) ++wrong;
        ++searches;
      }
    });
  }
  // Keep writing until the readers have searched a good number of times meanwhile.
  for (int round = 0; round < 3 || searches.load() < 20; ++round) {
    for (int i = 0; i < 60; ++i) index.Add("extra-" + std::to_string(i), extra[i].data());
    for (int i = 0; i < 60; i += 2) EXPECT_TRUE(index.Remove("extra-" + std::to_string(i)));
    for (int i = 0; i < 60; i += 2) index.Add("extra-" + std::to_string(i), extra[i].data());
  }
  stop = true;
  for (auto& t : readers) t.join();
  EXPECT_EQ(wrong.load(), 0);
  EXPECT_GT(searches.load(), 0);
  EXPECT_EQ(index.size(), 160u);
}

}  // namespace
}  // namespace lightbone::index
