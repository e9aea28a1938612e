// File: flat_index.h
//
// The in-memory descriptor index of one shard. Descriptors live in one contiguous array
// (kDescriptorBytes per model, slot order), ids in a parallel array, so a scan reads
// memory front to back: the layout the SIMD cascade of a later stage builds on. Search
// scores every model (exhaustive), spread over threads, and keeps a bounded top-k heap.
// Thread-safe: searches share a reader lock; Add/Remove take the writer lock.
#ifndef LIGHTBONE_COMMON_INDEX_FLAT_INDEX_H_
#define LIGHTBONE_COMMON_INDEX_FLAT_INDEX_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/container/flat_hash_set.h"
#include "absl/status/status.h"
#include "absl/synchronization/mutex.h"
#include "common/index/topk.h"
#include "common/lfd/layout.h"

namespace lightbone::index {

struct SearchOptions {
  size_t k = 10;
  absl::flat_hash_set<std::string> exclude_ids;
  int threads = 0;  // 0: hardware concurrency
  // Match every model exactly, skipping any early rejection (CascadeIndex); FlatIndex
  // always does.
  bool exhaustive = false;
};

// Interface for the ways of searching a shard (faiss's Index is the model): the flat
// exhaustive scan and the early-jump-out cascade (cascade_index.h).
class ShardIndex {
 public:
  virtual ~ShardIndex() = default;
  // Inserts or replaces `id`'s descriptor (kDescriptorBytes bytes).
  virtual void Add(const std::string& id, const uint8_t* descriptor) = 0;
  // False when `id` was not indexed.
  virtual bool Remove(const std::string& id) = 0;
  // Room for `models` without reallocating (a hint, e.g. the store's count at start-up).
  virtual void Reserve(size_t models) {}
  virtual size_t size() const = 0;
  virtual size_t MemoryBytes() const = 0;
  // Ascending distance, ties by ascending id; at most options.k hits.
  virtual std::vector<SearchHit> SearchModel(const uint8_t* query,
                                             const SearchOptions& options) const = 0;
  // Several descriptors of one query (e.g. the model under other camera orientations):
  // a model's distance is the minimum over them. Empty `queries`: no hits. The default
  // merges one search per query, which is exact: a model in the top k by its minimum
  // is in the top k of the query that attains it.
  virtual std::vector<SearchHit> SearchModels(const std::vector<const uint8_t*>& queries,
                                              const SearchOptions& options) const;
  // `count` sketch records (kImageStride bytes each).
  virtual std::vector<SearchHit> SearchSketch(const uint8_t* sketch, int count,
                                              const SearchOptions& options) const = 0;
};

class FlatIndex final : public ShardIndex {
 public:
  void Add(const std::string& id, const uint8_t* descriptor) override;
  bool Remove(const std::string& id) override;
  void Reserve(size_t models) override;
  size_t size() const override;
  size_t MemoryBytes() const override;
  std::vector<SearchHit> SearchModel(const uint8_t* query,
                                     const SearchOptions& options) const override;
  // One scan, each model scored by the minimum over the queries.
  std::vector<SearchHit> SearchModels(const std::vector<const uint8_t*>& queries,
                                      const SearchOptions& options) const override;
  std::vector<SearchHit> SearchSketch(const uint8_t* sketch, int count,
                                      const SearchOptions& options) const override;

 private:
  // Scores every model with score(descriptor); splits across threads only when each gets
  // at least `min_per_thread` models.
  template <typename Score>
  std::vector<SearchHit> Scan(const SearchOptions& options, size_t min_per_thread,
                              Score score) const;

  // absl::Mutex, not std::shared_mutex: glibc's rwlock prefers readers, so a steady
  // stream of searches would starve Add/Remove; absl::Mutex lets a waiting writer in.
  mutable absl::Mutex mu_;
  std::vector<uint8_t> descriptors_ ABSL_GUARDED_BY(mu_);  // size() * kDescriptorBytes
  std::vector<std::string> ids_ ABSL_GUARDED_BY(mu_);      // slot -> id
  absl::flat_hash_map<std::string, size_t> slots_ ABSL_GUARDED_BY(mu_);  // id -> slot
};

}  // namespace lightbone::index

#endif  // LIGHTBONE_COMMON_INDEX_FLAT_INDEX_H_
