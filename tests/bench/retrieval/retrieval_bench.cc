// lightbone-bench-retrieval: retrieval at catalogue scale (issue 3, item 2).
//
// Builds a catalogue of --models N descriptors grown from real ones (catalogue.h says
// how), then measures
//  - in-process, one shard's index (FlatIndex: exhaustive; CascadeIndex: sec. 3.2) on one
//    thread and on all threads: latency and CPU per 3D query (by a stored model) and per
//    sketch query (two silhouette records of the query model), the index's own memory
//    count and the process's RSS growth per model, and the cascade's recall@10 against
//    the exhaustive ranking;
//  - through the real binaries on loopback, for each shard count of --shards: S
//    lightbone-shard processes, each over its own RocksDB written directly with
//    ShardStore (placement as the gateway's, ShardForId), behind one lightbone-gateway:
//    start-up of the shards (spawn to health SERVING, and each shard's own startup_ms),
//    shard RSS growth per model, p50/p99 latency of SearchRequest.model_id queries one at
//    a time and queries per second under --clients concurrent clients, shard CPU per
//    query, recall@10 of the gateway's answers against in-process exhaustive search (and
//    with SearchRequest.exhaustive, which a shard may or may not honour yet: the JSON says
//    what it returned), and a few queries by mesh file (through lightbone-descriptor).
// Never run by ctest. Progress on stderr; with --json one JSON object on stdout.
//
//   lightbone-bench-retrieval --models 100000 --shards 1,2,4 --queries 20 --json
//
// Catalogue files: --data DIR (default <source>/data/bench, gitignored) holds the real-set
// cache and the shards' RocksDBs (<DIR>/cat-N<N>-seed<s>-noise<a>-S<S>/shard<k>); a complete
// catalogue is reused by later runs; --keep_stores=false deletes each after use.
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <memory>
#include <mutex>
#include <numeric>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <malloc.h>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/strings/str_split.h"
#include "common/index/cascade_index.h"
#include "common/index/flat_index.h"
#include "common/index/store.h"
#include "common/lfd/match.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "grpcpp/grpcpp.h"
#include "lightbone/v1/common.pb.h"
#include "lightbone/v1/gateway.grpc.pb.h"
#include "lightbone/v1/shard.grpc.pb.h"
#include "nlohmann/json.hpp"
#include "services/gateway/routing.h"
#include "tests/bench/retrieval/catalogue.h"

extern char** environ;

ABSL_FLAG(size_t, models, 10000, "Catalogue size N.");
ABSL_FLAG(std::string, shards, "1,2,4",
          "Shard counts to run the stack with, comma-separated (empty: no stack run).");
ABSL_FLAG(size_t, queries, 20, "Queries by stored model per measurement (real models, spread).");
ABSL_FLAG(size_t, single_thread_queries, 0,
          "In-process one-thread queries (0: --queries); fewer keeps 1M runs short.");
ABSL_FLAG(bool, json, false, "Print one JSON object on stdout.");
ABSL_FLAG(std::string, index, "flat,cascade", "Index kinds, comma-separated: flat, cascade.");
ABSL_FLAG(int, clients, 4, "Concurrent clients for the throughput measurement.");
ABSL_FLAG(int, threads, 0, "Threads of the in-process 'all threads' search (0: hardware).");
ABSL_FLAG(int, shard_search_threads, 0, "lightbone-shard --search_threads (0: hardware).");
ABSL_FLAG(std::string, data, "", "Catalogue folder (default <source>/data/bench).");
ABSL_FLAG(int, base_port, 53100,
          "Gateway port; descriptor +1, shards +2.., an empty shard for the RSS baseline +20.");
ABSL_FLAG(uint64_t, seed, 1, "Seed of the synthetic catalogue.");
ABSL_FLAG(int, noise, 20,
          "Median per-coefficient noise amplitude of synthetic models (+-bytes; each model's "
          "amplitude is log-uniform in [noise/2, 2 noise]).");
ABSL_FLAG(int, variants, 8, "Transformed re-extracted copies per real mesh.");
ABSL_FLAG(int, extract_threads, 2, "Threads extracting the real set (first run only).");
ABSL_FLAG(int, write_threads, 16, "Threads writing the shards' stores (synced puts group-commit).");
ABSL_FLAG(bool, inprocess, true, "Run the in-process measurements.");
ABSL_FLAG(size_t, mesh_queries, 5, "Queries by mesh file through the stack (0: none, no descriptor).");
ABSL_FLAG(bool, exhaustive_queries, true,
          "Also query the cascade stack with SearchRequest.exhaustive and score it.");
ABSL_FLAG(bool, keep_stores, true, "Keep the shards' stores for later runs.");
ABSL_FLAG(std::string, bin, "", "Folder of lightbone-shard/-gateway/-descriptor (default: this binary's).");
ABSL_FLAG(std::string, descriptor_binary, "",
          "lightbone-descriptor to run for mesh queries (default: --bin's).");
ABSL_FLAG(size_t, distance_queries, 40, "Queries of the distance-distribution statistics.");
ABSL_FLAG(std::string, real_data, "", "Repository data folder (default <source>/data or $LIGHTBONE_DATA).");
ABSL_FLAG(std::string, tsv, "", "furniture-dev.tsv (default <source>/../shared/data/... or $LIGHTBONE_SHARED).");

namespace lightbone::bench {
namespace {

using lfd::kDescriptorBytes;
using lfd::kImageStride;
using json = nlohmann::json;
using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

double ProcessCpuS() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

std::string Env(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

// Resident set of a process, bytes (VmRSS of /proc/<pid>/status).
double RssBytes(pid_t pid) {
  std::ifstream in(pid == 0 ? "/proc/self/status" : absl::StrCat("/proc/", pid, "/status"));
  std::string line;
  while (std::getline(in, line)) {
    if (line.rfind("VmRSS:", 0) == 0) return std::atof(line.c_str() + 6) * 1024;
  }
  return 0;
}

// User + system CPU seconds of a process (all its threads).
double CpuSeconds(pid_t pid) {
  std::ifstream in(absl::StrCat("/proc/", pid, "/stat"));
  std::string s((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t close = s.rfind(')');
  if (close == std::string::npos) return 0;
  std::vector<std::string> f = absl::StrSplit(s.substr(close + 2), ' ');
  // After "pid (comm) ": field 3 is f[0]; utime = field 14, stime = field 15.
  if (f.size() < 13) return 0;
  return (std::atof(f[11].c_str()) + std::atof(f[12].c_str())) / sysconf(_SC_CLK_TCK);
}

std::string Uptime() {
  std::ifstream in("/proc/loadavg");
  std::string s;
  std::getline(in, s);
  return s;
}

json Latency(std::vector<double> ms) { return Summary(std::move(ms)); }

std::vector<std::string> SplitList(const std::string& s) {
  std::vector<std::string> out;
  for (absl::string_view p : absl::StrSplit(s, ',', absl::SkipWhitespace())) out.emplace_back(p);
  return out;
}

// -------------------------------------------------------------------------- queries

struct Query {
  size_t index;                    // catalogue index (a real original)
  std::vector<uint8_t> descriptor;
  std::string mesh_path;           // the file, for mesh queries ("" for CGAL ones kept too)
};

// Q real originals spread over the real set (furniture and CGAL alike).
std::vector<Query> PickQueries(const Catalogue& cat, size_t q, const std::string& data_dir) {
  const RealSet& real = cat.real();
  std::vector<size_t> originals;
  for (size_t i = 0; i < real.size() && i < cat.size(); ++i) {
    if (real.variant[i] == 0) originals.push_back(i);
  }
  q = std::min(q, originals.size());
  std::vector<Query> out;
  for (size_t k = 0; k < q; ++k) {
    Query query;
    query.index = originals[k * originals.size() / q];
    query.descriptor.resize(kDescriptorBytes);
    cat.Fill(query.index, query.descriptor.data());
    const std::string& name = real.names[query.index];
    const std::string file = name.substr(0, name.rfind('#'));
    if (file.rfind("furniture:", 0) == 0) {
      query.mesh_path = data_dir + "/furniture/" + file.substr(10);
    } else if (file.rfind("cgal:", 0) == 0) {
      query.mesh_path = data_dir + "/cgal/meshes/" + file.substr(5);
    }
    out.push_back(std::move(query));
  }
  return out;
}

// Top-k ids and distances (ascending) of one query.
struct Ranking {
  std::vector<std::string> ids;
  std::vector<uint32_t> distances;
};

// recall@k of `got` against `truth` (exhaustive): a hit counts when it is in the exhaustive
// top k, or when its reported distance is <= the exhaustive k-th distance (a tie; a
// cascade distance is never below the true one).
double Recall(const Ranking& got, const Ranking& truth, size_t k) {
  if (truth.ids.empty()) return 1;
  const size_t want = std::min(k, truth.ids.size());
  const std::set<std::string> top(truth.ids.begin(), truth.ids.begin() + want);
  const uint32_t kth = truth.distances[want - 1];
  size_t found = 0;
  for (size_t i = 0; i < got.ids.size() && i < want; ++i) {
    if (top.count(got.ids[i]) > 0 || got.distances[i] <= kth) ++found;
  }
  return static_cast<double>(found) / want;
}

bool SameRanking(const Ranking& a, const Ranking& b) {
  return a.ids == b.ids && a.distances == b.distances;
}

Ranking FromHits(const std::vector<index::SearchHit>& hits) {
  Ranking r;
  for (const auto& h : hits) {
    r.ids.push_back(h.id);
    r.distances.push_back(h.distance);
  }
  return r;
}

// ------------------------------------------------------------------------ in-process

std::unique_ptr<index::ShardIndex> MakeIndex(const std::string& kind) {
  if (kind == "cascade") return std::make_unique<index::CascadeIndex>();
  return std::make_unique<index::FlatIndex>();
}

// Fills `index` with the whole catalogue, generating descriptors in parallel chunks.
constexpr size_t kChunk = 4096;

// `buf`: kChunk * kDescriptorBytes bytes of scratch (allocated by the caller before its
// RSS baseline).
double FillIndex(const Catalogue& cat, index::ShardIndex* idx, int threads, std::vector<uint8_t>& buf) {
  const auto t0 = Clock::now();
  idx->Reserve(cat.size());
  for (size_t base = 0; base < cat.size(); base += kChunk) {
    const size_t n = std::min(kChunk, cat.size() - base);
    std::atomic<size_t> next{0};
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; ++t) {
      pool.emplace_back([&] {
        for (size_t i; (i = next.fetch_add(1)) < n;) cat.Fill(base + i, buf.data() + i * kDescriptorBytes);
      });
    }
    for (auto& th : pool) th.join();
    for (size_t i = 0; i < n; ++i) idx->Add(Catalogue::Id(base + i), buf.data() + i * kDescriptorBytes);
  }
  return MsSince(t0);
}

struct InProcessResult {
  json j;
  std::vector<Ranking> rankings;  // all-threads 3D queries, in query order
  std::vector<Ranking> novel;     // the same with the query's whole family excluded
};

// Per query: the ids of every model of its family (its mesh's real copies and all their
// synthetic descendants). Excluding them makes the query a shape the catalogue does not
// hold, whose top 10 are other shapes: a harder test of the cascade than the near copies.
std::vector<absl::flat_hash_set<std::string>> FamilyIds(const Catalogue& cat, const std::vector<Query>& queries) {
  const RealSet& real = cat.real();
  std::vector<absl::flat_hash_set<std::string>> out(queries.size());
  absl::flat_hash_map<uint32_t, std::vector<size_t>> by_family;
  for (size_t q = 0; q < queries.size(); ++q) by_family[real.family[queries[q].index]].push_back(q);
  for (size_t i = 0; i < cat.size(); ++i) {
    auto it = by_family.find(real.family[cat.Parent(i)]);
    if (it == by_family.end()) continue;
    for (size_t q : it->second) out[q].insert(Catalogue::Id(i));
  }
  return out;
}

InProcessResult RunInProcess(const Catalogue& cat, const std::string& kind,
                             const std::vector<Query>& queries, size_t single_queries,
                             int all_threads,
                             const std::vector<absl::flat_hash_set<std::string>>& families) {
  std::vector<uint8_t> buf(kChunk * kDescriptorBytes, 1);
  malloc_trim(0);
  const double rss0 = RssBytes(0);
  auto idx = MakeIndex(kind);
  std::fprintf(stderr, "in-process %s: filling %zu models\n", kind.c_str(), cat.size());
  const double fill_ms = FillIndex(cat, idx.get(), all_threads, buf);
  const double rss1 = RssBytes(0);
  InProcessResult out;
  json& j = out.j;
  j["index"] = kind;
  j["fill_ms"] = fill_ms;
  j["index_bytes_per_model"] = static_cast<double>(idx->MemoryBytes()) / cat.size();
  j["rss_bytes_per_model"] = (rss1 - rss0) / cat.size();

  index::SearchOptions options;
  options.k = 10;
  // One thread.
  {
    std::vector<double> wall, cpu;
    options.threads = 1;
    for (size_t q = 0; q < std::min(single_queries, queries.size()); ++q) {
      options.exclude_ids = {Catalogue::Id(queries[q].index)};
      const double c0 = ProcessCpuS();
      const auto t0 = Clock::now();
      auto hits = idx->SearchModel(queries[q].descriptor.data(), options);
      wall.push_back(MsSince(t0));
      cpu.push_back((ProcessCpuS() - c0) * 1e3);
    }
    j["one_thread"] = {{"wall_ms", Latency(wall)}, {"cpu_ms", Latency(cpu)}};
    std::fprintf(stderr, "  %s one thread: p50 %.1f ms wall, %.1f ms CPU\n", kind.c_str(),
                 j["one_thread"]["wall_ms"]["p50"].get<double>(),
                 j["one_thread"]["cpu_ms"]["p50"].get<double>());
  }
  // All threads (the rankings are kept for recall).
  {
    std::vector<double> wall, cpu;
    options.threads = all_threads;
    for (const Query& q : queries) {
      options.exclude_ids = {Catalogue::Id(q.index)};
      const double c0 = ProcessCpuS();
      const auto t0 = Clock::now();
      auto hits = idx->SearchModel(q.descriptor.data(), options);
      wall.push_back(MsSince(t0));
      cpu.push_back((ProcessCpuS() - c0) * 1e3);
      out.rankings.push_back(FromHits(hits));
    }
    j["all_threads"] = {{"threads", all_threads}, {"wall_ms", Latency(wall)}, {"cpu_ms", Latency(cpu)}};
    std::fprintf(stderr, "  %s %d threads: p50 %.1f ms wall, %.1f ms CPU\n", kind.c_str(), all_threads,
                 j["all_threads"]["wall_ms"]["p50"].get<double>(),
                 j["all_threads"]["cpu_ms"]["p50"].get<double>());
  }
  // All threads, the query's family excluded.
  {
    std::vector<double> wall, excluded;
    options.threads = all_threads;
    for (size_t q = 0; q < queries.size(); ++q) {
      options.exclude_ids = families[q];
      excluded.push_back(static_cast<double>(families[q].size()));
      const auto t0 = Clock::now();
      auto hits = idx->SearchModel(queries[q].descriptor.data(), options);
      wall.push_back(MsSince(t0));
      out.novel.push_back(FromHits(hits));
    }
    j["family_excluded"] = {{"wall_ms", Latency(wall)}, {"excluded_per_query", Summary(excluded)}};
  }
  // Sketch: two silhouette records of the query model (light field 0, views 0 and 5), one
  // thread. The same search runs for either index (exhaustive over the 8-bit records).
  {
    std::vector<double> wall, cpu;
    options.threads = 1;
    options.exclude_ids.clear();
    for (size_t q = 0; q < std::min(single_queries, queries.size()); ++q) {
      std::vector<uint8_t> sketch(2 * kImageStride);
      std::memcpy(sketch.data(), queries[q].descriptor.data(), kImageStride);
      std::memcpy(sketch.data() + kImageStride, queries[q].descriptor.data() + 5 * kImageStride,
                  kImageStride);
      const double c0 = ProcessCpuS();
      const auto t0 = Clock::now();
      auto hits = idx->SearchSketch(sketch.data(), 2, options);
      wall.push_back(MsSince(t0));
      cpu.push_back((ProcessCpuS() - c0) * 1e3);
    }
    j["sketch_one_thread"] = {{"images", 2}, {"wall_ms", Latency(wall)}, {"cpu_ms", Latency(cpu)}};
  }
  idx.reset();
  malloc_trim(0);
  return out;
}

// -------------------------------------------------------------------- processes

struct Process {
  pid_t pid = -1;
  std::string name;
  Clock::time_point started;
};

Process Spawn(const std::string& binary, const std::vector<std::string>& args, const std::string& log) {
  std::vector<std::string> argv_s = {binary};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  posix_spawn_file_actions_addopen(&fa, 2, log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
  Process p;
  p.name = std::filesystem::path(binary).filename().string();
  p.started = Clock::now();
  if (posix_spawn(&p.pid, binary.c_str(), &fa, nullptr, argv.data(), environ) != 0) p.pid = -1;
  posix_spawn_file_actions_destroy(&fa);
  return p;
}

void Stop(Process* p) {
  if (p->pid <= 0) return;
  kill(p->pid, SIGTERM);
  for (int i = 0; i < 200; ++i) {
    int status;
    if (waitpid(p->pid, &status, WNOHANG) == p->pid) {
      p->pid = -1;
      return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  kill(p->pid, SIGKILL);
  waitpid(p->pid, nullptr, 0);
  p->pid = -1;
}

std::shared_ptr<grpc::Channel> Channel(int port) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(-1);
  args.SetMaxSendMessageSize(-1);
  // A channel per client, not shared subchannels: each client is its own connection.
  args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
  return grpc::CreateCustomChannel(absl::StrCat("127.0.0.1:", port), grpc::InsecureChannelCredentials(),
                                   args);
}

// Polls the health service until SERVING; ms from the process's spawn, or -1 on timeout
// or exit.
double WaitServing(const Process& p, int port, double timeout_s) {
  while (std::chrono::duration<double>(Clock::now() - p.started).count() < timeout_s) {
    int status;
    if (waitpid(p.pid, &status, WNOHANG) == p.pid) return -1;
    // A fresh channel each time: a channel whose first connect failed waits out gRPC's
    // reconnect backoff (seconds), which would be counted as start-up time.
    grpc::ChannelArguments args;
    args.SetInt(GRPC_ARG_USE_LOCAL_SUBCHANNEL_POOL, 1);
    args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 10);
    args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 10);
    args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 20);
    auto stub = grpc::health::v1::Health::NewStub(grpc::CreateCustomChannel(
        absl::StrCat("127.0.0.1:", port), grpc::InsecureChannelCredentials(), args));
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::milliseconds(500));
    grpc::health::v1::HealthCheckRequest req;
    grpc::health::v1::HealthCheckResponse resp;
    if (stub->Check(&ctx, req, &resp).ok() &&
        resp.status() == grpc::health::v1::HealthCheckResponse::SERVING) {
      return std::chrono::duration<double, std::milli>(Clock::now() - p.started).count();
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return -1;
}

// ------------------------------------------------------------------------- stores

std::string StoreDir(const std::string& data, const Catalogue& cat, int shards) {
  return absl::StrFormat("%s/cat-N%zu-seed%llu-noise%d-real%zu-S%d", data, cat.size(),
                         static_cast<unsigned long long>(cat.seed()), cat.noise(), cat.real().size(),
                         shards);
}

// Writes the catalogue into `shards` RocksDBs with ShardStore (meta, descriptor; no
// original or thumbnail), unless a previous run completed them (a "complete" marker).
absl::StatusOr<json> WriteStores(const Catalogue& cat, const std::string& dir, int shards, int threads) {
  json j;
  j["dir"] = dir;
  if (std::filesystem::exists(dir + "/complete")) {
    j["reused"] = true;
    return j;
  }
  std::filesystem::remove_all(dir);
  std::filesystem::create_directories(dir);
  std::vector<std::unique_ptr<index::ShardStore>> stores;
  for (int s = 0; s < shards; ++s) {
    auto store = index::ShardStore::Open(absl::StrCat(dir, "/shard", s));
    if (!store.ok()) return store.status();
    stores.push_back(std::move(*store));
  }
  std::fprintf(stderr, "writing %zu models into %d stores (%s)\n", cat.size(), shards, dir.c_str());
  const auto t0 = Clock::now();
  std::atomic<size_t> next{0}, done{0};
  std::atomic<bool> failed{false};
  std::string error;
  std::mutex error_mu;
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      std::vector<uint8_t> d(kDescriptorBytes);
      for (size_t i; !failed && (i = next.fetch_add(1)) < cat.size();) {
        const size_t parent = cat.Fill(i, d.data());
        index::ModelRecord rec;
        rec.id = Catalogue::Id(i);
        const uint32_t owner = gateway::ShardForId(rec.id, shards);
        v1::ModelMeta meta;
        meta.set_id(rec.id);
        meta.set_name(cat.IsReal(i) ? cat.real().names[i]
                                    : absl::StrCat("synthetic of ", Catalogue::Id(parent)));
        meta.set_shard(owner);
        rec.meta = meta.SerializeAsString();
        rec.descriptor.assign(reinterpret_cast<const char*>(d.data()), kDescriptorBytes);
        rec.descriptor_version = lfd::kDescriptorVersion;
        auto s = stores[owner]->Put(rec, true, nullptr);
        if (!s.ok()) {
          std::lock_guard<std::mutex> lock(error_mu);
          error = s.ToString();
          failed = true;
        }
        const size_t n = ++done;
        if (n % 50000 == 0) {
          std::fprintf(stderr, "  %zu / %zu (%.0f s)\n", n, cat.size(), MsSince(t0) / 1e3);
        }
      }
    });
  }
  for (auto& th : pool) th.join();
  if (failed) return absl::InternalError(error);
  uint64_t disk = 0;
  for (auto& s : stores) disk += s->ApproximateDiskBytes();
  stores.clear();
  j["reused"] = false;
  j["write_s"] = MsSince(t0) / 1e3;
  j["disk_bytes_per_model"] = static_cast<double>(disk) / cat.size();
  std::ofstream(dir + "/complete") << cat.size() << "\n";
  std::fprintf(stderr, "  written in %.0f s\n", j["write_s"].get<double>());
  return j;
}

// ------------------------------------------------------------------------- stack

struct GatewayQuery {
  double wall_ms = 0;
  double search_ms = 0, describe_ms = 0;
  bool ok = false;
  std::string error;
  Ranking ranking;
  bool partial = false;
};

GatewayQuery Search(v1::GatewayService::Stub* stub, const v1::SearchRequest& req) {
  GatewayQuery out;
  grpc::ClientContext ctx;
  ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(600));
  v1::SearchResponse resp;
  const auto t0 = Clock::now();
  grpc::Status s = stub->Search(&ctx, req, &resp);
  out.wall_ms = MsSince(t0);
  out.ok = s.ok();
  if (!s.ok()) out.error = s.error_message();
  out.search_ms = resp.search_ms();
  out.describe_ms = resp.describe_ms();
  out.partial = resp.partial();
  for (const auto& h : resp.hits()) {
    out.ranking.ids.push_back(h.id());
    out.ranking.distances.push_back(static_cast<uint32_t>(std::lround(h.distance())));
  }
  return out;
}

v1::SearchRequest ById(const Query& q, bool exhaustive) {
  v1::SearchRequest req;
  req.set_model_id(Catalogue::Id(q.index));
  req.set_k(10);
  req.set_shard_timeout_ms(600000);
  req.set_exhaustive(exhaustive);
  return req;
}

struct Stack {
  std::vector<Process> shards;
  std::vector<int> shard_ports;
  Process gateway, descriptor;
  ~Stack() {
    Stop(&gateway);
    for (auto& s : shards) Stop(&s);
    Stop(&descriptor);
  }
};

double SumCpu(const std::vector<Process>& ps) {
  double s = 0;
  for (const auto& p : ps) s += CpuSeconds(p.pid);
  return s;
}

json RunStack(const Catalogue& cat, int shards, const std::string& kind, const std::string& store_dir,
              const std::vector<Query>& queries, const std::vector<Ranking>* truth,
              const std::string& bin, int base_port, double empty_rss, const std::string& log_dir) {
  json j;
  j["shards"] = shards;
  j["index"] = kind;
  Stack st;
  const int search_threads = absl::GetFlag(FLAGS_shard_search_threads);
  // Start every shard at once (as a restarted cluster would) and time each to SERVING.
  for (int s = 0; s < shards; ++s) {
    const int port = base_port + 2 + s;
    st.shard_ports.push_back(port);
    st.shards.push_back(Spawn(bin + "/lightbone-shard",
                              {absl::StrCat("--addr=127.0.0.1:", port),
                               absl::StrCat("--data_dir=", store_dir, "/shard", s),
                               "--index=" + kind, absl::StrCat("--search_threads=", search_threads)},
                              absl::StrCat(log_dir, "/shard", s, ".log")));
  }
  std::vector<double> ready_ms, startup_ms, rss, index_bytes;
  std::vector<size_t> counts;
  for (int s = 0; s < shards; ++s) {
    const double ms = WaitServing(st.shards[s], st.shard_ports[s], 1800);
    if (ms < 0) {
      j["error"] = absl::StrCat("shard ", s, " did not become SERVING (see ", log_dir, ")");
      return j;
    }
    ready_ms.push_back(ms);
  }
  for (int s = 0; s < shards; ++s) {
    auto stub = v1::ShardService::NewStub(Channel(st.shard_ports[s]));
    grpc::ClientContext ctx;
    v1::ShardStatsRequest req;
    v1::ShardStatsResponse resp;
    if (stub->Stats(&ctx, req, &resp).ok()) {
      startup_ms.push_back(resp.startup_ms());
      index_bytes.push_back(static_cast<double>(resp.index_bytes()));
      counts.push_back(resp.model_count());
    }
    rss.push_back(RssBytes(st.shards[s].pid));
  }
  size_t total = std::accumulate(counts.begin(), counts.end(), size_t{0});
  j["models_indexed"] = total;
  j["startup"] = {{"spawn_to_serving_ms", ready_ms},
                  {"shard_startup_ms", startup_ms},
                  {"note", "all shards started at once on this machine's cores"}};
  double rss_growth = 0, idx = 0;
  for (double r : rss) rss_growth += r - empty_rss;
  for (double b : index_bytes) idx += b;
  j["memory"] = {{"rss_bytes_per_model", total ? rss_growth / total : 0},
                 {"index_bytes_per_model", total ? idx / total : 0},
                 {"shard_rss_bytes", rss},
                 {"empty_shard_rss_bytes", empty_rss}};
  std::fprintf(stderr, "  S=%d %s: shards SERVING after %s ms; RSS %.0f B/model\n", shards, kind.c_str(),
               absl::StrJoin(ready_ms, ",", [](std::string* o, double v) { absl::StrAppend(o, std::lround(v)); }).c_str(),
               total ? rss_growth / total : 0);

  const bool mesh = absl::GetFlag(FLAGS_mesh_queries) > 0;
  if (mesh) {
    const std::string descriptor = absl::GetFlag(FLAGS_descriptor_binary).empty()
                                       ? bin + "/lightbone-descriptor"
                                       : absl::GetFlag(FLAGS_descriptor_binary);
    j["descriptor_binary"] = descriptor;
    st.descriptor = Spawn(descriptor, {absl::StrCat("--addr=127.0.0.1:", base_port + 1)},
                          log_dir + "/descriptor.log");
  }
  std::vector<std::string> addrs;
  for (int p : st.shard_ports) addrs.push_back(absl::StrCat("127.0.0.1:", p));
  st.gateway = Spawn(bin + "/lightbone-gateway",
                     {absl::StrCat("--addr=127.0.0.1:", base_port), "--shards=" + absl::StrJoin(addrs, ","),
                      absl::StrCat("--descriptor=127.0.0.1:", base_port + 1), "--shard_timeout_ms=600000"},
                     log_dir + "/gateway.log");
  if (WaitServing(st.gateway, base_port, 60) < 0 ||
      (mesh && WaitServing(st.descriptor, base_port + 1, 60) < 0)) {
    j["error"] = "gateway or descriptor did not become SERVING (see " + log_dir + ")";
    return j;
  }
  auto stub = v1::GatewayService::NewStub(Channel(base_port));
  Search(stub.get(), ById(queries[0], false));  // warm-up (connections)

  // One client, one query at a time.
  {
    std::vector<double> wall, server;
    std::vector<double> recall;
    size_t agree = 0, failures = 0;
    const double c0 = SumCpu(st.shards);
    for (size_t q = 0; q < queries.size(); ++q) {
      GatewayQuery r = Search(stub.get(), ById(queries[q], false));
      if (!r.ok || r.partial) {
        ++failures;
        if (!r.ok) j["last_error"] = r.error;
        continue;
      }
      wall.push_back(r.wall_ms);
      server.push_back(r.search_ms);
      if (truth != nullptr) {
        recall.push_back(Recall(r.ranking, (*truth)[q], 10));
        if (SameRanking(r.ranking, (*truth)[q])) ++agree;
      }
    }
    const double cpu = SumCpu(st.shards) - c0;
    json seq = {{"wall_ms", Latency(wall)},
                {"gateway_search_ms", Latency(server)},
                {"shard_cpu_ms_per_query", wall.empty() ? 0 : cpu * 1e3 / wall.size()},
                {"failures", failures}};
    if (truth != nullptr) {
      seq["recall_at_10_vs_exhaustive"] = Summary(recall)["mean"];
      seq["identical_to_inprocess_exhaustive"] = agree;
      seq["of"] = recall.size();
    }
    j["by_id_sequential"] = seq;
    std::fprintf(stderr, "  S=%d %s: by id p50 %.1f ms, p99 %.1f ms, shard CPU %.1f ms/query\n", shards,
                 kind.c_str(), seq["wall_ms"]["p50"].get<double>(), seq["wall_ms"]["p99"].get<double>(),
                 seq["shard_cpu_ms_per_query"].get<double>());
  }
  // Exhaustive through the gateway (SearchRequest.exhaustive), cascade only.
  if (kind == "cascade" && absl::GetFlag(FLAGS_exhaustive_queries) && truth != nullptr) {
    std::vector<double> wall, recall;
    size_t agree = 0;
    const double c0 = SumCpu(st.shards);
    for (size_t q = 0; q < queries.size(); ++q) {
      GatewayQuery r = Search(stub.get(), ById(queries[q], true));
      if (!r.ok) continue;
      wall.push_back(r.wall_ms);
      recall.push_back(Recall(r.ranking, (*truth)[q], 10));
      if (SameRanking(r.ranking, (*truth)[q])) ++agree;
    }
    const double cpu = SumCpu(st.shards) - c0;
    j["by_id_exhaustive_flag"] = {
        {"wall_ms", Latency(wall)},
        {"shard_cpu_ms_per_query", wall.empty() ? 0 : cpu * 1e3 / wall.size()},
        {"recall_at_10_vs_inprocess_exhaustive", Summary(recall)["mean"]},
        {"identical_to_inprocess_exhaustive", agree},
        {"of", recall.size()},
        {"note", "the shard honours ShardSearchRequest.exhaustive when its CPU per query is the flat "
                 "index's and the rankings are identical"}};
  }
  // C concurrent clients, each with its own channel, all queries each (round robin start).
  {
    const int clients = std::max(1, absl::GetFlag(FLAGS_clients));
    const size_t per_client = std::max<size_t>(2, queries.size() / clients);
    std::vector<std::vector<double>> lat(clients);
    std::atomic<size_t> failures{0};
    const double c0 = SumCpu(st.shards);
    const auto t0 = Clock::now();
    std::vector<std::thread> pool;
    for (int c = 0; c < clients; ++c) {
      pool.emplace_back([&, c] {
        auto s = v1::GatewayService::NewStub(Channel(base_port));
        for (size_t k = 0; k < per_client; ++k) {
          GatewayQuery r = Search(s.get(), ById(queries[(c * per_client + k) % queries.size()], false));
          if (r.ok && !r.partial) {
            lat[c].push_back(r.wall_ms);
          } else {
            ++failures;
          }
        }
      });
    }
    for (auto& th : pool) th.join();
    const double wall_s = MsSince(t0) / 1e3;
    const double cpu = SumCpu(st.shards) - c0;
    std::vector<double> all;
    for (auto& l : lat) all.insert(all.end(), l.begin(), l.end());
    j["by_id_concurrent"] = {{"clients", clients},
                             {"queries", all.size()},
                             {"failures", failures.load()},
                             {"qps", all.size() / wall_s},
                             {"wall_ms", Latency(all)},
                             {"shard_cpu_ms_per_query", all.empty() ? 0 : cpu * 1e3 / all.size()}};
    std::fprintf(stderr, "  S=%d %s: %d clients %.2f queries/s\n", shards, kind.c_str(), clients,
                 all.size() / wall_s);
  }
  // By mesh file (described by lightbone-descriptor, then the same fan-out).
  if (mesh) {
    std::vector<double> wall, describe, search;
    size_t sent = 0;
    for (size_t q = 0; q < queries.size() && sent < absl::GetFlag(FLAGS_mesh_queries); ++q) {
      std::ifstream in(queries[q].mesh_path, std::ios::binary);
      if (!in) continue;
      std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      v1::SearchRequest req;
      req.mutable_mesh()->set_data(bytes);
      req.mutable_mesh()->set_filename(std::filesystem::path(queries[q].mesh_path).filename().string());
      req.set_k(10);
      req.set_shard_timeout_ms(600000);
      GatewayQuery r = Search(stub.get(), req);
      ++sent;
      if (!r.ok) {
        j["mesh_last_error"] = r.error;
        continue;
      }
      wall.push_back(r.wall_ms);
      describe.push_back(r.describe_ms);
      search.push_back(r.search_ms);
    }
    j["by_mesh"] = {{"wall_ms", Latency(wall)}, {"describe_ms", Latency(describe)}, {"search_ms", Latency(search)}};
  }
  return j;
}

// RSS of a shard serving an empty store (the baseline subtracted from loaded shards).
double EmptyShardRss(const std::string& bin, int port, const std::string& work) {
  const std::string dir = work + "/empty-shard";
  std::filesystem::remove_all(dir);
  Process p = Spawn(bin + "/lightbone-shard", {absl::StrCat("--addr=127.0.0.1:", port), "--data_dir=" + dir},
                    work + "/empty-shard.log");
  double rss = 0;
  if (WaitServing(p, port, 60) >= 0) rss = RssBytes(p.pid);
  Stop(&p);
  std::filesystem::remove_all(dir);
  return rss;
}

int Main() {
  const std::string source = LIGHTBONE_SOURCE_DIR;
  const std::string data = absl::GetFlag(FLAGS_data).empty() ? source + "/data/bench" : absl::GetFlag(FLAGS_data);
  const std::string real_data = absl::GetFlag(FLAGS_real_data).empty() ? Env("LIGHTBONE_DATA", source + "/data")
                                                                        : absl::GetFlag(FLAGS_real_data);
  const std::string tsv = absl::GetFlag(FLAGS_tsv).empty()
                              ? Env("LIGHTBONE_SHARED", source + "/../shared") + "/data/furniture-dev.tsv"
                              : absl::GetFlag(FLAGS_tsv);
  std::string bin = absl::GetFlag(FLAGS_bin);
  if (bin.empty()) bin = std::filesystem::read_symlink("/proc/self/exe").parent_path().string();
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  const int all_threads = absl::GetFlag(FLAGS_threads) > 0 ? absl::GetFlag(FLAGS_threads) : hw;

  json out;
  out["command"] = "lightbone-bench-retrieval";
  out["machine"] = {{"hardware_threads", hw}, {"loadavg_start", Uptime()}, {"avx2", lfd::internal::HasAvx2()}};

  RealOptions ro;
  ro.data_dir = real_data;
  ro.tsv = tsv;
  ro.cache_dir = data;
  ro.variants = absl::GetFlag(FLAGS_variants);
  ro.threads = absl::GetFlag(FLAGS_extract_threads);
  auto real = LoadOrExtractRealSet(ro);
  if (!real.ok()) {
    std::fprintf(stderr, "real set: %s\n", real.status().ToString().c_str());
    return 1;
  }
  size_t families = 0, furniture = 0;
  for (size_t i = 0; i < real->size(); ++i) {
    if (real->variant[i] == 0) {
      ++families;
      if (real->names[i].rfind("furniture:", 0) == 0) ++furniture;
    }
  }
  const size_t n = absl::GetFlag(FLAGS_models);
  Catalogue cat(&*real, n, absl::GetFlag(FLAGS_seed), absl::GetFlag(FLAGS_noise));
  out["catalogue"] = {
      {"models", n},
      {"real_descriptors", std::min(n, real->size())},
      {"real_meshes", families},
      {"furniture_meshes", furniture},
      {"cgal_meshes", families - furniture},
      {"variants_per_mesh", ro.variants},
      {"synthetic", n > real->size() ? n - real->size() : 0},
      {"seed", cat.seed()},
      {"noise", cat.noise()},
      {"real_set_cache", real->source},
      {"how", "models 0..R-1: real descriptors (furniture-dev + CGAL meshes, each also re-extracted after "
              "T random similarity / 1% noise + similarity / 20% face deletion + similarity transforms); "
              "model i >= R: real parent (uniform), light fields shuffled, each light field's views "
              "permuted by a random dodecahedron rotation, every coefficient and depth byte +U[-a,a], a log-uniform in [noise/2, 2 noise] per model"}};
  std::fprintf(stderr, "catalogue: %zu models, %zu real (%zu meshes)\n", n, std::min(n, real->size()), families);
  {
    const auto t0 = Clock::now();
    out["distance_distribution"] = DistanceStats(cat, absl::GetFlag(FLAGS_distance_queries), all_threads);
    std::fprintf(stderr, "distance statistics in %.1f s: %s\n", MsSince(t0) / 1e3,
                 out["distance_distribution"].dump().c_str());
  }

  size_t q = absl::GetFlag(FLAGS_queries);
  const std::vector<Query> queries = PickQueries(cat, q, real_data);
  out["queries"] = queries.size();
  const size_t single = absl::GetFlag(FLAGS_single_thread_queries) > 0 ? absl::GetFlag(FLAGS_single_thread_queries)
                                                                       : queries.size();
  const std::vector<std::string> kinds = SplitList(absl::GetFlag(FLAGS_index));

  // Ground truth: the exhaustive ranking (in-process FlatIndex, all threads).
  std::vector<Ranking> truth, novel_truth;
  bool have_truth = false;
  if (absl::GetFlag(FLAGS_inprocess)) {
    const auto families = FamilyIds(cat, queries);
    json inproc = json::object();
    std::vector<std::string> order = kinds;
    // Flat first: it is the reference.
    std::stable_sort(order.begin(), order.end(), [](const std::string& a, const std::string& b) {
      return a == "flat" && b != "flat";
    });
    for (const std::string& kind : order) {
      InProcessResult r = RunInProcess(cat, kind, queries, single, all_threads, families);
      if (kind == "flat") {
        truth = r.rankings;
        novel_truth = r.novel;
        have_truth = true;
      } else if (have_truth) {
        std::vector<double> recall;
        size_t identical = 0;
        for (size_t i = 0; i < queries.size(); ++i) {
          recall.push_back(Recall(r.rankings[i], truth[i], 10));
          if (SameRanking(r.rankings[i], truth[i])) ++identical;
        }
        const json rs = Summary(recall);
        r.j["recall_at_10_vs_flat"] = rs["mean"];
        r.j["recall_at_10_min"] = *std::min_element(recall.begin(), recall.end());
        r.j["identical_rankings"] = identical;
        std::vector<double> novel;
        for (size_t i = 0; i < queries.size(); ++i) novel.push_back(Recall(r.novel[i], novel_truth[i], 10));
        r.j["recall_at_10_family_excluded"] = Summary(novel)["mean"];
        r.j["recall_at_10_family_excluded_min"] = *std::min_element(novel.begin(), novel.end());
        std::fprintf(stderr, "  %s recall@10 with the query's family excluded %.4f\n", kind.c_str(),
                     Summary(novel)["mean"].get<double>());
        std::fprintf(stderr, "  %s recall@10 %.4f\n", kind.c_str(), rs["mean"].get<double>());
      }
      inproc[kind] = r.j;
    }
    out["in_process"] = inproc;
  }

  const std::vector<std::string> shard_counts = SplitList(absl::GetFlag(FLAGS_shards));
  if (!shard_counts.empty()) {
    const int base_port = absl::GetFlag(FLAGS_base_port);
    const std::string work = data + "/logs";
    std::filesystem::create_directories(work);
    const double empty_rss = EmptyShardRss(bin, base_port + 20, work);
    json stack = json::array();
    for (const std::string& sc : shard_counts) {
      int shards = 0;
      if (!absl::SimpleAtoi(sc, &shards) || shards < 1) {
        std::fprintf(stderr, "bad --shards entry %s\n", sc.c_str());
        return 2;
      }
      const std::string dir = StoreDir(data, cat, shards);
      auto written = WriteStores(cat, dir, shards, absl::GetFlag(FLAGS_write_threads));
      if (!written.ok()) {
        std::fprintf(stderr, "writing stores: %s\n", written.status().ToString().c_str());
        return 1;
      }
      for (const std::string& kind : kinds) {
        json r = RunStack(cat, shards, kind, dir, queries, have_truth ? &truth : nullptr, bin, base_port,
                          empty_rss, work);
        r["store"] = *written;
        stack.push_back(r);
      }
      if (!absl::GetFlag(FLAGS_keep_stores)) std::filesystem::remove_all(dir);
    }
    out["stack"] = stack;
  }
  out["machine"]["loadavg_end"] = Uptime();
  out["self_cpu_s"] = ProcessCpuS();
  if (absl::GetFlag(FLAGS_json)) {
    std::printf("%s\n", out.dump(2).c_str());
  } else {
    std::fprintf(stderr, "%s\n", out.dump(2).c_str());
  }
  return 0;
}

}  // namespace
}  // namespace lightbone::bench

int main(int argc, char** argv) {
  absl::SetProgramUsageMessage(
      "Retrieval benchmark: catalogues of N models grown from real descriptors, searched "
      "in-process and through lightbone-shard/-gateway on loopback.\n"
      "Usage: lightbone-bench-retrieval --models N --shards 1,2,4 --queries Q --json");
  signal(SIGPIPE, SIG_IGN);
  absl::ParseCommandLine(argc, argv);
  return lightbone::bench::Main();
}
