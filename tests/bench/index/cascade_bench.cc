// CascadeIndex vs FlatIndex on real LightField descriptors: the furniture-dev catalogue
// (every model of /work/shared/data/furniture-dev.tsv, extracted with lightbone_lfd at
// start-up, ~20 s of CPU; cached in $TMPDIR/lightbone_cascade_bench.bin between runs).
// Indexes larger than the catalogue are filled with replicas: a random real descriptor
// whose 45 coefficient bytes each get an independent uniform offset in [-4, 4] (BM_Recall
// also [-32, 32]; clamped;
// padding stays 0). Replicas cluster around their base model, so at 10k a query's
// exhaustive top 10 are mostly replicas of its nearest real models.
//
//   build-x/bin/lightbone-bench-cascade [--benchmark_filter=...]
//
// BM_Search*: SearchModel latency on 1 or 2 threads (query: a real model, excluded from the
// index). BM_Recall: recall@10 of the cascade against FlatIndex's exhaustive ranking
// (by distance: a hit tying the k-th exhaustive distance counts) and the fraction of
// candidates kept after each of stages 1-4, averaged over the queries.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <tuple>
#include <vector>

#include "common/index/cascade_index.h"
#include "common/index/flat_index.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/match.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"

namespace lightbone::index {
namespace {

using lfd::kDescriptorBytes;
using lfd::kImageStride;

std::string SourceDir() { return LIGHTBONE_SOURCE_DIR; }

std::string Env(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

// The real descriptors, one kDescriptorBytes block each.
const std::vector<std::vector<uint8_t>>& Real() {
  static const std::vector<std::vector<uint8_t>> real = [] {
    std::vector<std::vector<uint8_t>> out;
    const std::string cache =
        (std::filesystem::temp_directory_path() / "lightbone_cascade_bench.bin").string();
    std::ifstream in(cache, std::ios::binary);
    if (in) {
      std::vector<uint8_t> d(kDescriptorBytes);
      while (in.read(reinterpret_cast<char*>(d.data()), kDescriptorBytes)) out.push_back(d);
      if (!out.empty()) return out;
    }
    const std::string data = Env("LIGHTBONE_DATA", SourceDir() + "/data");
    const std::string tsv_path =
        Env("LIGHTBONE_SHARED", SourceDir() + "/../shared") + "/data/furniture-dev.tsv";
    std::ifstream tsv(tsv_path);
    if (!tsv) {
      std::fprintf(stderr, "cannot read %s\n", tsv_path.c_str());
      std::abort();
    }
    std::string line;
    std::getline(tsv, line);
    auto renderer = render::ThreadRenderer();
    if (!renderer.ok()) std::abort();
    size_t failed = 0;
    while (std::getline(tsv, line)) {
      std::stringstream ss(line);
      std::string field, model;
      for (int i = 0; i < 4; ++i) std::getline(ss, field, '\t');
      std::getline(ss, model, '\t');
      auto mesh = mesh::LoadMeshFile(data + "/furniture/" + model);
      if (!mesh.ok()) {
        ++failed;
        continue;
      }
      auto d = lfd::ExtractDescriptor(*mesh, *renderer);
      if (!d.ok()) {
        ++failed;
        continue;
      }
      out.push_back(*d);
    }
    std::fprintf(stderr, "extracted %zu real descriptors (%zu failed)\n", out.size(), failed);
    std::ofstream o(cache, std::ios::binary);
    for (const auto& d : out) o.write(reinterpret_cast<const char*>(d.data()), kDescriptorBytes);
    return out;
  }();
  return real;
}

std::vector<uint8_t> Replica(const std::vector<uint8_t>& base, int noise, std::mt19937* rng) {
  std::vector<uint8_t> d = base;
  std::uniform_int_distribution<int> off(-noise, noise);
  for (int rec = 0; rec < lfd::kImages; ++rec) {
    for (int c = 0; c < lfd::kCoefficients; ++c) {
      uint8_t& b = d[rec * kImageStride + c];
      b = static_cast<uint8_t>(std::clamp(int{b} + off(*rng), 0, 255));
    }
  }
  return d;
}

// n models: the real ones first (up to n), then replicas. Ids "m<index>".
struct Corpus {
  std::vector<std::vector<uint8_t>> descriptors;
};
const Corpus& CorpusOf(size_t n, int noise = 4) {
  static std::map<std::pair<size_t, int>, Corpus> cache;
  auto& c = cache[{n, noise}];
  if (c.descriptors.empty()) {
    const auto& real = Real();
    std::mt19937 rng(static_cast<uint32_t>(n));
    for (size_t i = 0; i < n; ++i) {
      c.descriptors.push_back(i < real.size() ? real[i]
                                             : Replica(real[rng() % real.size()], noise, &rng));
    }
  }
  return c;
}

std::string Id(size_t i) { return "m" + std::to_string(i); }

template <typename Index>
const Index& IndexOf(size_t n, size_t floor_factor = 4, int noise = 4) {
  static std::map<std::tuple<size_t, size_t, int>, std::unique_ptr<Index>> cache;
  auto& slot = cache[{n, floor_factor, noise}];
  if (!slot) {
    if constexpr (std::is_same_v<Index, CascadeIndex>) {
      CascadeOptions o;
      o.min_survivors_factor = floor_factor;
      slot = std::make_unique<Index>(o);
    } else {
      slot = std::make_unique<Index>();
    }
    const Corpus& c = CorpusOf(n, noise);
    slot->Reserve(n);
    for (size_t i = 0; i < n; ++i) slot->Add(Id(i), c.descriptors[i].data());
  }
  return *slot;
}

template <typename Index>
void BM_Search(benchmark::State& state) {
  const size_t n = state.range(0);
  const Index& index = IndexOf<Index>(n);
  const Corpus& c = CorpusOf(n);
  SearchOptions options;
  options.k = 10;
  options.threads = static_cast<int>(state.range(1));
  size_t q = 0;
  for (auto _ : state) {
    // Cycle through real models as queries, each excluded from its own search.
    const size_t qi = (q++ * 37) % std::min(n, Real().size());
    options.exclude_ids = {Id(qi)};
    benchmark::DoNotOptimize(index.SearchModel(c.descriptors[qi].data(), options));
  }
  state.counters["bytes/model"] = static_cast<double>(index.MemoryBytes()) / n;
}
BENCHMARK_TEMPLATE(BM_Search, FlatIndex)
    ->ArgNames({"models", "threads"})
    ->Args({1000, 1})
    ->Args({10000, 1})
    ->Args({10000, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();
BENCHMARK_TEMPLATE(BM_Search, CascadeIndex)
    ->ArgNames({"models", "threads"})
    ->Args({1000, 1})
    ->Args({10000, 1})
    ->Args({10000, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// Args: models, queries (real models, spread), floor factor, replica noise (max byte
// offset).
void BM_Recall(benchmark::State& state) {
  const size_t n = state.range(0);
  const size_t queries = std::min<size_t>(state.range(1), std::min(n, Real().size()));
  const size_t floor_factor = state.range(2);
  const int noise = static_cast<int>(state.range(3));
  const CascadeIndex& cascade = IndexOf<CascadeIndex>(n, floor_factor, noise);
  const FlatIndex& flat = IndexOf<FlatIndex>(n, 4, noise);
  const Corpus& c = CorpusOf(n, noise);
  double found = 0, wanted = 0;
  std::array<double, kCascadeRejectStages> kept{};
  std::array<double, 5> ms{};
  for (auto _ : state) {
    for (size_t i = 0; i < queries; ++i) {
      const size_t qi = i * std::min(n, Real().size()) / queries;
      SearchOptions options;
      options.k = 10;
      options.exclude_ids = {Id(qi)};
      options.threads = 1;
      CascadeStats stats;
      const auto got = cascade.SearchModel(c.descriptors[qi].data(), options, &stats);
      const auto want = flat.SearchModel(c.descriptors[qi].data(), options);
      const uint32_t kth = want.back().distance;
      for (const auto& h : got) {
        const size_t mi = std::stoul(h.id.substr(1));
        if (lfd::ModelDistance(c.descriptors[qi].data(), c.descriptors[mi].data()) <= kth) ++found;
      }
      wanted += want.size();
      for (int s = 0; s < 5; ++s) ms[s] += stats.ms[s];
      size_t prev = stats.candidates;
      for (int s = 0; s < kCascadeRejectStages; ++s) {
        kept[s] += static_cast<double>(stats.kept[s]) / prev;
        prev = stats.kept[s];
      }
    }
  }
  state.counters["recall@10"] = found / wanted;
  for (int s = 0; s < kCascadeRejectStages; ++s) {
    state.counters["kept" + std::to_string(s + 1)] = kept[s] / (queries * state.iterations());
  }
  // Mean wall ms per query of stages 1, 2, 3, 4 and 5-6 (default thread count).
  const char* names[5] = {"ms1", "ms2", "ms3", "ms4", "ms56"};
  for (int s = 0; s < 5; ++s) state.counters[names[s]] = ms[s] / (queries * state.iterations());
}
BENCHMARK(BM_Recall)
    ->ArgNames({"models", "queries", "floor", "noise"})
    ->Args({395, 395, 4, 0})
    ->Args({395, 395, 0, 0})
    ->Args({395, 395, 1000, 0})
    ->Args({395, 395, 10, 0})
    ->Args({10000, 40, 4, 4})
    ->Args({10000, 40, 0, 4})
    ->Args({10000, 40, 10, 4})
    ->Args({10000, 40, 4, 32})
    ->Args({10000, 40, 0, 32})
    ->Iterations(1)
    ->Unit(benchmark::kMillisecond);

}  // namespace
}  // namespace lightbone::index

BENCHMARK_MAIN();
