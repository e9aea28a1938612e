// File: handlers.h
//
// The shard service's request handling, free of gRPC server types so it is tested with
// no server at all: each Handle* validates its request, calls the index library
// (common/index) and fills the response, returning an absl::Status whose code and
// message go on the wire unchanged.
#ifndef LIGHTBONE_SERVICES_SHARD_HANDLERS_H_
#define LIGHTBONE_SERVICES_SHARD_HANDLERS_H_

#include <array>
#include <cstddef>
#include <memory>
#include <mutex>
#include <string>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/index/cascade_index.h"
#include "common/index/flat_index.h"
#include "common/index/rebuild.h"
#include "common/index/store.h"
#include "lightbone/v1/shard.pb.h"

namespace lightbone::shard {

// Request limits (messages name them when exceeded).
inline constexpr size_t kMaxIdBytes = 512;
inline constexpr size_t kMaxK = 10000;
inline constexpr size_t kMaxListLimit = 10000;
inline constexpr size_t kDefaultListLimit = 1000;
inline constexpr int kMaxSketchImages = 16;
inline constexpr size_t kMaxThumbnailBytes = 4 << 20;
inline constexpr size_t kMaxExcludeIds = 10000;
inline constexpr int kMaxExtraLfd = 63;  // query-side extra orientations per search

// Which ShardIndex searches the shard: the early-jump-out cascade of sec. 3.2 (the
// default: exact distances for the models it keeps, recall@10 >= 0.99 of the exhaustive
// ranking, see common/index/cascade_index.h) or the flat exhaustive scan. Either answers
// ShardSearchRequest.exhaustive with the full match on every model.
enum class IndexKind { kFlat, kCascade };

// "flat" / "cascade" (flag values); InvalidArgument otherwise.
absl::StatusOr<IndexKind> ParseIndexKind(const std::string& name);

// One shard: its durable store and the index derived from it.
struct ShardState {
  std::unique_ptr<index::ShardStore> store;
  std::unique_ptr<index::ShardIndex> index;  // never null after OpenShard
  index::RebuildStats rebuild;  // how the index was filled at open
  double startup_ms = 0;        // store open + index rebuild
  int search_threads = 0;       // per search; 0: hardware concurrency (--search_threads)

  // A write of one id (store, then index) holds that id's stripe, so concurrent Put and
  // Delete of the same id leave the index agreeing with the store.
  std::mutex& StripeFor(const std::string& id);

 private:
  std::array<std::mutex, 64> stripes_;
};

// Opens the store in `data_dir` (creating the folder if missing) and rebuilds an index of
// `kind` from it; descriptors of another version are skipped and counted in
// state->rebuild.
absl::StatusOr<std::unique_ptr<ShardState>> OpenShard(const std::string& data_dir,
                                                      IndexKind kind = IndexKind::kCascade);

// InvalidArgument naming the problem, or OK.
absl::Status ValidateId(const std::string& id);

absl::Status HandlePut(ShardState* state, const v1::PutRequest& request, v1::PutResponse* response);
absl::Status HandleGet(ShardState* state, const v1::GetRequest& request, v1::GetResponse* response);
absl::Status HandleDelete(ShardState* state, const v1::DeleteRequest& request,
                          v1::DeleteResponse* response);
// An lfd query is searched with `lfd` and every `extra_lfd` (a model's distance is the
// minimum over them); `exhaustive` matches every model fully, skipping the cascade.
absl::Status HandleSearch(ShardState* state, const v1::ShardSearchRequest& request,
                          v1::ShardSearchResponse* response);
absl::Status HandleList(ShardState* state, const v1::ListRequest& request,
                        v1::ListResponse* response);
absl::Status HandleStats(ShardState* state, const v1::ShardStatsRequest& request,
                         v1::ShardStatsResponse* response);

}  // namespace lightbone::shard

#endif  // LIGHTBONE_SERVICES_SHARD_HANDLERS_H_
