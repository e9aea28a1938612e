// Routing: the published FNV-1a vectors, jump consistent hash checked against an exact
// integer re-derivation of the paper's recurrence and against its defining property
// (growing from n to n+1 buckets only moves keys into bucket n), balance, and the id and
// page-token rules.
#include "services/gateway/routing.h"

#include <map>
#include <string>
#include <vector>

#include "gtest/gtest.h"

namespace lightbone::gateway {
namespace {

TEST(Fnv1a64Test, PublishedVectors) {
  // From the FNV reference test suite (Noll): offset basis for "", then "a", "foobar".
  EXPECT_EQ(Fnv1a64(""), 0xcbf29ce484222325ULL);
  EXPECT_EQ(Fnv1a64("a"), 0xaf63dc4c8601ec8cULL);
  EXPECT_EQ(Fnv1a64("foobar"), 0x85944171f73967e8ULL);
}

// The paper's recurrence computed with exact integer arithmetic instead of doubles:
// j = floor((b + 1) * 2^31 / ((key >> 33) + 1)).
int32_t ExactJump(uint64_t key, int32_t buckets) {
  int64_t b = -1, j = 0;
  while (j < buckets) {
    b = j;
    key = key * 2862933555777941757ULL + 1;
    const unsigned __int128 num = static_cast<unsigned __int128>(b + 1) << 31;
    j = static_cast<int64_t>(num / ((key >> 33) + 1));
  }
  return static_cast<int32_t>(b);
}

TEST(JumpConsistentHashTest, MatchesExactRecurrence) {
  for (int32_t buckets : {1, 2, 3, 4, 7, 16, 100, 1000}) {
    for (int i = 0; i < 2000; ++i) {
      const uint64_t key = Fnv1a64("model-" + std::to_string(i));
      ASSERT_EQ(JumpConsistentHash(key, buckets), ExactJump(key, buckets))
          << "key " << i << " buckets " << buckets;
    }
  }
}

TEST(JumpConsistentHashTest, OneBucketIsAlwaysZero) {
  for (uint64_t key : {0ULL, 1ULL, ~0ULL, 0x123456789abcdefULL}) {
    EXPECT_EQ(JumpConsistentHash(key, 1), 0);
  }
}

TEST(ShardForIdTest, FixedIdsMapToFixedShards) {
  // Stability across runs and builds: the owner is a pure function of the id bytes.
  for (const char* id : {"pig", "Scopia#bed1", "chair/chair", "a", "ü-ünicode"}) {
    const uint64_t key = Fnv1a64(id);
    for (uint32_t n = 1; n <= 8; ++n) {
      EXPECT_EQ(ShardForId(id, n), static_cast<uint32_t>(ExactJump(key, n))) << id << " " << n;
      EXPECT_LT(ShardForId(id, n), n);
    }
  }
}

TEST(ShardForIdTest, EvenOverFourShards) {
  std::vector<int> count(4, 0);
  constexpr int kIds = 10000;
  for (int i = 0; i < kIds; ++i) ++count[ShardForId("model-" + std::to_string(i), 4)];
  for (int s = 0; s < 4; ++s) {
    // Binomial(10000, 1/4): sd ~43; 10% (250) is ~6 sd, never hit by a fair hash.
    EXPECT_NEAR(count[s], kIds / 4, kIds / 40) << "shard " << s;
  }
}

TEST(ShardForIdTest, AddingAShardMovesAboutOneNthAllToTheNewShard) {
  constexpr int kIds = 10000;
  for (uint32_t n = 1; n <= 6; ++n) {
    int moved = 0;
    for (int i = 0; i < kIds; ++i) {
      const std::string id = "model-" + std::to_string(i);
      const uint32_t before = ShardForId(id, n);
      const uint32_t after = ShardForId(id, n + 1);
      if (before != after) {
        ++moved;
        EXPECT_EQ(after, n) << id << " moved between old shards";
      }
    }
    // Expected kIds / (n + 1); allow 15% relative slack (several sd at these sizes).
    const double expected = static_cast<double>(kIds) / (n + 1);
    EXPECT_NEAR(moved, expected, 0.15 * expected) << "growing " << n << " -> " << n + 1;
  }
}

TEST(ValidateModelIdTest, Rules) {
  EXPECT_TRUE(ValidateModelId("Scopia#bed1").ok());
  EXPECT_TRUE(ValidateModelId(std::string(kMaxIdBytes, 'x')).ok());
  EXPECT_EQ(ValidateModelId("").code(), absl::StatusCode::kInvalidArgument);
  const absl::Status long_id = ValidateModelId(std::string(kMaxIdBytes + 1, 'x'));
  EXPECT_EQ(long_id.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(long_id.message()).find("513"), std::string::npos) << long_id;
  const absl::Status tab = ValidateModelId("a\tb");
  EXPECT_EQ(tab.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(tab.message()).find("0x09"), std::string::npos) << tab;
  EXPECT_EQ(ValidateModelId(std::string("a\x7f", 2)).code(), absl::StatusCode::kInvalidArgument);
}

TEST(IdFromFilenameTest, StemOfTheName) {
  EXPECT_EQ(IdFromFilename("chair.obj").value(), "chair");
  EXPECT_EQ(IdFromFilename("dir/sub/bed.v2.off").value(), "bed.v2");
  EXPECT_EQ(IdFromFilename("C:\\models\\cup.stl").value(), "cup");
  EXPECT_EQ(IdFromFilename("noext").value(), "noext");
  EXPECT_EQ(IdFromFilename(".hidden").value(), ".hidden");
  EXPECT_EQ(IdFromFilename("").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(IdFromFilename("dir/").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(PageTokenTest, RoundTripAndErrors) {
  const PageToken token{2, "chair:1"};
  const auto decoded = DecodePageToken(EncodePageToken(token), 3);
  ASSERT_TRUE(decoded.ok()) << decoded.status();
  EXPECT_EQ(decoded->shard, 2u);
  EXPECT_EQ(decoded->start_after, "chair:1");  // ids may hold ':'
  const auto start = DecodePageToken("", 3);
  ASSERT_TRUE(start.ok());
  EXPECT_EQ(start->shard, 0u);
  EXPECT_EQ(start->start_after, "");
  EXPECT_EQ(DecodePageToken("3:x", 3).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodePageToken("nocolon", 3).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DecodePageToken("-1:x", 3).status().code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lightbone::gateway
