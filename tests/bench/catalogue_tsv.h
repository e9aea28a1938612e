// File: catalogue_tsv.h
//
// What the offline catalogue studies (tests/bench/lfd, tests/bench/skeleton) share: the
// labelled catalogue TSV (a header naming at least the columns `class` and `model`; model
// paths relative to a root), field splitting and the calling thread's CPU clock.
// Header-only; benchmarks only.
#ifndef LIGHTBONE_TESTS_BENCH_CATALOGUE_TSV_H_
#define LIGHTBONE_TESTS_BENCH_CATALOGUE_TSV_H_

#include <time.h>

#include <algorithm>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace lightbone::bench {

struct CatalogueRow {
  std::string cls, model;
};

inline std::vector<std::string> SplitFields(const std::string& line, char sep) {
  std::vector<std::string> out;
  std::stringstream ss(line);
  std::string f;
  while (std::getline(ss, f, sep)) out.push_back(f);
  return out;
}

// The rows of `path` (empty lines and rows without both columns skipped). False, with a
// message in *error, when the file cannot be read or its header lacks a column.
inline bool ReadCatalogueTsv(const std::string& path, std::vector<CatalogueRow>* rows,
                             std::string* error) {
  std::ifstream in(path);
  if (!in) {
    *error = "cannot read " + path;
    return false;
  }
  std::string line;
  std::getline(in, line);
  const std::vector<std::string> header = SplitFields(line, '\t');
  const auto col = [&](const std::string& name) {
    return static_cast<size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  const size_t c_class = col("class"), c_model = col("model");
  if (c_class >= header.size() || c_model >= header.size()) {
    *error = path + ": header needs columns class and model";
    return false;
  }
  rows->clear();
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    const std::vector<std::string> f = SplitFields(line, '\t');
    if (f.size() <= std::max(c_class, c_model)) continue;
    rows->push_back({f[c_class], f[c_model]});
  }
  return true;
}

inline double ThreadCpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

}  // namespace lightbone::bench

#endif  // LIGHTBONE_TESTS_BENCH_CATALOGUE_TSV_H_
