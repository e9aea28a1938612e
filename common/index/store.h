// File: store.h
//
// A shard's durable store: one RocksDB with a column family per kind of value, keyed by
// model id. A Put writes every part in one WriteBatch with the WAL synced, so a model is
// either wholly there after a crash or not at all.
#ifndef LIGHTBONE_COMMON_INDEX_STORE_H_
#define LIGHTBONE_COMMON_INDEX_STORE_H_

#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace lightbone::index {

// Everything a shard keeps about one model. `meta` is opaque here (the service stores
// its serialized ModelMeta); the store never parses it.
struct ModelRecord {
  std::string id;
  std::string meta;
  std::string original;    // the file as ingested
  std::string descriptor;  // kDescriptorBytes
  uint32_t descriptor_version = 0;
  std::string thumbnail;  // PNG
};

// Which parts Get reads; meta is always read.
struct ReadParts {
  bool original = false;
  bool descriptor = false;
  bool thumbnail = false;
};

class ShardStore {
 public:
  // Opens (creating if missing) the RocksDB at `path`. Unavailable/Internal with the
  // RocksDB message when it cannot (locked by another process, corrupt, no permission).
  static absl::StatusOr<std::unique_ptr<ShardStore>> Open(const std::string& path);
  ~ShardStore();

  // Durable before it returns (sync WAL). AlreadyExists when `id` exists and !overwrite.
  // Sets *replaced when an existing model was overwritten.
  absl::Status Put(const ModelRecord& record, bool overwrite, bool* replaced);
  // NotFound for an unknown id.
  absl::StatusOr<ModelRecord> Get(const std::string& id, const ReadParts& parts) const;
  // NotFound for an unknown id. Durable before it returns.
  absl::Status Delete(const std::string& id);
  bool Contains(const std::string& id) const;
  // The meta of each id, in order; an empty optional for an id not stored (e.g. deleted
  // since a search ranked it). One batched lookup, for naming search hits.
  std::vector<std::optional<std::string>> GetMetas(const std::vector<std::string>& ids) const;

  // Calls fn(id, descriptor_version, descriptor) for every model, in id order; stops early
  // and returns fn's error if it returns one.
  absl::Status ForEachDescriptor(
      const std::function<absl::Status(const std::string& id, uint32_t version,
                                       std::string_view descriptor)>& fn) const;
  // Up to `limit` (id, meta) pairs with id > start_after, in id order; *more when others
  // follow.
  absl::StatusOr<std::vector<std::pair<std::string, std::string>>> ListMeta(
      const std::string& start_after, size_t limit, bool* more) const;

  uint64_t ApproximateDiskBytes() const;
  // RocksDB's estimate of the number of stored models (off by the overwrites and deletes
  // not yet compacted); for sizing the index before a rebuild.
  uint64_t ApproximateCount() const;

 private:
  struct Impl;
  explicit ShardStore(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

}  // namespace lightbone::index

#endif  // LIGHTBONE_COMMON_INDEX_STORE_H_
