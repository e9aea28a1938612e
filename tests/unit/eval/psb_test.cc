#include "common/eval/psb.h"

#include <cmath>

#include "gtest/gtest.h"

namespace lightbone::eval {
namespace {

TEST(PsbTest, PerfectRankingScoresOne) {
  // Class of 4 (3 others), database of 7 others: the 3 relevant come first.
  const Measures m = ScoreRanking({true, true, true, false, false, false, false}, 3);
  EXPECT_DOUBLE_EQ(m.nn, 1.0);
  EXPECT_DOUBLE_EQ(m.ft, 1.0);
  EXPECT_DOUBLE_EQ(m.st, 1.0);
  EXPECT_DOUBLE_EQ(m.dcg, 1.0);
  // E over 32 hits: precision 3/32, recall 1.
  EXPECT_NEAR(m.e, 2.0 / (32.0 / 3.0 + 1.0), 1e-12);
}

TEST(PsbTest, HandComputedRanking) {
  // Relevant at ranks 2 and 4 (1-based), 2 others in the class.
  const Measures m = ScoreRanking({false, true, false, true}, 2);
  EXPECT_DOUBLE_EQ(m.nn, 0.0);
  EXPECT_DOUBLE_EQ(m.ft, 0.5);   // one of 2 within the first 2
  EXPECT_DOUBLE_EQ(m.st, 1.0);   // both within the first 4
  const double dcg = 1.0 / std::log2(2.0) + 1.0 / std::log2(4.0);
  const double ideal = 1.0 + 1.0 / std::log2(2.0);
  EXPECT_NEAR(m.dcg, dcg / ideal, 1e-12);
}

TEST(PsbTest, SingletonClassAndMean) {
  EXPECT_DOUBLE_EQ(ScoreRanking({true}, 0).dcg, 0.0);
  const Measures mean = Mean({ScoreRanking({true}, 1), ScoreRanking({false, true}, 1)});
  EXPECT_DOUBLE_EQ(mean.nn, 0.5);
  EXPECT_DOUBLE_EQ(mean.ft, 0.5);
  EXPECT_DOUBLE_EQ(mean.st, 1.0);
}

}  // namespace
}  // namespace lightbone::eval
