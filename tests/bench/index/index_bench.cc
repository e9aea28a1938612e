// Shard index benchmarks: exhaustive search latency over synthetic descriptors (random
// bytes in the real layout: the cost of ModelDistance does not depend on the values as
// long as 16-bit sums do not saturate, which they do not for these), shard start-up
// (open RocksDB + rebuild the index) for 10k stored models, and bytes per model in memory
// and on disk.
//
//   build-x/bin/lightbone-bench-index [--benchmark_filter=...]
#include <benchmark/benchmark.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <map>
#include <memory>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "common/index/flat_index.h"
#include "common/index/rebuild.h"
#include "common/index/store.h"
#include "common/lfd/layout.h"

namespace lightbone::index {
namespace {

using lfd::kDescriptorBytes;
using lfd::kImageStride;

std::string RandomDescriptor(std::mt19937* rng) {
  std::string d(kDescriptorBytes, '\0');
  for (int rec = 0; rec < lfd::kImages; ++rec) {
    for (int c = 0; c < lfd::kCoefficients; ++c) {
      d[rec * kImageStride + c] = static_cast<char>((*rng)() & 0xff);
    }
  }
  return d;
}

const uint8_t* Bytes(const std::string& s) { return reinterpret_cast<const uint8_t*>(s.data()); }

// One index per size, built once (not timed).
const FlatIndex& IndexOf(size_t n) {
  static std::map<size_t, std::unique_ptr<FlatIndex>> cache;
  auto& slot = cache[n];
  if (!slot) {
    slot = std::make_unique<FlatIndex>();
    std::mt19937 rng(static_cast<uint32_t>(n));
    for (size_t i = 0; i < n; ++i)
      slot->Add("model-" + std::to_string(i), Bytes(RandomDescriptor(&rng)));
  }
  return *slot;
}

void BM_SearchModel(benchmark::State& state) {
  const size_t n = state.range(0);
  const FlatIndex& index = IndexOf(n);
  std::mt19937 rng(42);
  const std::string query = RandomDescriptor(&rng);
  SearchOptions options;
  options.k = 10;
  options.threads = static_cast<int>(state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(index.SearchModel(Bytes(query), options));
  state.counters["models/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
  state.counters["index_MB"] = static_cast<double>(index.MemoryBytes()) / 1e6;
}
BENCHMARK(BM_SearchModel)
    ->ArgNames({"models", "threads"})
    ->Args({1000, 1})
    ->Args({1000, 2})
    ->Args({10000, 1})
    ->Args({10000, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

void BM_SearchSketch(benchmark::State& state) {
  const size_t n = state.range(0);
  const FlatIndex& index = IndexOf(n);
  std::mt19937 rng(43);
  const std::string sketch = RandomDescriptor(&rng).substr(0, 2 * kImageStride);
  SearchOptions options;
  options.k = 10;
  options.threads = static_cast<int>(state.range(1));
  for (auto _ : state) {
    benchmark::DoNotOptimize(index.SearchSketch(Bytes(sketch), 2, options));
  }
  state.counters["models/s"] =
      benchmark::Counter(static_cast<double>(n), benchmark::Counter::kIsIterationInvariantRate);
}
BENCHMARK(BM_SearchSketch)
    ->ArgNames({"models", "threads"})
    ->Args({10000, 1})
    ->Args({10000, 2})
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

// A store of n models with originals of kOriginalBytes and thumbnails of kThumbBytes
// (random, so incompressible: an upper bound for disk bytes), filled by 8 writers so the
// synced batches commit in groups.
constexpr size_t kOriginalBytes = 20000;
constexpr size_t kThumbBytes = 8000;

std::string FilledStore(size_t n) {
  static std::map<size_t, std::string> made;
  auto it = made.find(n);
  if (it != made.end()) return it->second;
  const std::string dir =
      (std::filesystem::temp_directory_path() /
       ("lightbone_bench_index_" + std::to_string(::getpid()) + "_" + std::to_string(n)))
          .string();
  std::filesystem::remove_all(dir);
  {
    auto store = ShardStore::Open(dir);
    if (!store.ok()) {
      std::fprintf(stderr, "open %s: %s\n", dir.c_str(), store.status().ToString().c_str());
      std::abort();
    }
    std::vector<std::thread> writers;
    for (int w = 0; w < 8; ++w) {
      writers.emplace_back([&, w] {
        std::mt19937 rng(1000 + w);
        for (size_t i = w; i < n; i += 8) {
          ModelRecord r;
          r.id = "model-" + std::to_string(i);
          r.meta = std::string(120, 'm');
          r.original.resize(kOriginalBytes);
          for (auto& c : r.original) c = static_cast<char>(rng());
          r.descriptor = RandomDescriptor(&rng);
          r.descriptor_version = lfd::kDescriptorVersion;
          r.thumbnail.resize(kThumbBytes);
          for (auto& c : r.thumbnail) c = static_cast<char>(rng());
          absl::Status s = (*store)->Put(r, false, nullptr);
          if (!s.ok()) std::abort();
        }
      });
    }
    for (auto& t : writers) t.join();
  }
  // One open replays the WAL into tables; the timed opens then see a settled store.
  { auto store = ShardStore::Open(dir); }
  made[n] = dir;
  std::atexit([] {
    for (const auto& [n, dir] : made) std::filesystem::remove_all(dir);
  });
  return dir;
}

void BM_ShardStartup(benchmark::State& state) {
  const size_t n = state.range(0);
  const std::string dir = FilledStore(n);
  size_t index_bytes = 0, disk_bytes = 0, loaded = 0;
  double open_ms = 0, rebuild_ms = 0;
  for (auto _ : state) {
    const auto t0 = std::chrono::steady_clock::now();
    auto store = ShardStore::Open(dir);
    open_ms +=
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    if (!store.ok()) {
      state.SkipWithError(std::string(store.status().message()).c_str());
      return;
    }
    FlatIndex index;
    auto stats = RebuildIndex(**store, lfd::kDescriptorVersion, &index);
    if (!stats.ok()) {
      state.SkipWithError(std::string(stats.status().message()).c_str());
      return;
    }
    loaded = stats->loaded;
    rebuild_ms += stats->milliseconds;
    state.PauseTiming();
    index_bytes = index.MemoryBytes();
    disk_bytes = (*store)->ApproximateDiskBytes();
    state.ResumeTiming();
  }
  state.counters["models"] = static_cast<double>(loaded);
  state.counters["open_ms"] = open_ms / state.iterations();
  state.counters["rebuild_ms"] = rebuild_ms / state.iterations();
  state.counters["index_B/model"] = static_cast<double>(index_bytes) / loaded;
  state.counters["disk_B/model"] = static_cast<double>(disk_bytes) / loaded;
  state.counters["raw_B/model"] =
      static_cast<double>(kDescriptorBytes + 4 + kOriginalBytes + kThumbBytes + 120);
}
BENCHMARK(BM_ShardStartup)->Arg(10000)->Iterations(3)->Unit(benchmark::kMillisecond)->UseRealTime();

// The store's share of start-up: the descriptor scan alone, without indexing.
void BM_ScanDescriptors(benchmark::State& state) {
  const std::string dir = FilledStore(state.range(0));
  auto store = ShardStore::Open(dir);
  if (!store.ok()) {
    state.SkipWithError(std::string(store.status().message()).c_str());
    return;
  }
  for (auto _ : state) {
    size_t bytes = 0;
    absl::Status s =
        (*store)->ForEachDescriptor([&](const std::string&, uint32_t, std::string_view d) {
          bytes += d.size();
          return absl::OkStatus();
        });
    benchmark::DoNotOptimize(bytes);
  }
}
BENCHMARK(BM_ScanDescriptors)->Arg(10000)->Unit(benchmark::kMillisecond)->UseRealTime();

// Latency of one acknowledged (synced) Put from a single writer.
void BM_StorePutSynced(benchmark::State& state) {
  const std::string dir = (std::filesystem::temp_directory_path() /
                           ("lightbone_bench_put_" + std::to_string(::getpid())))
                              .string();
  std::filesystem::remove_all(dir);
  {
    auto store = ShardStore::Open(dir);
    if (!store.ok()) {
      state.SkipWithError(std::string(store.status().message()).c_str());
      return;
    }
    std::mt19937 rng(5);
    ModelRecord r;
    r.meta = std::string(120, 'm');
    r.original.resize(kOriginalBytes);
    for (auto& c : r.original) c = static_cast<char>(rng());
    r.descriptor = RandomDescriptor(&rng);
    r.descriptor_version = lfd::kDescriptorVersion;
    r.thumbnail.resize(kThumbBytes);
    for (auto& c : r.thumbnail) c = static_cast<char>(rng());
    size_t i = 0;
    for (auto _ : state) {
      r.id = "model-" + std::to_string(i++);
      if (!(*store)->Put(r, false, nullptr).ok()) state.SkipWithError("put failed");
    }
  }
  std::filesystem::remove_all(dir);
}
BENCHMARK(BM_StorePutSynced)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace lightbone::index

BENCHMARK_MAIN();
