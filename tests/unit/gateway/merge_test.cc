// MergeShardSearches: hand-written shard answers merged into the global top k, failures
// recorded with their shard, address, code and message.
#include <string>
#include <vector>

#include "gtest/gtest.h"
#include "services/gateway/fanout.h"

namespace lightbone::gateway {
namespace {

v1::ShardSearchResponse Answer(const std::vector<std::pair<std::string, double>>& hits) {
  v1::ShardSearchResponse response;
  for (const auto& [id, distance] : hits) {
    v1::Hit* hit = response.add_hits();
    hit->set_id(id);
    hit->set_name("name of " + id);
    hit->set_distance(distance);
  }
  return response;
}

TEST(MergeShardSearchesTest, TwoShardsOfThreeHits) {
  std::vector<absl::StatusOr<v1::ShardSearchResponse>> answers;
  answers.push_back(Answer({{"a", 10}, {"c", 30}, {"e", 50}}));
  answers.push_back(Answer({{"b", 20}, {"d", 30}, {"f", 60}}));
  const MergedSearch merged = MergeShardSearches(answers, {"s0:1", "s1:2"}, 4);
  ASSERT_EQ(merged.hits.size(), 4u);
  // Ascending distance; the tie at 30 is broken by ascending id (c before d).
  const std::vector<std::string> ids = {"a", "b", "c", "d"};
  const std::vector<double> distances = {10, 20, 30, 30};
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(merged.hits[i].id(), ids[i]);
    EXPECT_EQ(merged.hits[i].distance(), distances[i]);
    EXPECT_EQ(merged.hits[i].name(), "name of " + ids[i]);
  }
  EXPECT_EQ(merged.answered, 2u);
  EXPECT_TRUE(merged.failures.empty());
}

TEST(MergeShardSearchesTest, FailedShardIsReportedAndSkipped) {
  std::vector<absl::StatusOr<v1::ShardSearchResponse>> answers;
  answers.push_back(Answer({{"x", 7}}));
  answers.push_back(absl::UnavailableError("connection refused"));
  answers.push_back(Answer({{"y", 3}, {"z", 9}}));
  const MergedSearch merged = MergeShardSearches(answers, {"h:1", "h:2", "h:3"}, 10);
  ASSERT_EQ(merged.hits.size(), 3u);
  EXPECT_EQ(merged.hits[0].id(), "y");
  EXPECT_EQ(merged.hits[1].id(), "x");
  EXPECT_EQ(merged.hits[2].id(), "z");
  EXPECT_EQ(merged.answered, 2u);
  ASSERT_EQ(merged.failures.size(), 1u);
  EXPECT_EQ(merged.failures[0].shard(), 1u);
  EXPECT_EQ(merged.failures[0].address(), "h:2");
  EXPECT_EQ(merged.failures[0].code(), static_cast<int>(absl::StatusCode::kUnavailable));
  EXPECT_EQ(merged.failures[0].message(), "connection refused");
}

TEST(MergeShardSearchesTest, DuplicateIdKeptOnceWithSmallestDistance) {
  std::vector<absl::StatusOr<v1::ShardSearchResponse>> answers;
  answers.push_back(Answer({{"dup", 40}, {"p", 45}}));
  answers.push_back(Answer({{"dup", 15}}));
  const MergedSearch merged = MergeShardSearches(answers, {"a", "b"}, 10);
  ASSERT_EQ(merged.hits.size(), 2u);
  EXPECT_EQ(merged.hits[0].id(), "dup");
  EXPECT_EQ(merged.hits[0].distance(), 15);
  EXPECT_EQ(merged.hits[1].id(), "p");
}

}  // namespace
}  // namespace lightbone::gateway
