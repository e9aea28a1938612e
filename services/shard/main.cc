// File: main.cc
//
// lightbone-shard: one partition of the catalogue. Opens (or creates) the RocksDB in
// --data_dir, rebuilds the in-memory index from it, then serves ShardService on --addr
// until SIGTERM/SIGINT.
#include <cstdio>
#include <string>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/flags/usage_config.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/service/server.h"
#include "services/shard/handlers.h"
#include "services/shard/service.h"

ABSL_FLAG(std::string, addr, "127.0.0.1:50053", "host:port to serve ShardService on.");
ABSL_FLAG(std::string, data_dir, "",
          "Folder of this shard's RocksDB (required; created if missing).");
ABSL_FLAG(std::string, index, "cascade",
          "Search index: cascade (the early-jump-out cascade of sec. 3.2: exact distances, "
          "recall@10 >= 0.99 of the exhaustive ranking, several times faster on large "
          "shards) or flat (exhaustive scan). Requests with exhaustive=true are matched "
          "fully by either.");
ABSL_FLAG(int, search_threads, 0,
          "Threads scanning the index per search (0: one per hardware thread).");

int main(int argc, char** argv) {
  lightbone::service::BlockTerminationSignals();
  absl::SetProgramUsageMessage(
      "Lightbone shard server: stores models durably in RocksDB and answers LightField "
      "similarity searches over them.\n"
      "Usage: lightbone-shard --data_dir=DIR [--addr=127.0.0.1:50053] [--index=cascade|flat] "
      "[--search_threads=N]");
  // --help lists this binary's flags and the common server flags (absl's default matches
  // flags by the program's file name, which is not main.cc's).
  absl::FlagsUsageConfig usage;
  usage.contains_help_flags = [](absl::string_view file) {
    return absl::StrContains(file, "services/shard/") || absl::StrContains(file, "common/service/");
  };
  usage.contains_helpshort_flags = usage.contains_help_flags;
  absl::SetFlagsUsageConfig(usage);
  absl::ParseCommandLine(argc, argv);
  constexpr char kName[] = "lightbone-shard";

  const std::string data_dir = absl::GetFlag(FLAGS_data_dir);
  if (data_dir.empty()) {
    std::fprintf(stderr, "%s: --data_dir is required (see --help)\n", kName);
    return 2;
  }
  const auto kind = lightbone::shard::ParseIndexKind(absl::GetFlag(FLAGS_index));
  if (!kind.ok()) {
    std::fprintf(stderr, "%s: --index: %s\n", kName, std::string(kind.status().message()).c_str());
    return 2;
  }
  auto state = lightbone::shard::OpenShard(data_dir, *kind);
  if (!state.ok()) {
    lightbone::service::LogEvent(kName, "open_failed", state.status().ToString());
    std::fprintf(stderr, "%s: %s\n", kName, state.status().ToString().c_str());
    return 1;
  }
  (*state)->search_threads = absl::GetFlag(FLAGS_search_threads);
  const auto& rebuild = (*state)->rebuild;
  if (rebuild.skipped > 0) {
    lightbone::service::LogEvent(
        kName, "skipped_descriptors",
        absl::StrCat(rebuild.skipped, " models not indexed (re-ingest them): ",
                     absl::StrJoin(rebuild.skipped_examples, "; ")));
  }
  lightbone::service::LogEvent(
      kName, "started",
      absl::StrCat("data_dir ", data_dir, ", ", rebuild.loaded, " models indexed in ",
                   (*state)->startup_ms, " ms (index rebuild ", rebuild.milliseconds,
                   " ms), ", absl::GetFlag(FLAGS_index), " index ", (*state)->index->MemoryBytes(),
                   " bytes"));

  lightbone::shard::ShardServiceImpl svc(state->get());
  const absl::Status served = lightbone::service::ServeUntilSignal(
      lightbone::service::ServerOptionsFromFlags(kName, absl::GetFlag(FLAGS_addr)), {&svc});
  if (!served.ok()) {
    std::fprintf(stderr, "%s: %s\n", kName, served.ToString().c_str());
    return 1;
  }
  return 0;
}
