// File: eval.h
//
// The scoring half of `lightbone eval`: given the labelled rows, which of them were
// ingested, and the ranked answer of each query, computes the Princeton Shape Benchmark
// measures (common/eval/psb.h) overall and per class, and formats them. No I/O, no gRPC.
#ifndef LIGHTBONE_CLIENTS_CLI_EVAL_H_
#define LIGHTBONE_CLIENTS_CLI_EVAL_H_

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "clients/cli/tsv.h"
#include "common/eval/psb.h"
#include "nlohmann/json.hpp"

namespace lightbone::cli {

inline constexpr char kMiscClass[] = "misc";

// Rows that are queries: ingested, class not "misc", and at least one other ingested
// member of the same class.
std::vector<bool> QueryRows(const std::vector<LabelRow>& rows, const std::vector<bool>& ingested);

// One answer: (id, distance) in rank order, as the cluster returned it.
using Ranking = std::vector<std::pair<std::string, double>>;

struct ClassScore {
  std::string cls;
  size_t size = 0;     // ingested members
  size_t queries = 0;
  eval::Measures mean;
};

struct EvalReport {
  eval::Measures overall;        // mean over queries
  std::vector<ClassScore> per_class;  // classes with queries, by name
  size_t queries = 0;
  size_t models = 0;             // ingested rows
  double mean_query_ms = 0;
};

// `rankings[i]` and `query_ms[i]` belong to row i and are read only for query rows. Hits
// whose id is not an ingested row are dropped (the cluster may hold other models) and so
// is the query's own id; the rest are relevant when their class equals the query's.
EvalReport ScoreEval(const std::vector<LabelRow>& rows, const std::vector<bool>& ingested,
                     const std::vector<Ranking>& rankings, const std::vector<double>& query_ms);

// {"nn","ft","st","e","dcg","queries","models","mean_query_ms","per_class":[...]}.
nlohmann::json EvalJson(const EvalReport& report);

// The overall measures, the per-class table and the mean query time, for people.
std::string EvalText(const EvalReport& report);

// Robustness evaluation (`eval --perturb`): each query is a perturbed copy of its row's
// model, searched by mesh, so its own original is among the hits. ScoreEval drops it from
// the ranking (the measures then compare with the unperturbed eval); SelfRanks records
// where it stood among ALL hits of the answer (other models of the cluster included).
// The rank of the original is 1 + the number of hits strictly closer than it: a model
// at exactly the same distance (catalogues hold exact duplicates) does not push it down,
// whatever order the cluster gave the tie. `first_strict` counts hit 1 by position only.
struct SelfRankReport {
  size_t queries = 0;       // query rows scored
  size_t first = 0;         // queries whose original no hit beat (rank 1)
  size_t first_strict = 0;  // queries whose original was returned as hit 1
  size_t missing = 0;       // queries whose original was not among the hits at all
  double rank1 = 0;         // first / queries
  double rank1_strict = 0;  // first_strict / queries
  double mean_rank = 0;     // mean rank of the original; missing: hits + 1
};

// Reads `rankings[i]` for the query rows (QueryRows) only.
SelfRankReport SelfRanks(const std::vector<LabelRow>& rows, const std::vector<bool>& ingested,
                         const std::vector<Ranking>& rankings);

// Adds "perturb", "self_rank1", "self_rank1_strict", "self_mean_rank" and "self_missing"
// to an EvalJson object.
void AddSelfRankJson(const SelfRankReport& self, const std::string& perturb, nlohmann::json* out);

// "perturbation similarity: original ranked first for 97.1% of queries, mean rank 1.08\n".
std::string SelfRankText(const SelfRankReport& self, const std::string& perturb);

// The N x N distance matrix in row order, tab-separated, one line per row: 0 on the
// diagonal (for ingested rows), the distance from row i's ranking to row j, "nan" where
// unknown (row not ingested, or j not in i's ranking).
std::string DistanceMatrixTsv(const std::vector<LabelRow>& rows, const std::vector<bool>& ingested,
                              const std::vector<Ranking>& rankings);

}  // namespace lightbone::cli

#endif  // LIGHTBONE_CLIENTS_CLI_EVAL_H_
