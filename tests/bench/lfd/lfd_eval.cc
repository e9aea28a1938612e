// File: lfd_eval.cc
//
// In-process retrieval quality of the LightField descriptor on a labelled catalogue: reads
// a TSV (header naming at least the columns `class` and `model`; model paths relative to
// --root), extracts every descriptor (--threads workers, one renderer each), computes the
// full distance matrix and prints the Princeton Shape Benchmark measures (common/eval).
// Queries: every model whose class is not "misc" and has at least 2 members, ranked
// against all other models (misc included).
// Usage: lightbone-lfd-eval --tsv furniture-dev.tsv --root data/furniture [--threads 2]
//        [--per-class] [--renderer raster|osmesa]
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <numeric>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "common/eval/psb.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/match.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"
#include "tests/bench/catalogue_models.h"
#include "tests/bench/catalogue_tsv.h"

using namespace lightbone;

namespace {

using Row = bench::CatalogueRow;

}  // namespace

int main(int argc, char** argv) {
  std::string tsv, root = ".";
  int threads = 2;
  bool per_class = false;
  lfd::ExtractOptions extract;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--tsv" && i + 1 < argc) tsv = argv[++i];
    else if (a == "--root" && i + 1 < argc) root = argv[++i];
    else if (a == "--threads" && i + 1 < argc) threads = std::max(1, std::atoi(argv[++i]));
    else if (a == "--per-class") per_class = true;
    else if (a == "--renderer" && i + 1 < argc) {
      auto r = lfd::ParseSilhouetteRenderer(argv[++i]);
      if (!r.ok()) {
        std::fprintf(stderr, "%s\n", std::string(r.status().message()).c_str());
        return 2;
      }
      extract.silhouettes = *r;
    }
    else {
      std::fprintf(stderr, "usage: %s --tsv FILE --root DIR [--threads N] [--per-class] [--renderer raster|osmesa]\n", argv[0]);
      return 2;
    }
  }
  std::vector<Row> rows;
  if (std::string error; !bench::ReadCatalogueTsv(tsv, &rows, &error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  const size_t n = rows.size();
  std::vector<lfd::DescriptorBytes> desc(n);
  std::vector<double> cpu(n, 0);
  std::vector<bool> ok(n, false);
  const auto t0 = std::chrono::steady_clock::now();
  bench::ForEachCatalogueModel(rows, root, threads, [&](size_t i, const mesh::TriangleMesh& m,
                                                        render::Renderer& r) {
    const double c0 = bench::ThreadCpuSeconds();
    auto d = lfd::ExtractDescriptor(m, &r, extract);
    cpu[i] = bench::ThreadCpuSeconds() - c0;
    if (!d.ok()) {
      std::fprintf(stderr, "skip %s: %s\n", rows[i].model.c_str(),
                   std::string(d.status().message()).c_str());
      return;
    }
    desc[i] = std::move(*d);
    ok[i] = true;
  });
  const double extract_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  std::vector<size_t> idx;
  for (size_t i = 0; i < n; ++i)
    if (ok[i]) idx.push_back(i);
  const size_t m = idx.size();
  std::vector<uint32_t> dist(m * m, 0);
  const auto t1 = std::chrono::steady_clock::now();
  std::atomic<size_t> next_row{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      for (size_t a = next_row++; a < m; a = next_row++) {
        for (size_t b = a + 1; b < m; ++b) {
          const uint32_t d = lfd::ModelDistance(desc[idx[a]].data(), desc[idx[b]].data());
          dist[a * m + b] = dist[b * m + a] = d;
        }
      }
    });
  }
  for (auto& th : pool) th.join();
  const double match_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();

  std::map<std::string, size_t> class_size;
  for (size_t a : idx) ++class_size[rows[a].cls];
  std::vector<eval::Measures> all;
  std::map<std::string, std::vector<eval::Measures>> by_class;
  for (size_t qa = 0; qa < m; ++qa) {
    const std::string& cls = rows[idx[qa]].cls;
    if (cls == "misc" || class_size[cls] < 2) continue;
    std::vector<size_t> order;
    for (size_t b = 0; b < m; ++b)
      if (b != qa) order.push_back(b);
    std::stable_sort(order.begin(), order.end(), [&](size_t x, size_t y) {
      return dist[qa * m + x] < dist[qa * m + y];
    });
    std::vector<bool> rel;
    rel.reserve(order.size());
    for (size_t b : order) rel.push_back(rows[idx[b]].cls == cls);
    const eval::Measures s = eval::ScoreRanking(rel, class_size[cls] - 1);
    all.push_back(s);
    by_class[cls].push_back(s);
  }
  const eval::Measures mean = eval::Mean(all);
  std::vector<double> sorted_cpu;
  for (size_t a : idx) sorted_cpu.push_back(cpu[a]);
  std::sort(sorted_cpu.begin(), sorted_cpu.end());
  std::printf("models %zu (of %zu), queries %zu; extraction %.1f s wall (%d threads), CPU per model median %.3f s max %.3f s; %zu pair distances in %.2f s\n",
              m, n, all.size(), extract_s, threads,
              sorted_cpu.empty() ? 0 : sorted_cpu[sorted_cpu.size() / 2],
              sorted_cpu.empty() ? 0 : sorted_cpu.back(), m * (m - 1) / 2, match_s);
  if (per_class) {
    for (const auto& [cls, v] : by_class) {
      const eval::Measures c = eval::Mean(v);
      std::printf("  %-20s %3zu  NN %.3f FT %.3f ST %.3f E %.3f DCG %.3f\n", cls.c_str(), v.size(),
                  c.nn, c.ft, c.st, c.e, c.dcg);
    }
  }
  std::printf("NN %.3f  FT %.3f  ST %.3f  E %.3f  DCG %.3f\n", mean.nn, mean.ft, mean.st, mean.e,
              mean.dcg);
  return 0;
}
