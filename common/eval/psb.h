// File: psb.h
//
// The retrieval measures of the Princeton Shape Benchmark (Shilane et al. 2004): nearest
// neighbour, first and second tier, E-measure and discounted cumulative gain, for one
// ranked answer and averaged over queries. Pure functions, no I/O.
#ifndef LIGHTBONE_COMMON_EVAL_PSB_H_
#define LIGHTBONE_COMMON_EVAL_PSB_H_

#include <cstddef>
#include <string>
#include <vector>

namespace lightbone::eval {

struct Measures {
  double nn = 0;   // is the first hit relevant
  double ft = 0;   // recall within the first C-1 hits (C: the query's class size)
  double st = 0;   // recall within the first 2(C-1) hits
  double e = 0;    // F-measure of precision and recall within the first 32 hits
  double dcg = 0;  // DCG of the whole ranking, normalized by the ideal DCG
};

// Scores one query. `relevant` holds, in rank order, whether each returned model (the
// query itself excluded) is in the query's class; `class_others` is C-1, the number of
// relevant models in the database. A ranking shorter than the database counts missing
// models as irrelevant. All zero when class_others is 0.
Measures ScoreRanking(const std::vector<bool>& relevant, size_t class_others);

// Mean of the measures (empty input: all zero).
Measures Mean(const std::vector<Measures>& per_query);

}  // namespace lightbone::eval

#endif  // LIGHTBONE_COMMON_EVAL_PSB_H_
