// File: output.h
//
// What the `lightbone` commands print, kept apart from gRPC so the shapes are unit-tested:
// the search answer as a table or JSON, and the set of mesh files an ingest walks.
#ifndef LIGHTBONE_CLIENTS_CLI_OUTPUT_H_
#define LIGHTBONE_CLIENTS_CLI_OUTPUT_H_

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/statusor.h"
#include "nlohmann/json.hpp"

namespace lightbone::cli {

struct SearchRow {
  std::string id;
  std::string name;
  double distance = 0;
  // Re-ranked searches: the combined distance's parts.
  double lightfield_distance = 0;
  double skeleton_distance = 0;
};

struct SearchFailure {
  uint32_t shard = 0;
  std::string address;
  std::string error;  // "UNAVAILABLE: ..."
};

struct SearchSummary {
  std::vector<SearchRow> results;
  bool partial = false;
  uint32_t shards_answered = 0;
  uint32_t shards_total = 0;
  std::vector<SearchFailure> failures;
  double describe_ms = 0;
  double search_ms = 0;
  // Mesh queries: described also with eroded silhouettes (its surface was rough).
  bool query_eroded = false;
  double query_fold_degrees = 0;
  bool mesh_query = false;
  // The search asked for the skeleton re-ranking; whether it happened and the gateway's
  // note.
  bool skeleton_requested = false;
  bool skeleton_reranked = false;
  std::string skeleton_note;
};

// Exactly {"results":[{"id","name","distance"}...],"partial","shards_answered",
// "shards_total"} in that order, then "failures", "describe_ms", "search_ms", and for mesh
// queries "query_eroded", "query_fold_degrees"; when the skeleton re-ranking was asked for,
// "skeleton_reranked", "skeleton_note" and each result's "lightfield_distance" and
// "skeleton_distance".
nlohmann::ordered_json SearchJson(const SearchSummary& summary);

// A ranked table (rank, distance, id, name), then "partial: answered n/m shards" and the
// failed shards when the answer is partial.
std::string SearchTable(const SearchSummary& summary);

// Mesh file extensions ingest picks up in directories (lower case, no dot).
bool IsMeshExtension(std::string_view extension);

struct MeshFileEntry {
  std::string path;      // as found
  std::string id;        // derived id; empty for a single file (the gateway derives it)
};

// The files to ingest for each argument: a regular file as is (id left empty); a directory
// recursively, every file with a mesh extension (any case), in path order, its id the
// path relative to that directory without the extension, '/'-separated. NotFound for an
// argument that does not exist.
absl::StatusOr<std::vector<MeshFileEntry>> CollectMeshFiles(const std::vector<std::string>& args);

// "1m05s", "3.2s": a short human duration.
std::string FormatDuration(double seconds);

}  // namespace lightbone::cli

#endif  // LIGHTBONE_CLIENTS_CLI_OUTPUT_H_
