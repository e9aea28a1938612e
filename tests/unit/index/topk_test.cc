// MergeTopK on hand-written lists: the ranking order, ties, duplicates and edge sizes.
#include "common/index/topk.h"

#include <gtest/gtest.h>

#include <string>
#include <utility>
#include <vector>

namespace lightbone::index {
namespace {

using Hits = std::vector<SearchHit>;

std::vector<std::pair<std::string, uint32_t>> Flat(const Hits& hits) {
  std::vector<std::pair<std::string, uint32_t>> out;
  for (const auto& h : hits) out.emplace_back(h.id, h.distance);
  return out;
}

TEST(MergeTopKTest, MergesTwoShardsOfThree) {
  Hits a = {{"a1", 5}, {"a2", 9}, {"a3", 20}};
  Hits b = {{"b1", 3}, {"b2", 9}, {"b3", 11}};
  auto merged = MergeTopK({a, b}, 4);
  EXPECT_EQ(Flat(merged), (std::vector<std::pair<std::string, uint32_t>>{
                              {"b1", 3}, {"a1", 5}, {"a2", 9}, {"b2", 9}}));
}

TEST(MergeTopKTest, UnsortedInputIsRanked) {
  Hits a = {{"z", 7}, {"y", 1}, {"x", 4}};
  auto merged = MergeTopK({a}, 3);
  EXPECT_EQ(Flat(merged),
            (std::vector<std::pair<std::string, uint32_t>>{{"y", 1}, {"x", 4}, {"z", 7}}));
}

TEST(MergeTopKTest, TiesBreakByAscendingId) {
  Hits a = {{"m", 2}, {"c", 2}};
  Hits b = {{"k", 2}, {"a", 2}};
  auto merged = MergeTopK({a, b}, 3);
  EXPECT_EQ(Flat(merged),
            (std::vector<std::pair<std::string, uint32_t>>{{"a", 2}, {"c", 2}, {"k", 2}}));
}

TEST(MergeTopKTest, DuplicateIdKeptOnceWithSmallestDistance) {
  // A replica answering twice, or an id seen by two scan threads.
  Hits a = {{"dup", 8}, {"p", 6}};
  Hits b = {{"dup", 2}, {"q", 7}};
  Hits c = {{"dup", 5}};
  auto merged = MergeTopK({a, b, c}, 10);
  EXPECT_EQ(Flat(merged),
            (std::vector<std::pair<std::string, uint32_t>>{{"dup", 2}, {"p", 6}, {"q", 7}}));
}

TEST(MergeTopKTest, DuplicateDoesNotTakeASlot) {
  Hits a = {{"d", 1}, {"e", 3}};
  Hits b = {{"d", 2}, {"f", 4}};
  auto merged = MergeTopK({a, b}, 3);
  EXPECT_EQ(Flat(merged),
            (std::vector<std::pair<std::string, uint32_t>>{{"d", 1}, {"e", 3}, {"f", 4}}));
}

TEST(MergeTopKTest, KLargerThanTotalReturnsAll) {
  Hits a = {{"a", 10}};
  Hits b = {{"b", 0}};
  auto merged = MergeTopK({a, b}, 1000);
  EXPECT_EQ(Flat(merged), (std::vector<std::pair<std::string, uint32_t>>{{"b", 0}, {"a", 10}}));
}

TEST(MergeTopKTest, EmptyListsAndZeroK) {
  EXPECT_TRUE(MergeTopK({}, 5).empty());
  EXPECT_TRUE(MergeTopK({Hits{}, Hits{}}, 5).empty());
  auto merged = MergeTopK({Hits{}, Hits{{"only", 4}}, Hits{}}, 5);
  EXPECT_EQ(Flat(merged), (std::vector<std::pair<std::string, uint32_t>>{{"only", 4}}));
  EXPECT_TRUE(MergeTopK({Hits{{"x", 1}}}, 0).empty());
}

TEST(MergeTopKTest, HitBeforeIsStrictWeakOrder) {
  SearchHit a{"a", 1}, b{"b", 1}, c{"a", 2};
  EXPECT_TRUE(HitBefore(a, b));
  EXPECT_FALSE(HitBefore(b, a));
  EXPECT_FALSE(HitBefore(a, a));
  EXPECT_TRUE(HitBefore(b, c));  // distance first, then id
}

}  // namespace
}  // namespace lightbone::index
