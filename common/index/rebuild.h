// File: rebuild.h
//
// Filling a shard's in-memory index from its store at start-up.
#ifndef LIGHTBONE_COMMON_INDEX_REBUILD_H_
#define LIGHTBONE_COMMON_INDEX_REBUILD_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/index/flat_index.h"
#include "common/index/store.h"

namespace lightbone::index {

struct RebuildStats {
  size_t loaded = 0;
  // Descriptors not indexed: another layout version, or not kDescriptorBytes long. The
  // models stay in the store (re-ingest them to index them again).
  size_t skipped = 0;
  std::vector<std::string> skipped_examples;  // up to 10 "id: reason" lines
  double milliseconds = 0;
};

// Adds every stored descriptor of `version` to `index` (in id order).
absl::StatusOr<RebuildStats> RebuildIndex(const ShardStore& store, uint32_t version,
                                          ShardIndex* index);

}  // namespace lightbone::index

#endif  // LIGHTBONE_COMMON_INDEX_REBUILD_H_
