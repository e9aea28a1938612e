#include "clients/cli/output.h"

#include <algorithm>
#include <filesystem>
#include <system_error>

#include "absl/strings/ascii.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace lightbone::cli {

namespace fs = std::filesystem;

nlohmann::ordered_json SearchJson(const SearchSummary& summary) {
  nlohmann::ordered_json out = nlohmann::ordered_json::object();
  nlohmann::ordered_json results = nlohmann::ordered_json::array();
  for (const SearchRow& row : summary.results) {
    nlohmann::ordered_json hit = nlohmann::ordered_json::object();
    hit["id"] = row.id;
    hit["name"] = row.name;
    hit["distance"] = row.distance;
    if (summary.skeleton_reranked) {
      hit["lightfield_distance"] = row.lightfield_distance;
      hit["skeleton_distance"] = row.skeleton_distance;
    }
    results.push_back(std::move(hit));
  }
  out["results"] = std::move(results);
  out["partial"] = summary.partial;
  out["shards_answered"] = summary.shards_answered;
  out["shards_total"] = summary.shards_total;
  nlohmann::ordered_json failures = nlohmann::ordered_json::array();
  for (const SearchFailure& f : summary.failures) {
    failures.push_back({{"shard", f.shard}, {"address", f.address}, {"error", f.error}});
  }
  out["failures"] = std::move(failures);
  out["describe_ms"] = summary.describe_ms;
  out["search_ms"] = summary.search_ms;
  if (summary.mesh_query) {
    out["query_eroded"] = summary.query_eroded;
    out["query_fold_degrees"] = summary.query_fold_degrees;
  }
  if (summary.skeleton_requested) {
    out["skeleton_reranked"] = summary.skeleton_reranked;
    out["skeleton_note"] = summary.skeleton_note;
  }
  return out;
}

std::string SearchTable(const SearchSummary& summary) {
  size_t id_width = 2;
  for (const SearchRow& row : summary.results) id_width = std::max(id_width, row.id.size());
  std::string out;
  if (summary.skeleton_reranked) {
    // Combined distances are of order 1: more digits, and the LightField part beside them.
    out = absl::StrFormat("%4s  %10s  %10s  %8s  %-*s  %s\n", "rank", "combined", "lightfield",
                          "skeleton", id_width, "id", "name");
    for (size_t i = 0; i < summary.results.size(); ++i) {
      const SearchRow& row = summary.results[i];
      absl::StrAppendFormat(&out, "%4d  %10.4f  %10.0f  %8.3f  %-*s  %s\n", i + 1, row.distance,
                            row.lightfield_distance, row.skeleton_distance, id_width, row.id,
                            row.name);
    }
  } else {
    out = absl::StrFormat("%4s  %10s  %-*s  %s\n", "rank", "distance", id_width, "id", "name");
    for (size_t i = 0; i < summary.results.size(); ++i) {
      const SearchRow& row = summary.results[i];
      absl::StrAppendFormat(&out, "%4d  %10.0f  %-*s  %s\n", i + 1, row.distance, id_width,
                            row.id, row.name);
    }
  }
  if (summary.results.empty()) out += "(no matches)\n";
  if (summary.skeleton_requested && !summary.skeleton_note.empty()) {
    absl::StrAppendFormat(&out, "(skeleton: %s)\n", summary.skeleton_note);
  }
  if (summary.mesh_query && summary.query_eroded) {
    absl::StrAppendFormat(&out,
                          "(rough query surface, folds %.0f degrees: also matched with eroded "
                          "silhouettes)\n",
                          summary.query_fold_degrees);
  }
  if (summary.partial) {
    absl::StrAppendFormat(&out, "partial: answered %d/%d shards\n", summary.shards_answered,
                          summary.shards_total);
    for (const SearchFailure& f : summary.failures) {
      absl::StrAppendFormat(&out, "  shard %d (%s): %s\n", f.shard, f.address, f.error);
    }
  }
  return out;
}

bool IsMeshExtension(std::string_view extension) {
  static const char* const kExtensions[] = {"obj", "off", "ply", "stl", "gltf",
                                            "glb", "dae", "3ds", "fbx"};
  const std::string lower = absl::AsciiStrToLower(std::string(extension));
  for (const char* e : kExtensions) {
    if (lower == e) return true;
  }
  return false;
}

absl::StatusOr<std::vector<MeshFileEntry>> CollectMeshFiles(const std::vector<std::string>& args) {
  std::vector<MeshFileEntry> out;
  for (const std::string& arg : args) {
    std::error_code ec;
    const fs::file_status status = fs::status(arg, ec);
    if (ec || !fs::exists(status)) {
      return absl::NotFoundError(absl::StrCat("no such file or directory: ", arg));
    }
    if (!fs::is_directory(status)) {
      out.push_back({arg, ""});
      continue;
    }
    std::vector<MeshFileEntry> found;
    const fs::path root(arg);
    for (fs::recursive_directory_iterator it(root, fs::directory_options::skip_permission_denied, ec), end;
         !ec && it != end; it.increment(ec)) {
      if (!it->is_regular_file(ec)) continue;
      const fs::path& path = it->path();
      std::string ext = path.extension().string();
      if (ext.empty() || !IsMeshExtension(ext.substr(1))) continue;
      fs::path rel = path.lexically_relative(root);
      rel.replace_extension();
      found.push_back({path.string(), rel.generic_string()});
    }
    if (ec) return absl::UnavailableError(absl::StrCat("cannot walk ", arg, ": ", ec.message()));
    std::sort(found.begin(), found.end(),
              [](const MeshFileEntry& a, const MeshFileEntry& b) { return a.path < b.path; });
    out.insert(out.end(), found.begin(), found.end());
  }
  return out;
}

std::string FormatDuration(double seconds) {
  if (!(seconds >= 0)) return "?";
  if (seconds < 60) return absl::StrFormat("%.1fs", seconds);
  const long total = static_cast<long>(seconds + 0.5);
  if (total < 3600) return absl::StrFormat("%dm%02ds", total / 60, total % 60);
  return absl::StrFormat("%dh%02dm", total / 3600, (total / 60) % 60);
}

}  // namespace lightbone::cli
