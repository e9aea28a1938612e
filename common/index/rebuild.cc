// File: rebuild.cc
//
// The index is derived state: the store is the truth, so start-up replays every
// descriptor into the index. Stale versions are skipped rather than fatal, so a shard
// upgraded to new features still serves (and reports) what it cannot rank.
#include "common/index/rebuild.h"

#include <chrono>

#include "absl/strings/str_cat.h"
#include "common/lfd/layout.h"

namespace lightbone::index {

absl::StatusOr<RebuildStats> RebuildIndex(const ShardStore& store, uint32_t version,
                                          ShardIndex* index) {
  const auto start = std::chrono::steady_clock::now();
  RebuildStats stats;
  auto skip = [&stats](const std::string& id, std::string reason) {
    ++stats.skipped;
    if (stats.skipped_examples.size() < 10) {
      stats.skipped_examples.push_back(absl::StrCat(id, ": ", reason));
    }
  };
  // One allocation up front: growing the descriptor array step by step touches several
  // times its size in fresh pages, which dominated start-up before.
  index->Reserve(store.ApproximateCount());
  absl::Status s = store.ForEachDescriptor(
      [&](const std::string& id, uint32_t v, std::string_view bytes) -> absl::Status {
        if (v != version) {
          skip(id, absl::StrCat("descriptor version ", v, ", shard expects ", version));
        } else if (bytes.size() != lfd::kDescriptorBytes) {
          skip(id, absl::StrCat("descriptor of ", bytes.size(), " bytes, expected ",
                                lfd::kDescriptorBytes));
        } else {
          index->Add(id, reinterpret_cast<const uint8_t*>(bytes.data()));
          ++stats.loaded;
        }
        return absl::OkStatus();
      });
  if (!s.ok()) return s;
  stats.milliseconds =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return stats;
}

}  // namespace lightbone::index
