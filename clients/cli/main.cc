// lightbone: the command-line client of a Lightbone cluster (talks to the gateway).
// `lightbone --help` and `lightbone CMD --help` document every command and option.
#include <grpcpp/grpcpp.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "clients/cli/client_common.h"
#include "clients/cli/eval.h"
#include "clients/cli/output.h"
#include "clients/cli/progress.h"
#include "clients/cli/tsv.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "lightbone/v1/gateway.grpc.pb.h"
#include "nlohmann/json.hpp"

namespace lightbone::cli {
namespace {

namespace fs = std::filesystem;

// The gateway stub and per-call contexts with deadlines.
class Gateway {
 public:
  explicit Gateway(const Globals& globals)
      : globals_(globals), stub_(v1::GatewayService::NewStub(Channel(globals.gateway))) {}

  std::unique_ptr<grpc::ClientContext> Context(double default_seconds) const {
    return CallContext(globals_, default_seconds);
  }
  v1::GatewayService::Stub* stub() const { return stub_.get(); }

 private:
  Globals globals_;
  std::unique_ptr<v1::GatewayService::Stub> stub_;
};

constexpr double kIngestSeconds = 300;
// Above the gateway's own deadline for describing a query mesh (--describe_timeout_ms, 120 s),
// so that a slow mesh query fails with the gateway's message rather than the client's.
constexpr double kSearchSeconds = 180;
constexpr double kShortSeconds = 30;

// Runs fn(i) for i in [0, n) on `jobs` threads.
template <typename Fn>
void ParallelFor(size_t n, int jobs, Fn fn) {
  std::atomic<size_t> next{0};
  std::vector<std::thread> threads;
  const int count = std::max(1, std::min<int>(jobs, static_cast<int>(n)));
  for (int t = 0; t < count; ++t) {
    threads.emplace_back([&] {
      for (size_t i = next++; i < n; i = next++) fn(i);
    });
  }
  for (std::thread& t : threads) t.join();
}

// ------------------------------------------------------------------------ ingest

struct IngestArgs {
  std::vector<std::string> paths;
  std::string id;
  std::string name;
  std::vector<std::string> tags;
  bool overwrite = false;
  bool skip_skeleton = false;
  int jobs = 2;
};

struct IngestOutcome {
  std::string path;
  std::string id;
  grpc::Status status;
  v1::IngestResponse response;
  double ms = 0;
};

// {"file","id","status":"OK"|code name,"shard","replaced","ms"} or with "error".
nlohmann::ordered_json FileLineJson(const IngestOutcome& o) {
  nlohmann::ordered_json line;
  line["file"] = o.path;
  line["id"] = o.id;
  line["status"] = o.status.ok() ? std::string("OK") : CodeName(o.status.error_code());
  if (o.status.ok()) {
    line["shard"] = o.response.shard();
    line["replaced"] = o.response.replaced();
    line["vertex_count"] = o.response.vertex_count();
    line["face_count"] = o.response.face_count();
    line["extract_ms"] = o.response.extract_ms();
    line["store_ms"] = o.response.store_ms();
    line["skeleton_stored"] = o.response.skeleton_stored();
    if (o.response.skeleton_ms() > 0) line["skeleton_ms"] = o.response.skeleton_ms();
    if (!o.response.skeleton_error().empty()) line["skeleton_error"] = o.response.skeleton_error();
  } else {
    line["error"] = o.status.error_message();
  }
  line["ms"] = o.ms;
  return line;
}

IngestOutcome IngestOne(const Gateway& gateway, const std::string& path, const std::string& id,
                        const std::string& name, const std::vector<std::string>& tags,
                        bool overwrite, bool skip_skeleton = false) {
  IngestOutcome outcome;
  outcome.path = path;
  outcome.id = id;
  const auto start = Clock::now();
  auto data = ReadFile(path);
  if (!data.ok()) {
    outcome.status = grpc::Status(grpc::StatusCode::NOT_FOUND, std::string(data.status().message()));
    return outcome;
  }
  v1::IngestRequest request;
  request.mutable_mesh()->set_data(std::move(data).value());
  request.mutable_mesh()->set_filename(fs::path(path).filename().string());
  request.set_id(id);
  request.set_name(name);
  for (const std::string& tag : tags) request.add_tags(tag);
  request.set_overwrite(overwrite);
  request.set_skip_skeleton(skip_skeleton);
  auto ctx = gateway.Context(kIngestSeconds);
  outcome.status = gateway.stub()->Ingest(ctx.get(), request, &outcome.response);
  if (outcome.status.ok()) outcome.id = outcome.response.id();
  outcome.ms = MsSince(start);
  return outcome;
}

int RunIngest(const Globals& globals, const IngestArgs& args) {
  auto files = CollectMeshFiles(args.paths);
  if (!files.ok()) return Fail(std::string(files.status().message()));
  if (files->empty()) return Fail("no mesh files found (extensions: obj off ply stl gltf glb dae 3ds fbx)");
  if (!args.id.empty() && (files->size() != 1 || !(*files)[0].id.empty())) {
    return Fail("--id applies to a single file argument only");
  }
  Gateway gateway(globals);
  std::vector<IngestOutcome> outcomes(files->size());
  // Two files of one run with the same id (chair.obj and chair.stl side by side) would
  // race for it; the later ones are refused here, naming the file that keeps the id.
  std::vector<bool> duplicate(files->size(), false);
  {
    std::map<std::string, std::string> first_path;
    for (size_t i = 0; i < files->size(); ++i) {
      const std::string& id = (*files)[i].id;
      if (id.empty()) continue;
      auto [it, inserted] = first_path.emplace(id, (*files)[i].path);
      if (!inserted) {
        duplicate[i] = true;
        outcomes[i].path = (*files)[i].path;
        outcomes[i].id = id;
        outcomes[i].status = grpc::Status(
            grpc::StatusCode::ALREADY_EXISTS,
            absl::StrCat("id '", id, "' is also derived from ", it->second,
                         " in this run; ingest this file alone with --id"));
      }
    }
  }
  Progress progress("ingest", files->size());
  std::mutex out_mu;
  const auto start = Clock::now();
  ParallelFor(files->size(), args.jobs, [&](size_t i) {
    const MeshFileEntry& entry = (*files)[i];
    if (!duplicate[i]) {
      outcomes[i] = IngestOne(gateway, entry.path, args.id.empty() ? entry.id : args.id, args.name,
                              args.tags, args.overwrite, args.skip_skeleton);
    }
    if (globals.json) {
      // One line per file as it completes, so scripts can follow a long ingest.
      const std::string line = FileLineJson(outcomes[i]).dump() + "\n";
      std::lock_guard<std::mutex> lock(out_mu);
      std::fputs(line.c_str(), stdout);
      std::fflush(stdout);
    }
    progress.Step(!outcomes[i].status.ok());
  });
  progress.Finish();
  const double seconds = MsSince(start) / 1000;

  size_t ok = 0, replaced = 0, with_skeleton = 0, skeleton_tried = 0;
  double extract_ms = 0, store_ms = 0;
  for (const IngestOutcome& o : outcomes) {
    if (!o.status.ok()) continue;
    ++ok;
    replaced += o.response.replaced() ? 1 : 0;
    with_skeleton += o.response.skeleton_stored() ? 1 : 0;
    skeleton_tried += o.response.skeleton_stored() || !o.response.skeleton_error().empty() ? 1 : 0;
    extract_ms += o.response.extract_ms();
    store_ms += o.response.store_ms();
  }
  const size_t failed = outcomes.size() - ok;
  if (globals.json) {
    // After the per-file lines: one summary object.
    nlohmann::ordered_json out;
    out["summary"] = true;
    out["total"] = outcomes.size();
    out["ok"] = ok;
    out["failed"] = failed;
    out["replaced"] = replaced;
    out["elapsed_s"] = seconds;
    out["rate_per_s"] = seconds > 0 ? ok / seconds : 0.0;
    out["mean_extract_ms"] = ok ? extract_ms / ok : 0.0;
    out["mean_store_ms"] = ok ? store_ms / ok : 0.0;
    out["skeleton_stored"] = with_skeleton;
    nlohmann::ordered_json failures = nlohmann::ordered_json::array();
    for (const IngestOutcome& o : outcomes) {
      if (!o.status.ok()) failures.push_back(FileLineJson(o));
    }
    out["failures"] = std::move(failures);
    std::cout << out.dump() << "\n";
  } else {
    std::printf("ingested %zu of %zu file(s)%s in %s (%.1f/s); mean extract %.0f ms, store %.0f ms\n",
                ok, outcomes.size(),
                replaced ? absl::StrCat(" (", replaced, " replaced)").c_str() : "",
                FormatDuration(seconds).c_str(), seconds > 0 ? ok / seconds : 0.0,
                ok ? extract_ms / ok : 0.0, ok ? store_ms / ok : 0.0);
    if (skeleton_tried > 0) {
      std::printf("skeleton signature stored with %zu of %zu model(s)\n", with_skeleton, ok);
      if (outcomes.size() == 1 && !outcomes[0].response.skeleton_error().empty()) {
        std::printf("no skeleton: %s\n", outcomes[0].response.skeleton_error().c_str());
      }
    }
    if (outcomes.size() == 1 && ok == 1) {
      std::printf("id %s on shard %u (%llu vertices, %llu faces)\n", outcomes[0].id.c_str(),
                  outcomes[0].response.shard(),
                  static_cast<unsigned long long>(outcomes[0].response.vertex_count()),
                  static_cast<unsigned long long>(outcomes[0].response.face_count()));
    }
    if (failed > 0) {
      std::printf("%zu failed:\n", failed);
      for (const IngestOutcome& o : outcomes) {
        if (!o.status.ok()) std::printf("  %s: %s\n", o.path.c_str(), Describe(o.status).c_str());
      }
    }
  }
  return failed == 0 ? 0 : 1;
}

// ------------------------------------------------------------------------ search

struct SearchArgs {
  std::string file;
  std::vector<std::string> sketches;
  std::string id;
  int k = 10;
  bool strict = false;
  int shard_timeout_ms = 0;
  std::string thumbnails_dir;
  bool exhaustive = false;
  double skeleton_weight = 0;
  int rerank_depth = 0;
};

SearchSummary Summarize(const v1::SearchResponse& response) {
  SearchSummary summary;
  for (const v1::Hit& hit : response.hits()) {
    summary.results.push_back({hit.id(), hit.name(), hit.distance(), hit.lightfield_distance(),
                               hit.skeleton_distance()});
  }
  summary.partial = response.partial();
  summary.shards_answered = response.shards_answered();
  summary.shards_total = response.shards_total();
  for (const v1::ShardFailure& f : response.failures()) {
    summary.failures.push_back(
        {f.shard(), f.address(),
         absl::StrCat(CodeName(static_cast<grpc::StatusCode>(f.code())), ": ", f.message())});
  }
  summary.describe_ms = response.describe_ms();
  summary.search_ms = response.search_ms();
  summary.query_eroded = response.query_eroded();
  summary.query_fold_degrees = response.query_fold_degrees();
  summary.skeleton_reranked = response.skeleton_reranked();
  summary.skeleton_note = response.skeleton_note();
  return summary;
}

int RunSearch(const Globals& globals, const SearchArgs& args) {
  const int given = (!args.file.empty()) + (!args.sketches.empty()) + (!args.id.empty());
  if (given != 1) return Fail("give exactly one query: FILE, --sketch IMAGE... or --id ID");
  if (args.k < 1) return Fail("-k must be at least 1");
  v1::SearchRequest request;
  if (!args.file.empty()) {
    auto data = ReadFile(args.file);
    if (!data.ok()) return Fail(std::string(data.status().message()));
    request.mutable_mesh()->set_data(std::move(data).value());
    request.mutable_mesh()->set_filename(fs::path(args.file).filename().string());
  } else if (!args.sketches.empty()) {
    for (const std::string& path : args.sketches) {
      auto data = ReadFile(path);
      if (!data.ok()) return Fail(std::string(data.status().message()));
      request.mutable_sketch()->add_images(std::move(data).value());
    }
  } else {
    request.set_model_id(args.id);
  }
  request.set_k(static_cast<uint32_t>(args.k));
  request.set_allow_partial(!args.strict);
  request.set_shard_timeout_ms(static_cast<uint32_t>(std::max(0, args.shard_timeout_ms)));
  request.set_want_thumbnails(!args.thumbnails_dir.empty());
  request.set_exhaustive(args.exhaustive);
  request.set_skeleton_weight(args.skeleton_weight);
  request.set_rerank_depth(static_cast<uint32_t>(std::max(0, args.rerank_depth)));
  Gateway gateway(globals);
  v1::SearchResponse response;
  auto ctx = gateway.Context(kSearchSeconds);
  const grpc::Status status = gateway.stub()->Search(ctx.get(), request, &response);
  if (!status.ok()) return Fail(status, "search");
  if (!args.thumbnails_dir.empty()) {
    std::error_code ec;
    fs::create_directories(args.thumbnails_dir, ec);
    for (int i = 0; i < response.hits_size(); ++i) {
      const v1::Hit& hit = response.hits(i);
      if (hit.thumbnail_png().empty()) continue;
      std::string safe = hit.id();
      for (char& c : safe) {
        if (c == '/' || c == '\\' || c == ':') c = '_';
      }
      const absl::Status written = WriteFile(
          (fs::path(args.thumbnails_dir) / absl::StrFormat("%03d_%s.png", i + 1, safe)).string(),
          hit.thumbnail_png());
      if (!written.ok()) return Fail(std::string(written.message()));
    }
  }
  SearchSummary summary = Summarize(response);
  summary.mesh_query = !args.file.empty();
  summary.skeleton_requested = args.skeleton_weight > 0;
  if (globals.json) {
    std::cout << SearchJson(summary).dump(2) << "\n";
  } else {
    std::cout << SearchTable(summary);
  }
  return 0;
}

// ------------------------------------------------------------------ get, delete

struct GetArgs {
  std::string id;
  std::string out;
  std::string thumbnail;
};

int RunGet(const Globals& globals, const GetArgs& args) {
  Gateway gateway(globals);
  v1::GetModelRequest request;
  request.set_id(args.id);
  request.set_want_original(!args.out.empty());
  request.set_want_thumbnail(!args.thumbnail.empty());
  v1::GetModelResponse response;
  auto ctx = gateway.Context(kShortSeconds);
  const grpc::Status status = gateway.stub()->GetModel(ctx.get(), request, &response);
  if (!status.ok()) return Fail(status, "get");
  if (!args.out.empty()) {
    const absl::Status s = WriteFile(args.out, response.original());
    if (!s.ok()) return Fail(std::string(s.message()));
  }
  if (!args.thumbnail.empty()) {
    if (response.thumbnail_png().empty()) return Fail("the model has no thumbnail");
    const absl::Status s = WriteFile(args.thumbnail, response.thumbnail_png());
    if (!s.ok()) return Fail(std::string(s.message()));
  }
  const v1::ModelMeta& m = response.meta();
  const std::string when = absl::FormatTime("%Y-%m-%d %H:%M:%S UTC",
                                            absl::FromUnixMillis(m.ingested_unix_ms()),
                                            absl::UTCTimeZone());
  if (globals.json) {
    nlohmann::ordered_json out;
    out["id"] = m.id();
    out["name"] = m.name();
    out["filename"] = m.filename();
    out["file_size"] = m.file_size();
    out["vertex_count"] = m.vertex_count();
    out["face_count"] = m.face_count();
    out["tags"] = std::vector<std::string>(m.tags().begin(), m.tags().end());
    out["ingested_unix_ms"] = m.ingested_unix_ms();
    out["shard"] = m.shard();
    if (m.has_skeleton()) {
      out["skeleton_signature"] = {
          {"method", m.skeleton().method()},
          {"version", m.skeleton().version()},
          {"values", std::vector<float>(m.skeleton().values().begin(), m.skeleton().values().end())}};
    }
    std::cout << out.dump(2) << "\n";
  } else {
    std::printf("id        %s\nname      %s\nfile      %s (%llu bytes)\nmesh      %llu vertices, "
                "%llu faces\ntags      %s\ningested  %s\nshard     %u\n",
                m.id().c_str(), m.name().c_str(), m.filename().c_str(),
                static_cast<unsigned long long>(m.file_size()),
                static_cast<unsigned long long>(m.vertex_count()),
                static_cast<unsigned long long>(m.face_count()),
                absl::StrJoin(m.tags(), ", ").c_str(), when.c_str(), m.shard());
    if (m.has_skeleton()) {
      // values 16-18: log(1 + ends), log(1 + joints), log(1 + cycles).
      const auto count = [&](int k) {
        return k < m.skeleton().values_size() ? std::lround(std::expm1(m.skeleton().values(k))) : 0L;
      };
      std::printf("skeleton  signature (%s): %ld ends, %ld joints, %ld cycles\n",
                  m.skeleton().method().c_str(), count(16), count(17), count(18));
    } else {
      std::printf("skeleton  no signature\n");
    }
    if (!args.out.empty()) std::printf("wrote %s\n", args.out.c_str());
    if (!args.thumbnail.empty()) std::printf("wrote %s\n", args.thumbnail.c_str());
  }
  return 0;
}

int RunDelete(const Globals& globals, const std::string& id) {
  Gateway gateway(globals);
  v1::DeleteModelRequest request;
  request.set_id(id);
  v1::DeleteModelResponse response;
  auto ctx = gateway.Context(kShortSeconds);
  const grpc::Status status = gateway.stub()->Delete(ctx.get(), request, &response);
  if (!status.ok()) return Fail(status, "delete");
  if (globals.json) {
    std::cout << nlohmann::json{{"deleted", id}}.dump() << "\n";
  } else {
    std::printf("deleted %s\n", id.c_str());
  }
  return 0;
}

// -------------------------------------------------------------------------- list

int RunList(const Globals& globals, int page_size) {
  Gateway gateway(globals);
  std::string token;
  nlohmann::ordered_json models = nlohmann::ordered_json::array();
  size_t count = 0;
  do {
    v1::ListModelsRequest request;
    request.set_limit(static_cast<uint32_t>(page_size));
    request.set_page_token(token);
    v1::ListModelsResponse response;
    auto ctx = gateway.Context(kShortSeconds);
    const grpc::Status status = gateway.stub()->ListModels(ctx.get(), request, &response);
    if (!status.ok()) return Fail(status, "list");
    for (const v1::ModelMeta& m : response.models()) {
      ++count;
      if (globals.json) {
        models.push_back({{"id", m.id()}, {"name", m.name()}, {"filename", m.filename()},
                          {"face_count", m.face_count()}, {"shard", m.shard()}});
      } else {
        std::printf("%s\t%s\t%s\t%llu faces\tshard %u\n", m.id().c_str(), m.name().c_str(),
                    m.filename().c_str(), static_cast<unsigned long long>(m.face_count()),
                    m.shard());
      }
    }
    token = response.next_page_token();
  } while (!token.empty());
  if (globals.json) {
    std::cout << nlohmann::ordered_json{{"models", models}, {"count", count}}.dump(2) << "\n";
  }
  return 0;
}

// ------------------------------------------------------------------------- stats

int RunStats(const Globals& globals) {
  Gateway gateway(globals);
  v1::ClusterStatusResponse response;
  auto ctx = gateway.Context(10);
  const grpc::Status status =
      gateway.stub()->ClusterStatus(ctx.get(), v1::ClusterStatusRequest(), &response);
  if (!status.ok()) return Fail(status, "stats");
  bool all_up = response.descriptor_up();
  if (!response.shape_address().empty()) all_up = all_up && response.shape_up();
  for (const v1::ShardStatus& s : response.shards()) all_up = all_up && s.up();
  if (globals.json) {
    nlohmann::ordered_json out;
    nlohmann::ordered_json shards = nlohmann::ordered_json::array();
    for (const v1::ShardStatus& s : response.shards()) {
      shards.push_back({{"shard", s.shard()}, {"address", s.address()}, {"up", s.up()},
                        {"model_count", s.model_count()}, {"index_bytes", s.index_bytes()},
                        {"disk_bytes", s.disk_bytes()}, {"error", s.error()}});
    }
    out["shards"] = std::move(shards);
    out["model_count"] = response.model_count();
    out["descriptor_address"] = response.descriptor_address();
    out["descriptor_up"] = response.descriptor_up();
    if (!response.shape_address().empty()) {
      out["shape_address"] = response.shape_address();
      out["shape_up"] = response.shape_up();
    }
    std::cout << out.dump(2) << "\n";
  } else {
    std::printf("%5s  %-22s  %-4s  %8s  %10s  %10s  %s\n", "shard", "address", "up", "models",
                "index MiB", "disk MiB", "error");
    for (const v1::ShardStatus& s : response.shards()) {
      std::printf("%5u  %-22s  %-4s  %8llu  %10.1f  %10.1f  %s\n", s.shard(), s.address().c_str(),
                  s.up() ? "yes" : "NO", static_cast<unsigned long long>(s.model_count()),
                  s.index_bytes() / 1048576.0, s.disk_bytes() / 1048576.0, s.error().c_str());
    }
    std::printf("total models %llu; descriptor service %s %s\n",
                static_cast<unsigned long long>(response.model_count()),
                response.descriptor_address().c_str(), response.descriptor_up() ? "up" : "DOWN");
    if (!response.shape_address().empty()) {
      std::printf("shape service (skeleton signatures) %s %s\n", response.shape_address().c_str(),
                  response.shape_up() ? "up" : "DOWN");
    }
  }
  return all_up ? 0 : 1;
}

// ------------------------------------------------------------------------ health

int RunHealth(const Globals& globals, const std::vector<std::string>& addresses,
              double wait_seconds, const std::string& service_name) {
  struct Probe {
    std::string address;
    std::unique_ptr<grpc::health::v1::Health::Stub> stub;
    std::string state = "UNKNOWN";
    bool serving = false;
  };
  std::vector<Probe> probes;
  for (const std::string& address : addresses) {
    probes.push_back({address, grpc::health::v1::Health::NewStub(Channel(address))});
  }
  const double per_check = globals.timeout > 0 ? globals.timeout : 2.0;
  const auto give_up = Clock::now() + std::chrono::milliseconds(static_cast<int64_t>(wait_seconds * 1000));
  while (true) {
    bool all = true;
    for (Probe& p : probes) {
      if (p.serving) continue;
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() +
                       std::chrono::milliseconds(static_cast<int64_t>(per_check * 1000)));
      grpc::health::v1::HealthCheckRequest request;
      request.set_service(service_name);
      grpc::health::v1::HealthCheckResponse response;
      const grpc::Status status = p.stub->Check(&ctx, request, &response);
      if (!status.ok()) {
        p.state = Describe(status);
      } else {
        p.state = grpc::health::v1::HealthCheckResponse::ServingStatus_Name(response.status());
        p.serving = response.status() == grpc::health::v1::HealthCheckResponse::SERVING;
      }
      all = all && p.serving;
    }
    if (all || Clock::now() >= give_up) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(250));
  }
  bool all = true;
  nlohmann::ordered_json results = nlohmann::ordered_json::array();
  for (const Probe& p : probes) {
    all = all && p.serving;
    if (globals.json) {
      results.push_back({{"address", p.address}, {"serving", p.serving}, {"status", p.state}});
    } else {
      std::printf("%-24s %s\n", p.address.c_str(), p.state.c_str());
    }
  }
  if (globals.json) {
    std::cout << nlohmann::ordered_json{{"results", results}, {"all_serving", all}}.dump(2) << "\n";
  }
  return all ? 0 : 1;
}

// -------------------------------------------------------------------------- eval

struct EvalArgs {
  std::string labels;
  std::string root;
  std::string matrix;
  int k = 0;
  int jobs = 2;
  std::string perturb;  // empty: plain eval by id
  uint64_t seed = 1;
  bool exhaustive = false;
  double skeleton_weight = 0;
  int rerank_depth = 50;
};

// eval --perturb: loads row i's model from disk, perturbs it (seed + i) and searches the
// cluster with the perturbed mesh. Fills `ranking` with every hit (the original included).
grpc::Status PerturbedSearch(const Gateway& gateway, const std::string& path,
                             mesh::Perturbation perturbation, uint64_t seed, uint32_t k,
                             bool exhaustive, Ranking* ranking, bool* partial) {
  auto loaded = mesh::LoadMeshFile(path);
  if (!loaded.ok()) {
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                        absl::StrCat("cannot load ", path, " locally: ", loaded.status().message()));
  }
  auto perturbed = mesh::ApplyPerturbation(perturbation, *loaded, seed);
  if (!perturbed.ok()) {
    return grpc::Status(grpc::StatusCode::FAILED_PRECONDITION,
                        absl::StrCat("cannot perturb ", path, ": ", perturbed.status().message()));
  }
  v1::SearchRequest request;
  request.mutable_mesh()->set_data(mesh::ToOffString(*perturbed));
  request.mutable_mesh()->set_filename("perturbed.off");
  request.set_k(k);
  request.set_allow_partial(true);
  request.set_exhaustive(exhaustive);
  v1::SearchResponse response;
  auto ctx = gateway.Context(kSearchSeconds);
  const grpc::Status status = gateway.stub()->Search(ctx.get(), request, &response);
  if (!status.ok()) return status;
  *partial = response.partial();
  for (const v1::Hit& hit : response.hits()) ranking->emplace_back(hit.id(), hit.distance());
  return grpc::Status::OK;
}

int RunEval(const Globals& globals, const EvalArgs& args) {
  auto text = ReadFile(args.labels);
  if (!text.ok()) return Fail(std::string(text.status().message()));
  auto parsed = ParseLabels(*text);
  if (!parsed.ok()) return Fail(absl::StrCat(args.labels, ": ", parsed.status().message()));
  const std::vector<LabelRow>& rows = *parsed;
  if (rows.empty()) return Fail(absl::StrCat(args.labels, ": no rows"));
  std::optional<mesh::Perturbation> perturbation;
  if (!args.perturb.empty()) {
    auto p = mesh::ParsePerturbation(args.perturb);
    if (!p.ok()) return Fail(std::string(p.status().message()));
    perturbation = *p;
  }
  Gateway gateway(globals);

  // 1. Ingest every row; a model already stored under its id is reused.
  std::vector<bool> ingested(rows.size(), false);
  std::vector<std::string> errors(rows.size());
  size_t reused = 0;
  {
    Progress progress("eval: ingest", rows.size());
    std::mutex mu;
    ParallelFor(rows.size(), args.jobs, [&](size_t i) {
      const LabelRow& row = rows[i];
      const std::string path = (fs::path(args.root) / row.model).string();
      IngestOutcome o = IngestOne(gateway, path, row.id, row.name, {row.cls}, false);
      const bool exists = o.status.error_code() == grpc::StatusCode::ALREADY_EXISTS;
      {
        std::lock_guard<std::mutex> lock(mu);
        ingested[i] = o.status.ok() || exists;
        reused += exists ? 1 : 0;
        if (!ingested[i]) errors[i] = Describe(o.status);
      }
      progress.Step(!ingested[i]);
    });
  }
  std::vector<std::string> failures;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (!ingested[i]) {
      failures.push_back(absl::StrCat("line ", rows[i].line, " ", rows[i].model, ": ", errors[i]));
    }
  }
  if (!failures.empty()) {
    std::fprintf(stderr, "eval: %zu row(s) failed to ingest and are excluded:\n", failures.size());
    for (const std::string& f : failures) std::fprintf(stderr, "  %s\n", f.c_str());
  }

  // 2. Query. k covers the whole catalogue so each ranking is complete.
  uint32_t k = static_cast<uint32_t>(args.k);
  if (k == 0) {
    uint64_t cluster_models = rows.size();
    v1::ClusterStatusResponse status;
    auto ctx = gateway.Context(10);
    if (gateway.stub()->ClusterStatus(ctx.get(), v1::ClusterStatusRequest(), &status).ok()) {
      cluster_models = std::max<uint64_t>(cluster_models, status.model_count());
    }
    k = static_cast<uint32_t>(std::min<uint64_t>(cluster_models, 10000));
  }
  const std::vector<bool> is_query = QueryRows(rows, ingested);
  std::vector<size_t> to_query;
  for (size_t i = 0; i < rows.size(); ++i) {
    if (args.matrix.empty() ? is_query[i] : ingested[i]) to_query.push_back(i);
  }
  std::vector<Ranking> rankings(rows.size());
  std::vector<double> query_ms(rows.size(), 0);
  size_t partial = 0, reranked = 0;
  std::vector<std::string> query_errors;
  if (perturbation.has_value()) {
    // Each query is a perturbed copy of its row's model, searched by mesh; the copies are
    // made and sent on `jobs` threads.
    Progress progress(absl::StrCat("eval: search (", args.perturb, ")"), to_query.size());
    std::mutex mu;
    ParallelFor(to_query.size(), args.jobs, [&](size_t n) {
      const size_t i = to_query[n];
      const std::string path = (fs::path(args.root) / rows[i].model).string();
      Ranking ranking;
      bool was_partial = false;
      const auto start = Clock::now();
      const grpc::Status status = PerturbedSearch(gateway, path, *perturbation, args.seed + i, k,
                                                  args.exhaustive, &ranking, &was_partial);
      const double ms = MsSince(start);
      {
        std::lock_guard<std::mutex> lock(mu);
        query_ms[i] = ms;
        if (status.ok()) {
          rankings[i] = std::move(ranking);
          partial += was_partial ? 1 : 0;
        } else {
          query_errors.push_back(absl::StrCat(rows[i].id, ": ", Describe(status)));
        }
      }
      progress.Step(!status.ok());
    });
  } else {
    Progress progress("eval: search", to_query.size());
    for (size_t i : to_query) {
      v1::SearchRequest request;
      request.set_model_id(rows[i].id);
      request.set_k(k);
      request.set_allow_partial(true);
      request.set_exhaustive(args.exhaustive);
      request.set_skeleton_weight(args.skeleton_weight);
      request.set_rerank_depth(static_cast<uint32_t>(std::max(0, args.rerank_depth)));
      v1::SearchResponse response;
      auto ctx = gateway.Context(kSearchSeconds);
      const auto start = Clock::now();
      const grpc::Status status = gateway.stub()->Search(ctx.get(), request, &response);
      query_ms[i] = MsSince(start);
      if (!status.ok()) {
        query_errors.push_back(absl::StrCat(rows[i].id, ": ", Describe(status)));
        progress.Step(true);
        continue;
      }
      partial += response.partial() ? 1 : 0;
      reranked += response.skeleton_reranked() ? 1 : 0;
      for (const v1::Hit& hit : response.hits()) rankings[i].emplace_back(hit.id(), hit.distance());
      progress.Step(false);
    }
  }
  if (!query_errors.empty()) {
    for (const std::string& e : query_errors) std::fprintf(stderr, "eval: query %s\n", e.c_str());
    // The measures need every query: none is left out silently.
    return Fail(absl::StrCat(query_errors.size(), " search(es) failed; no measures (a "
                             "DEADLINE_EXCEEDED wants a larger --timeout)"));
  }
  if (partial > 0) {
    std::fprintf(stderr, "eval: warning: %zu answer(s) were partial (a shard did not answer)\n",
                 partial);
  }

  // 3. Score and report.
  const EvalReport report = ScoreEval(rows, ingested, rankings, query_ms);
  SelfRankReport self;
  if (perturbation.has_value()) self = SelfRanks(rows, ingested, rankings);
  if (!args.matrix.empty()) {
    const absl::Status written = WriteFile(args.matrix, DistanceMatrixTsv(rows, ingested, rankings));
    if (!written.ok()) return Fail(std::string(written.message()));
  }
  if (globals.json) {
    nlohmann::json out = EvalJson(report);
    out["k"] = k;
    out["reused"] = reused;
    out["partial_answers"] = partial;
    out["exhaustive"] = args.exhaustive;
    if (args.skeleton_weight > 0) {
      out["skeleton_weight"] = args.skeleton_weight;
      out["skeleton_reranked"] = reranked;
    }
    out["ingest_failures"] = failures;
    if (perturbation.has_value()) {
      AddSelfRankJson(self, args.perturb, &out);
      out["seed"] = args.seed;
    }
    std::cout << out.dump(2) << "\n";
  } else {
    std::cout << EvalText(report);
    if (perturbation.has_value()) std::cout << SelfRankText(self, args.perturb);
    if (reused > 0) std::printf("(%zu model(s) were already stored and reused)\n", reused);
    if (!args.matrix.empty()) std::printf("wrote distance matrix %s\n", args.matrix.c_str());
  }
  // Rows that failed to ingest are reported above and excluded by design; the evaluation
  // itself succeeded when it scored at least one query.
  if (report.queries == 0) return Fail("no queries: no class has two ingested members");
  return 0;
}

int Main(int argc, char** argv) {
  CLI::App app{
      "lightbone: the command-line client of a Lightbone cluster (3D shape retrieval with "
      "LightField descriptors, shape analysis, scan reconstruction). Catalogue commands talk "
      "to the gateway; implicit, skeleton, curvature, silhouette and prongs to "
      "lightbone-shape; reconstruct, simplify and progressive to lightbone-reconstruct; "
      "health to any server."};
  app.require_subcommand(1);
  app.fallthrough();
  Globals globals;
  if (const char* env = std::getenv("LIGHTBONE_GATEWAY"); env != nullptr && *env != '\0') {
    globals.gateway = env;
  }
  app.add_option("--gateway", globals.gateway,
                 "Gateway host:port (default localhost:50051, or $LIGHTBONE_GATEWAY)");
  app.add_option("--timeout", globals.timeout,
                 "Deadline of each call in seconds (default: skeleton 900; reconstruct and "
                 "implicit 600; ingest, simplify, progressive and prongs 300; search 180; "
                 "curvature and silhouette 120; others 30; health 2 per check)")
      ->check(CLI::NonNegativeNumber);
  app.add_flag("--json", globals.json, "Print machine-readable JSON on stdout");
  if (const char* env = std::getenv("LIGHTBONE_SHAPE"); env != nullptr) globals.shape = env;
  if (const char* env = std::getenv("LIGHTBONE_RECONSTRUCT"); env != nullptr) {
    globals.reconstruct = env;
  }
  app.add_option("--shape", globals.shape,
                 "lightbone-shape host:port (default: the gateway's host, its port + 100, or "
                 "$LIGHTBONE_SHAPE)");
  app.add_option("--reconstruct", globals.reconstruct,
                 "lightbone-reconstruct host:port (default: the gateway's host, its port + 101, "
                 "or $LIGHTBONE_RECONSTRUCT)");

  IngestArgs ingest;
  auto* ingest_cmd = app.add_subcommand(
      "ingest",
      "Describe and store mesh files. Directories are walked recursively for obj off ply stl "
      "gltf glb dae 3ds fbx; each file's id is its path relative to the directory without the "
      "extension (a single FILE gets --id, or its file name without extension). Exit 1 if any "
      "file failed; failures are listed at the end. With --json: one object per file as it "
      "completes ({file, id, status, shard, ...}), then a summary object ({summary: true, "
      "total, ok, failed, ..., failures}).");
  ingest_cmd->add_option("paths", ingest.paths, "Mesh files and/or directories")->required();
  ingest_cmd->add_option("--id", ingest.id, "Id of the model (single file only)");
  ingest_cmd->add_option("--name", ingest.name, "Display name (default: the id)");
  ingest_cmd->add_option("--tag", ingest.tags, "A label to store with the model (repeatable)");
  ingest_cmd->add_flag("--overwrite", ingest.overwrite, "Replace models that already exist");
  ingest_cmd->add_flag("--no-skeleton", ingest.skip_skeleton,
                       "Store no skeleton signature even if the gateway has a shape service");
  ingest_cmd->add_option("-j,--jobs", ingest.jobs, "Parallel ingests (default 2)")
      ->check(CLI::Range(1, 64));

  SearchArgs search;
  auto* search_cmd = app.add_subcommand(
      "search",
      "Rank stored models by similarity to a mesh FILE, to one or more 2D drawings (--sketch), "
      "or to a stored model (--id, which is left out of the answer).");
  search_cmd->add_option("file", search.file, "Query mesh file");
  search_cmd->add_option("--sketch", search.sketches, "Query drawings (PNG, ...), one or more");
  search_cmd->add_option("--id", search.id, "Id of a stored model to use as the query");
  search_cmd->add_option("-k,--k", search.k, "Number of hits (default 10, at most 10000)");
  search_cmd->add_flag("--strict", search.strict,
                       "Fail when any shard fails instead of returning a partial answer");
  search_cmd->add_option("--shard-timeout-ms", search.shard_timeout_ms,
                         "Per-shard deadline in ms (default: the gateway's)");
  search_cmd->add_option("--thumbnails", search.thumbnails_dir,
                         "Write each hit's thumbnail into this directory (RANK_ID.png)");
  search_cmd->add_flag("--exhaustive", search.exhaustive,
                       "Score every model with the full match instead of the shards' "
                       "early-jump-out cascade (slower; the cascade's reference)");
  search_cmd->add_option("--skeleton-weight", search.skeleton_weight,
                         "Re-rank the LightField top hits by LightField + this x skeleton "
                         "distance (0 = off; 0.3 measured best, BENCHMARKS.md). Needs models "
                         "ingested through a gateway with --shape; mesh queries need it too")
      ->check(CLI::Range(0.0, 10.0));
  search_cmd->add_option("--rerank-depth", search.rerank_depth,
                         "How many LightField hits are re-ranked (default max(k, 50))")
      ->check(CLI::Range(0, 1000));

  GetArgs get;
  auto* get_cmd = app.add_subcommand("get", "Show a stored model's metadata; save its file or thumbnail.");
  get_cmd->add_option("id", get.id, "Model id")->required();
  get_cmd->add_option("--out", get.out, "Write the original model file here");
  get_cmd->add_option("--thumbnail", get.thumbnail, "Write the PNG thumbnail here");

  std::string delete_id;
  auto* delete_cmd = app.add_subcommand("delete", "Delete a stored model.");
  delete_cmd->add_option("id", delete_id, "Model id")->required();

  int list_page = 1000;
  auto* list_cmd = app.add_subcommand(
      "list", "Every stored model (id, name, file, faces, shard), shard by shard.");
  list_cmd->add_option("--page", list_page, "Models fetched per call (default 1000)")
      ->check(CLI::Range(1, 10000));

  auto* stats_cmd = app.add_subcommand(
      "stats", "Every shard's state and size, and the descriptor service's health (and the "
               "shape service's, when the gateway stores skeleton signatures); exit 1 if "
               "anything is down.");

  std::vector<std::string> health_addresses;
  double health_wait = 0;
  std::string health_service;
  auto* health_cmd = app.add_subcommand(
      "health", "Standard gRPC health check (grpc.health.v1) of each ADDR; exit 0 only if all "
                "are SERVING.");
  health_cmd->add_option("addresses", health_addresses, "host:port of each server")->required();
  health_cmd->add_option("--wait", health_wait, "Keep polling up to this many seconds until all serve")
      ->check(CLI::NonNegativeNumber);
  health_cmd->add_option("--service", health_service, "Service name to check (default: the server)");

  EvalArgs eval_args;
  auto* eval_cmd = app.add_subcommand(
      "eval",
      "Retrieval quality on a labelled catalogue: ingest every TSV row (models already stored "
      "are reused), query each model of a class with 2+ members (not 'misc') by its id, and "
      "print the Princeton Shape Benchmark measures (NN, FT, ST, E, DCG) overall and per class, "
      "and the mean query time. TSV: header row; columns class and model (path under --root); "
      "optional id (else the row number) and name. Rows that fail to ingest are listed on "
      "stderr and excluded (exit status stays 0); --json adds k, reused, partial_answers, "
      "ingest_failures and per_class.");
  eval_cmd->add_option("--labels", eval_args.labels, "Labelled TSV")->required();
  eval_cmd->add_option("--root", eval_args.root, "Directory the model paths are relative to")
      ->required();
  eval_cmd->add_option("--matrix", eval_args.matrix,
                       "Also write the N x N distance matrix (TSV row order, nan = unknown)");
  eval_cmd->add_option("-k,--k", eval_args.k,
                       "Hits per query (default: the whole catalogue, at most 10000)");
  eval_cmd->add_option("-j,--jobs", eval_args.jobs,
                       "Parallel ingests (and perturbed searches) (default 2)")
      ->check(CLI::Range(1, 64));
  auto* perturb_opt = eval_cmd->add_option(
      "--perturb", eval_args.perturb,
      "Robustness evaluation (paper sec. 4.3): query with a perturbed copy of each model, "
      "loaded from --root and searched by mesh: similarity (uniform random rotation, "
      "translation up to 10 bounding-box diagonals per axis, scale 0.1..10 log-uniform, "
      "mirrored half of the time), noise (each coordinate moved up to 3% of the diagonal), "
      "noise-axis (up to 3% of the box's extent along that axis) or decimate (20% of the "
      "faces deleted). The original is removed from each ranking "
      "before scoring; --json adds perturb, seed, self_rank1 (fraction of queries whose "
      "original no other hit beat; ties count as first), self_rank1_strict (returned as "
      "hit 1), self_mean_rank (1 + hits strictly closer) and self_missing");
  perturb_opt->check(CLI::IsMember({"similarity", "noise", "noise-axis", "decimate"}));
  eval_cmd->add_option("--seed", eval_args.seed,
                       "Seed of the perturbations (row i uses seed + i; default 1)")
      ->needs(perturb_opt);
  perturb_opt->excludes(eval_cmd->get_option("--matrix"));
  eval_cmd->add_option("--skeleton-weight", eval_args.skeleton_weight,
                       "Queries by id re-ranked by LightField + this x skeleton distance "
                       "(search --skeleton-weight); the catalogue must be ingested through a "
                       "gateway with --shape")
      ->check(CLI::Range(0.0, 10.0))
      ->excludes(perturb_opt);
  eval_cmd->add_option("--rerank-depth", eval_args.rerank_depth,
                       "How many LightField hits each query re-ranks (default 50)")
      ->check(CLI::Range(0, 1000));
  eval_cmd->add_flag("--exhaustive", eval_args.exhaustive,
                     "Every search scores every model with the full match (no early-jump-out "
                     "cascade): the reference the cascade's measures compare with");

  std::vector<Command> commands;
  AddShapeCommands(app, globals, commands);
  AddReconstructCommands(app, globals, commands);

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help and --version exit 0; every usage error exits 2 as documented (CLI11's own
    // codes, e.g. 105 for a value out of range, would mean nothing to a script).
    return app.exit(e) == 0 ? 0 : 2;
  }
  try {
    if (ingest_cmd->parsed()) return RunIngest(globals, ingest);
    if (search_cmd->parsed()) return RunSearch(globals, search);
    if (get_cmd->parsed()) return RunGet(globals, get);
    if (delete_cmd->parsed()) return RunDelete(globals, delete_id);
    if (list_cmd->parsed()) return RunList(globals, list_page);
    if (stats_cmd->parsed()) return RunStats(globals);
    if (health_cmd->parsed()) return RunHealth(globals, health_addresses, health_wait, health_service);
    if (eval_cmd->parsed()) return RunEval(globals, eval_args);
    for (const Command& command : commands) {
      if (command.sub->parsed()) return command.run();
    }
  } catch (const std::exception& e) {
    return Fail(absl::StrCat("internal error: ", e.what()));
  }
  return Fail("no command given (see --help)");
}

}  // namespace
}  // namespace lightbone::cli

int main(int argc, char** argv) { return lightbone::cli::Main(argc, argv); }
