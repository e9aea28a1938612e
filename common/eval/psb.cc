// PSB measures as defined by Shilane, Min, Kazhdan and Funkhouser, "The Princeton Shape
// Benchmark" (SMI 2004), sec. 4: DCG_1 = G_1, DCG_i = DCG_{i-1} + G_i / log2(i), divided
// by the DCG of a perfect ranking, 1 + sum_{j=2}^{C-1} 1/log2(j). The E-measure uses the
// first 32 hits, as the benchmark's tools do.
#include "common/eval/psb.h"

#include <algorithm>
#include <cmath>

namespace lightbone::eval {

Measures ScoreRanking(const std::vector<bool>& relevant, size_t class_others) {
  Measures m;
  if (class_others == 0) return m;
  const size_t c = class_others;
  const double cd = static_cast<double>(c);
  m.nn = (!relevant.empty() && relevant[0]) ? 1.0 : 0.0;
  size_t in_ft = 0, in_st = 0, in_32 = 0;
  double dcg = 0, ideal = 0;
  for (size_t i = 0; i < relevant.size(); ++i) {
    if (!relevant[i]) continue;
    if (i < c) ++in_ft;
    if (i < 2 * c) ++in_st;
    if (i < 32) ++in_32;
    dcg += (i == 0) ? 1.0 : 1.0 / std::log2(static_cast<double>(i + 1));
  }
  for (size_t i = 0; i < c; ++i) ideal += (i == 0) ? 1.0 : 1.0 / std::log2(static_cast<double>(i + 1));
  m.ft = in_ft / cd;
  m.st = in_st / cd;
  if (in_32 > 0) {
    const double precision = in_32 / 32.0, recall = in_32 / cd;
    m.e = 2.0 / (1.0 / precision + 1.0 / recall);
  }
  m.dcg = dcg / ideal;
  return m;
}

Measures Mean(const std::vector<Measures>& per_query) {
  Measures sum;
  if (per_query.empty()) return sum;
  for (const Measures& q : per_query) {
    sum.nn += q.nn; sum.ft += q.ft; sum.st += q.st; sum.e += q.e; sum.dcg += q.dcg;
  }
  const double n = static_cast<double>(per_query.size());
  sum.nn /= n; sum.ft /= n; sum.st /= n; sum.e /= n; sum.dcg /= n;
  return sum;
}

}  // namespace lightbone::eval
