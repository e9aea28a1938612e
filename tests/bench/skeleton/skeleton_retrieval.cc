// File: skeleton_retrieval.cc
//
// Offline study for issue 4's optional item: would a skeleton signature stored with each
// model improve retrieval when combined with the LightField distance? Per model of a
// labelled catalogue (a TSV with columns `class` and `model`, paths under --root):
//   - the LightField descriptor (lfd::ExtractDescriptor, the stored version) and the full
//     matrix of lfd::ModelDistance;
//   - the RBF skeleton (ExtractRbfSkeleton, default options, one thread; the DCG when the
//     RBF method refuses the mesh) and its signature, invariant to rotation, translation
//     and scale:
//       d2     a 16-bin histogram of the distances between 256 points spread evenly
//              along the skeleton's polylines (by arc length), over their mean distance,
//              on [0, 3) (a shape distribution of the skeleton, after Osada et al.);
//       counts log(1 + ends), log(1 + joints), log(1 + independent cycles);
//       size   log(total polyline length / mesh diagonal), log(mean node radius /
//              mesh diagonal).
//     Signature distance: L1 of the histograms + beta x the mean absolute difference of
//     the five scalars, each divided by its standard deviation over the catalogue
//     (unsupervised). Models without a skeleton get the median signature distance.
//   - combined distance: d_lfd / median(d_lfd) + w x d_sig / median(d_sig).
// Every (w, beta) on a small grid is scored with the Princeton Shape Benchmark measures
// (queries: models of classes other than misc with 2+ members, ranked against all), and
// by k-fold cross-validation over the queries (each fold's (w, beta) is the best DCG on
// the other folds' queries, then scored on its own): the CV row is the honest figure.
// Usage: lightbone-skeleton-retrieval --tsv furniture-dev.tsv --root data/furniture
//        [--threads 2] [--folds 5] [--cache FILE] [--per-class]
// --cache keeps the signatures (one line per model path) so that re-runs only match.
#include <time.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <functional>
#include <map>
#include <mutex>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/eval/psb.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/match.h"
#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"
#include "common/skeleton/dcg.h"
#include "common/skeleton/rbf_skeleton.h"
#include "common/skeleton/signature.h"
#include "common/skeleton/skeleton.h"
#include "tests/bench/catalogue_models.h"
#include "tests/bench/catalogue_tsv.h"

using namespace lightbone;

namespace {

constexpr int kBins = skeleton::kSignatureBins;
constexpr int kScalars = skeleton::kSignatureScalars;

using Row = bench::CatalogueRow;

struct Signature {
  bool ok = false;
  std::string method;  // "rbf" | "dcg" | the error
  skeleton::SkeletonSignature value;  // d2 and scalars, as the gateway stores them
  int ends = 0, joints = 0, cycles = 0;
  double cpu = 0;
};

// The signature of a skeleton (common/skeleton/signature.h, as the gateway stores it);
// false if it has no length.
bool Describe(const skeleton::Skeleton& s, const mesh::TriangleMesh& m, Signature* out) {
  absl::StatusOr<skeleton::SkeletonSignature> sig = skeleton::ComputeSignature(s, m);
  if (!sig.ok()) return false;
  out->value = *sig;
  out->ends = static_cast<int>(std::lround(std::expm1(sig->scalars[0])));
  out->joints = static_cast<int>(std::lround(std::expm1(sig->scalars[1])));
  out->cycles = static_cast<int>(std::lround(std::expm1(sig->scalars[2])));
  return true;
}

Signature Extract(const mesh::TriangleMesh& m) {
  Signature sig;
  const double c0 = bench::ThreadCpuSeconds();
  skeleton::RbfSkeletonOptions o;
  o.threads = 1;
  o.rbf.threads = 1;
  absl::StatusOr<skeleton::Skeleton> s = skeleton::ExtractRbfSkeleton(m, o);
  std::string why;
  if (s.ok()) {
    sig.method = "rbf";
  } else {
    why = std::string(s.status().message());
    s = skeleton::ExtractDcgSkeleton(m);
    sig.method = "dcg";
  }
  sig.cpu = bench::ThreadCpuSeconds() - c0;
  if (!s.ok()) {
    sig.method = "rbf: " + why + "; dcg: " + std::string(s.status().message());
    return sig;
  }
  sig.ok = Describe(*s, m, &sig);
  if (!sig.ok) sig.method = "empty skeleton";
  return sig;
}

std::string Serialize(const Signature& s) {
  std::ostringstream o;
  o.precision(17);
  o << s.ok << '\t' << s.cpu << '\t' << s.ends << '\t' << s.joints << '\t' << s.cycles;
  for (double v : s.value.d2) o << '\t' << v;
  for (double v : s.value.scalars) o << '\t' << v;
  std::string method = s.method;
  std::replace(method.begin(), method.end(), '\t', ' ');
  std::replace(method.begin(), method.end(), '\n', ' ');
  o << '\t' << method;
  return o.str();
}

bool Deserialize(const std::vector<std::string>& f, size_t at, Signature* s) {
  if (f.size() < at + 5 + kBins + kScalars + 1) return false;
  s->ok = f[at] == "1";
  s->cpu = std::stod(f[at + 1]);
  s->ends = std::stoi(f[at + 2]);
  s->joints = std::stoi(f[at + 3]);
  s->cycles = std::stoi(f[at + 4]);
  for (int b = 0; b < kBins; ++b) s->value.d2[b] = std::stod(f[at + 5 + b]);
  for (int k = 0; k < kScalars; ++k) s->value.scalars[k] = std::stod(f[at + 5 + kBins + k]);
  s->method = f[at + 5 + kBins + kScalars];
  return true;
}

double Median(std::vector<double> v) {
  if (v.empty()) return 1;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2] > 0 ? v[v.size() / 2] : 1;
}

}  // namespace

int main(int argc, char** argv) {
  std::string tsv, root = ".", cache;
  int threads = 2, folds = 5;
  bool per_class = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--tsv" && i + 1 < argc) tsv = argv[++i];
    else if (a == "--root" && i + 1 < argc) root = argv[++i];
    else if (a == "--cache" && i + 1 < argc) cache = argv[++i];
    else if (a == "--threads" && i + 1 < argc) threads = std::max(1, std::atoi(argv[++i]));
    else if (a == "--folds" && i + 1 < argc) folds = std::max(2, std::atoi(argv[++i]));
    else if (a == "--per-class") per_class = true;
    else {
      std::fprintf(stderr,
                   "usage: %s --tsv FILE --root DIR [--threads N] [--folds K] [--cache FILE] "
                   "[--per-class]\n",
                   argv[0]);
      return 2;
    }
  }
  std::vector<Row> rows;
  if (std::string error; !bench::ReadCatalogueTsv(tsv, &rows, &error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  const size_t n = rows.size();

  std::map<std::string, Signature> cached;
  if (!cache.empty()) {
    std::ifstream cin(cache);
    std::string line;
    while (std::getline(cin, line)) {
      const std::vector<std::string> f = bench::SplitFields(line, '\t');
      Signature s;
      if (!f.empty() && Deserialize(f, 1, &s)) cached[f[0]] = s;
    }
  }
  std::vector<lfd::DescriptorBytes> desc(n);
  std::vector<Signature> sig(n);
  std::vector<bool> ok(n, false);
  std::atomic<size_t> done{0};
  std::mutex mu;
  std::ofstream cache_out;
  if (!cache.empty()) cache_out.open(cache, std::ios::app);
  const auto t0 = std::chrono::steady_clock::now();
  bench::ForEachCatalogueModel(rows, root, threads, [&](size_t i, const mesh::TriangleMesh& m,
                                                        render::Renderer& r) {
    auto d = lfd::ExtractDescriptor(m, &r);
    if (!d.ok()) {
      std::fprintf(stderr, "skip %s: %s\n", rows[i].model.c_str(),
                   std::string(d.status().message()).c_str());
      return;
    }
    desc[i] = std::move(*d);
    ok[i] = true;
    auto it = cached.find(rows[i].model);
    if (it != cached.end()) {
      sig[i] = it->second;
    } else {
      sig[i] = Extract(m);
      std::lock_guard<std::mutex> lock(mu);
      if (cache_out) cache_out << rows[i].model << '\t' << Serialize(sig[i]) << '\n' << std::flush;
    }
    const size_t k = ++done;
    if (k % 50 == 0) {
      std::lock_guard<std::mutex> lock(mu);
      std::fprintf(stderr, "%zu / %zu models\n", k, n);
    }
  });
  std::vector<std::thread> pool;
  const double extract_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::vector<size_t> idx;
  for (size_t i = 0; i < n; ++i)
    if (ok[i]) idx.push_back(i);
  const size_t m = idx.size();
  size_t with_sig = 0, by_dcg = 0;
  std::vector<double> cpu;
  std::map<std::string, int> failures;
  for (size_t a : idx) {
    with_sig += sig[a].ok;
    by_dcg += sig[a].ok && sig[a].method == "dcg";
    if (!sig[a].ok) {
      // Grouped by the message without its figures.
      std::string why;
      for (char c : sig[a].method)
        if (!std::isdigit(static_cast<unsigned char>(c)) && c != '.') why += c;
      ++failures[why];
    }
    cpu.push_back(sig[a].cpu);
  }
  std::sort(cpu.begin(), cpu.end());

  // Scalar scales: standard deviation over the models with a signature.
  std::array<double, kScalars> sd{};
  for (int k = 0; k < kScalars; ++k) {
    double s = 0, s2 = 0;
    int c = 0;
    for (size_t a : idx) {
      if (!sig[a].ok) continue;
      s += sig[a].value.scalars[k];
      s2 += sig[a].value.scalars[k] * sig[a].value.scalars[k];
      ++c;
    }
    const double mean = c ? s / c : 0;
    sd[k] = c > 1 ? std::sqrt(std::max(0.0, s2 / c - mean * mean)) : 1;
    if (!(sd[k] > 0)) sd[k] = 1;
  }
  std::vector<double> lfd_d(m * m, 0), hist_d(m * m, -1), scal_d(m * m, -1);
  {
    std::atomic<size_t> next_row{0};
    pool.clear();
    for (int t = 0; t < threads; ++t) {
      pool.emplace_back([&] {
        for (size_t a = next_row++; a < m; a = next_row++) {
          for (size_t b = a + 1; b < m; ++b) {
            lfd_d[a * m + b] = lfd_d[b * m + a] =
                lfd::ModelDistance(desc[idx[a]].data(), desc[idx[b]].data());
            if (!sig[idx[a]].ok || !sig[idx[b]].ok) continue;
            const skeleton::SkeletonSignature& x = sig[idx[a]].value;
            const skeleton::SkeletonSignature& y = sig[idx[b]].value;
            double h = 0, s = 0;
            for (int k = 0; k < kBins; ++k) h += std::abs(x.d2[k] - y.d2[k]);
            for (int k = 0; k < kScalars; ++k) s += std::abs(x.scalars[k] - y.scalars[k]) / sd[k];
            hist_d[a * m + b] = hist_d[b * m + a] = h;
            scal_d[a * m + b] = scal_d[b * m + a] = s / kScalars;
          }
        }
      });
    }
    for (auto& th : pool) th.join();
  }
  std::vector<double> lv, hv, sv;
  for (size_t a = 0; a < m; ++a)
    for (size_t b = a + 1; b < m; ++b) {
      lv.push_back(lfd_d[a * m + b]);
      if (hist_d[a * m + b] >= 0) {
        hv.push_back(hist_d[a * m + b]);
        sv.push_back(scal_d[a * m + b]);
      }
    }
  const double lfd_med = Median(lv), hist_med = Median(hv), scal_med = Median(sv);

  std::map<std::string, size_t> class_size;
  for (size_t a : idx) ++class_size[rows[a].cls];
  std::vector<size_t> queries;
  for (size_t q = 0; q < m; ++q) {
    const std::string& cls = rows[idx[q]].cls;
    if (cls != "misc" && class_size[cls] >= 2) queries.push_back(q);
  }
  // Per-query measures of the rankings rank(q, &order) puts in `order` (every model but
  // q), on `threads` workers.
  const auto score_rankings = [&](const std::function<void(size_t, std::vector<size_t>*)>& rank) {
    std::vector<eval::Measures> out(queries.size());
    std::atomic<size_t> next_q{0};
    std::vector<std::thread> workers;
    for (int t = 0; t < threads; ++t) {
      workers.emplace_back([&] {
        std::vector<size_t> order;
        std::vector<bool> rel;
        for (size_t qi = next_q++; qi < queries.size(); qi = next_q++) {
          const size_t q = queries[qi];
          order.clear();
          rank(q, &order);
          rel.clear();
          for (size_t b : order) rel.push_back(rows[idx[b]].cls == rows[idx[q]].cls);
          out[qi] = eval::ScoreRanking(rel, class_size[rows[idx[q]].cls] - 1);
        }
      });
    }
    for (auto& th : workers) th.join();
    return out;
  };
  // Per-query measures for a weighting (w_lfd, w_hist, w_scal), distances over medians;
  // a pair without signatures takes each signature term at its median (1).
  const auto score = [&](double wl, double wh, double ws) {
    return score_rankings([&](size_t q, std::vector<size_t>* order) {
      std::vector<double> d(m);
      for (size_t b = 0; b < m; ++b) {
        const double h = hist_d[q * m + b] >= 0 ? hist_d[q * m + b] / hist_med : 1.0;
        const double s = scal_d[q * m + b] >= 0 ? scal_d[q * m + b] / scal_med : 1.0;
        d[b] = wl * lfd_d[q * m + b] / lfd_med + wh * h + ws * s;
      }
      for (size_t b = 0; b < m; ++b)
        if (b != q) order->push_back(b);
      std::stable_sort(order->begin(), order->end(), [&](size_t x, size_t y) { return d[x] < d[y]; });
    });
  };
  const auto mean_of = [&](const std::vector<eval::Measures>& v, const std::vector<size_t>& which) {
    std::vector<eval::Measures> sel;
    for (size_t i : which) sel.push_back(v[i]);
    return eval::Mean(sel);
  };
  std::vector<size_t> all_q(queries.size());
  std::iota(all_q.begin(), all_q.end(), 0);

  std::printf("models %zu (of %zu), queries %zu, with a skeleton signature %zu (%zu by the DCG); "
              "%.1f s wall (%d threads); skeleton CPU per model median %.3f s, max %.3f s\n",
              m, n, queries.size(), with_sig, by_dcg, extract_s, threads,
              cpu.empty() ? 0 : cpu[cpu.size() / 2], cpu.empty() ? 0 : cpu.back());
  for (const auto& [why, count] : failures) std::printf("  no signature (%d): %s\n", count, why.c_str());

  const std::vector<double> w_grid = {0, 0.05, 0.1, 0.15, 0.2, 0.3, 0.5, 0.75, 1.0};
  const std::vector<double> beta_grid = {0, 0.5, 1, 2};
  struct Config {
    double w, beta;
    std::vector<eval::Measures> per_query;
  };
  std::vector<Config> configs;
  for (double w : w_grid) {
    for (double beta : beta_grid) {
      if (w == 0 && beta != 0) continue;  // the LightField distance alone, once
      // w splits between the histogram and the scalars as 1 : beta.
      configs.push_back({w, beta, score(1.0, w / (1 + beta), w * beta / (1 + beta))});
    }
  }
  const auto print = [&](const char* label, const eval::Measures& s) {
    std::printf("| %s | %.3f | %.3f | %.3f | %.3f | %.3f |\n", label, s.nn, s.ft, s.st, s.e, s.dcg);
  };
  std::printf("\n| weighting (all queries) | NN | FT | ST | E | DCG |\n| --- | --- | --- | --- | --- | --- |\n");
  for (const Config& c : configs) {
    char label[96];
    std::snprintf(label, sizeof label, "LightField + %.2f x skeleton (histogram : scalars = 1 : %.1f)", c.w, c.beta);
    print(label, mean_of(c.per_query, all_q));
  }
  {
    char label[96];
    for (double beta : {0.0, 1.0, 1e9}) {
      const auto alone = score(0.0, 1.0 / (1 + beta), beta / (1 + beta));
      std::snprintf(label, sizeof label, "skeleton signature alone (histogram : scalars = 1 : %g)", beta);
      print(label, mean_of(alone, all_q));
    }
  }
  // k-fold cross-validation over the queries (a fixed shuffle): each fold's queries get
  // the measures of the configuration with the best DCG on the other folds' queries.
  std::vector<size_t> perm = all_q;
  std::mt19937_64 rng(7);
  std::shuffle(perm.begin(), perm.end(), rng);
  const auto cross_validate = [&](const std::vector<Config>& grid, std::vector<std::string>* chosen) {
    std::vector<eval::Measures> cv(queries.size());
    for (int f = 0; f < folds; ++f) {
      std::vector<size_t> train, test;
      for (size_t i = 0; i < perm.size(); ++i)
        (static_cast<int>(i % folds) == f ? test : train).push_back(perm[i]);
      size_t best = 0;
      double best_dcg = -1;
      for (size_t c = 0; c < grid.size(); ++c) {
        const double dcg = mean_of(grid[c].per_query, train).dcg;
        if (dcg > best_dcg + 1e-12) {
          best_dcg = dcg;
          best = c;
        }
      }
      char buf[64];
      std::snprintf(buf, sizeof buf, "w %.2f beta %.1f", grid[best].w, grid[best].beta);
      chosen->push_back(buf);
      for (size_t i : test) cv[i] = grid[best].per_query[i];
    }
    return cv;
  };
  // Paired by query against the LightField alone: the mean DCG difference and its
  // standard error.
  const auto paired_difference = [&](const std::vector<eval::Measures>& cv, double* se) {
    double sum = 0, sum2 = 0;
    for (size_t i = 0; i < cv.size(); ++i) {
      const double d = cv[i].dcg - configs[0].per_query[i].dcg;
      sum += d;
      sum2 += d * d;
    }
    const double k = static_cast<double>(cv.size());
    const double mean = sum / k;
    *se = k > 1 ? std::sqrt(std::max(0.0, (sum2 / k - mean * mean) / (k - 1))) : 0;
    return mean;
  };
  std::vector<std::string> chosen;
  const std::vector<eval::Measures> cv = cross_validate(configs, &chosen);
  std::printf("\n%d-fold cross-validation, chosen per fold:", folds);
  for (const std::string& c : chosen) std::printf(" [%s]", c.c_str());
  std::printf("\n");
  print("cross-validated combination", eval::Mean(cv));
  print("LightField alone", mean_of(configs[0].per_query, all_q));
  {
    double se = 0;
    const double mean = paired_difference(cv, &se);
    std::printf("DCG difference, cross-validated - LightField alone, paired by query: %+.4f "
                "(standard error %.4f, %zu queries)\n",
                mean, se, cv.size());
  }
  // The served form (lightbone-gateway, SearchRequest.skeleton_weight): the LightField
  // ranking's top `depth` hits re-ranked by skeleton::CombinedDistances, whose medians
  // and scales come from those hits alone; the rest keep their LightField order. Scored
  // over the same grid and cross-validated the same way.
  {
    const auto rerank_score = [&](size_t depth, double w, double beta) {
      return score_rankings([&](size_t q, std::vector<size_t>* order) {
        for (size_t b = 0; b < m; ++b)
          if (b != q) order->push_back(b);
        std::stable_sort(order->begin(), order->end(), [&](size_t x, size_t y) {
          return lfd_d[q * m + x] < lfd_d[q * m + y];
        });
        if (!sig[idx[q]].ok || !(w > 0)) return;
        const size_t top = std::min(depth, order->size());
        std::vector<skeleton::RankCandidate> cand;
        for (size_t i = 0; i < top; ++i) {
          const Signature& c = sig[idx[(*order)[i]]];
          cand.push_back({lfd_d[q * m + (*order)[i]], c.ok ? &c.value : nullptr});
        }
        const std::vector<skeleton::CombinedDistance> cd =
            skeleton::CombinedDistances(sig[idx[q]].value, cand, {w, beta});
        std::vector<size_t> pos(top);
        std::iota(pos.begin(), pos.end(), 0);
        std::stable_sort(pos.begin(), pos.end(),
                         [&](size_t x, size_t y) { return cd[x].combined < cd[y].combined; });
        std::vector<size_t> head(top);
        for (size_t i = 0; i < top; ++i) head[i] = (*order)[pos[i]];
        std::copy(head.begin(), head.end(), order->begin());
      });
    };
    for (size_t depth : {20, 50, 100, 200}) {
      std::vector<Config> rc;
      for (double w : w_grid)
        for (double beta : beta_grid)
          if (w > 0 || beta == 0) rc.push_back({w, beta, rerank_score(depth, w, beta)});
      std::vector<std::string> rchosen;
      const std::vector<eval::Measures> rcv = cross_validate(rc, &rchosen);
      std::printf("\nre-ranking the LightField top %zu (served form); chosen per fold:", depth);
      for (const std::string& c : rchosen) std::printf(" [%s]", c.c_str());
      std::printf("\n");
      print("cross-validated re-ranking", eval::Mean(rcv));
      for (const Config& c : rc) {
        if (!(c.w == 0.2 && c.beta == 2) && !(c.w == 0.3 && c.beta == 2) && !(c.w == 0.15 && c.beta == 2)) continue;
        char label[96];
        std::snprintf(label, sizeof label, "re-ranked, w %.2f beta %.1f (all queries)", c.w, c.beta);
        print(label, mean_of(c.per_query, all_q));
      }
      double se = 0;
      const double mean = paired_difference(rcv, &se);
      std::printf("DCG difference, cross-validated re-ranking - LightField alone: %+.4f "
                  "(standard error %.4f)\n", mean, se);
    }
  }
  if (per_class) {
    std::map<std::string, std::vector<size_t>> by_class;
    for (size_t i = 0; i < queries.size(); ++i) by_class[rows[idx[queries[i]]].cls].push_back(i);
    std::printf("\nper class (DCG: LightField alone -> cross-validated)\n");
    for (const auto& [cls, which] : by_class) {
      std::vector<eval::Measures> c;
      for (size_t i : which) c.push_back(cv[i]);
      std::printf("  %-20s %3zu  %.3f -> %.3f\n", cls.c_str(), which.size(),
                  mean_of(configs[0].per_query, which).dcg, eval::Mean(c).dcg);
    }
  }
  return 0;
}
