#include "clients/cli/eval.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_format.h"

namespace lightbone::cli {
namespace {

std::map<std::string, size_t> IngestedClassSizes(const std::vector<LabelRow>& rows,
                                                 const std::vector<bool>& ingested) {
  std::map<std::string, size_t> sizes;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (ingested[i]) ++sizes[rows[i].cls];
  }
  return sizes;
}

nlohmann::json MeasuresJson(const eval::Measures& m) {
  return {{"nn", m.nn}, {"ft", m.ft}, {"st", m.st}, {"e", m.e}, {"dcg", m.dcg}};
}

}  // namespace

std::vector<bool> QueryRows(const std::vector<LabelRow>& rows, const std::vector<bool>& ingested) {
  const auto sizes = IngestedClassSizes(rows, ingested);
  std::vector<bool> query(rows.size(), false);
  for (size_t i = 0; i < rows.size(); ++i) {
    query[i] = ingested[i] && rows[i].cls != kMiscClass && sizes.at(rows[i].cls) >= 2;
  }
  return query;
}

EvalReport ScoreEval(const std::vector<LabelRow>& rows, const std::vector<bool>& ingested,
                     const std::vector<Ranking>& rankings, const std::vector<double>& query_ms) {
  EvalReport report;
  const auto sizes = IngestedClassSizes(rows, ingested);
  absl::flat_hash_map<std::string, size_t> row_of;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (ingested[i]) {
      row_of.emplace(rows[i].id, i);
      ++report.models;
    }
  }
  const std::vector<bool> query = QueryRows(rows, ingested);
  std::vector<eval::Measures> all;
  std::map<std::string, std::vector<eval::Measures>> by_class;
  double total_ms = 0;
  for (size_t q = 0; q < rows.size(); ++q) {
    if (!query[q]) continue;
    std::vector<bool> relevant;
    for (const auto& [id, distance] : rankings[q]) {
      auto it = row_of.find(id);
      if (it == row_of.end() || it->second == q) continue;
      relevant.push_back(rows[it->second].cls == rows[q].cls);
    }
    const eval::Measures m = eval::ScoreRanking(relevant, sizes.at(rows[q].cls) - 1);
    all.push_back(m);
    by_class[rows[q].cls].push_back(m);
    total_ms += query_ms[q];
  }
  report.queries = all.size();
  report.overall = eval::Mean(all);
  report.mean_query_ms = all.empty() ? 0 : total_ms / static_cast<double>(all.size());
  for (const auto& [cls, measures] : by_class) {
    ClassScore score;
    score.cls = cls;
    score.size = sizes.at(cls);
    score.queries = measures.size();
    score.mean = eval::Mean(measures);
    report.per_class.push_back(std::move(score));
  }
  return report;
}

nlohmann::json EvalJson(const EvalReport& report) {
  nlohmann::json out = nlohmann::json::object();
  out["nn"] = report.overall.nn;
  out["ft"] = report.overall.ft;
  out["st"] = report.overall.st;
  out["e"] = report.overall.e;
  out["dcg"] = report.overall.dcg;
  out["queries"] = report.queries;
  out["models"] = report.models;
  out["mean_query_ms"] = report.mean_query_ms;
  nlohmann::json per_class = nlohmann::json::array();
  for (const ClassScore& c : report.per_class) {
    nlohmann::json entry = MeasuresJson(c.mean);
    entry["class"] = c.cls;
    entry["size"] = c.size;
    entry["queries"] = c.queries;
    per_class.push_back(std::move(entry));
  }
  out["per_class"] = std::move(per_class);
  return out;
}

std::string EvalText(const EvalReport& report) {
  const eval::Measures& m = report.overall;
  std::string out = absl::StrFormat(
      "models %d, queries %d\nNN %.3f  FT %.3f  ST %.3f  E %.3f  DCG %.3f\n\n", report.models,
      report.queries, m.nn, m.ft, m.st, m.e, m.dcg);
  size_t width = 5;
  for (const ClassScore& c : report.per_class) width = std::max(width, c.cls.size());
  absl::StrAppendFormat(&out, "%-*s %5s %6s %6s %6s %6s %6s\n", width, "class", "size", "nn",
                        "ft", "st", "e", "dcg");
  for (const ClassScore& c : report.per_class) {
    absl::StrAppendFormat(&out, "%-*s %5d %6.3f %6.3f %6.3f %6.3f %6.3f\n", width, c.cls,
                          c.size, c.mean.nn, c.mean.ft, c.mean.st, c.mean.e, c.mean.dcg);
  }
  absl::StrAppendFormat(&out, "\nmean query time %.1f ms\n", report.mean_query_ms);
  return out;
}

SelfRankReport SelfRanks(const std::vector<LabelRow>& rows, const std::vector<bool>& ingested,
                         const std::vector<Ranking>& rankings) {
  SelfRankReport self;
  const std::vector<bool> query = QueryRows(rows, ingested);
  double rank_sum = 0;
  for (size_t q = 0; q < rows.size(); ++q) {
    if (!query[q]) continue;
    const Ranking& hits = rankings[q];
    size_t rank = hits.size() + 1;
    bool strict = false;
    for (size_t r = 0; r < hits.size(); ++r) {
      if (hits[r].first != rows[q].id) continue;
      strict = r == 0;
      rank = 1;
      for (const auto& [id, distance] : hits) rank += distance < hits[r].second ? 1 : 0;
      break;
    }
    ++self.queries;
    self.first += rank == 1 ? 1 : 0;
    self.first_strict += strict ? 1 : 0;
    self.missing += rank > hits.size() ? 1 : 0;
    rank_sum += static_cast<double>(rank);
  }
  if (self.queries > 0) {
    self.rank1 = static_cast<double>(self.first) / static_cast<double>(self.queries);
    self.rank1_strict = static_cast<double>(self.first_strict) / static_cast<double>(self.queries);
    self.mean_rank = rank_sum / static_cast<double>(self.queries);
  }
  return self;
}

void AddSelfRankJson(const SelfRankReport& self, const std::string& perturb, nlohmann::json* out) {
  (*out)["perturb"] = perturb;
  (*out)["self_rank1"] = self.rank1;
  (*out)["self_rank1_strict"] = self.rank1_strict;
  (*out)["self_mean_rank"] = self.mean_rank;
  (*out)["self_missing"] = self.missing;
}

std::string SelfRankText(const SelfRankReport& self, const std::string& perturb) {
  std::string out = absl::StrFormat(
      "perturbation %s: original ranked first for %.1f%% of queries (%d/%d; returned as hit "
      "1: %d), mean rank %.2f\n",
      perturb, 100 * self.rank1, self.first, self.queries, self.first_strict, self.mean_rank);
  if (self.missing > 0) {
    absl::StrAppendFormat(&out, "(%d original(s) were not among the hits)\n", self.missing);
  }
  return out;
}

std::string DistanceMatrixTsv(const std::vector<LabelRow>& rows, const std::vector<bool>& ingested,
                              const std::vector<Ranking>& rankings) {
  absl::flat_hash_map<std::string, size_t> row_of;
  for (size_t i = 0; i < rows.size(); ++i) row_of.emplace(rows[i].id, i);
  std::string out;
  std::vector<double> line;
  for (size_t i = 0; i < rows.size(); ++i) {
    line.assign(rows.size(), std::numeric_limits<double>::quiet_NaN());
    if (ingested[i]) {
      line[i] = 0;
      for (const auto& [id, distance] : rankings[i]) {
        auto it = row_of.find(id);
        if (it != row_of.end() && it->second != i && ingested[it->second]) line[it->second] = distance;
      }
    }
    for (size_t j = 0; j < line.size(); ++j) {
      if (j > 0) out += '\t';
      if (std::isnan(line[j])) {
        out += "nan";
      } else {
        absl::StrAppendFormat(&out, "%.17g", line[j]);
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace lightbone::cli
