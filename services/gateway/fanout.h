// File: fanout.h
//
// How the gateway talks to shards. ShardClient is the narrow interface the gateway uses
// (one per shard, every call asynchronous with an absolute deadline); the gRPC
// implementation wraps the generated stub's callback API. CallAll starts one call per
// shard at once and waits for all of them, so a fan-out takes as long as the slowest
// shard, bounded by the deadline. MergeShardSearches is the pure merge of the per-shard
// answers (index::MergeTopK) with the partial-answer bookkeeping.
#ifndef LIGHTBONE_SERVICES_GATEWAY_FANOUT_H_
#define LIGHTBONE_SERVICES_GATEWAY_FANOUT_H_

#include <cstddef>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/synchronization/blocking_counter.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/time.h"
#include "lightbone/v1/gateway.pb.h"
#include "lightbone/v1/shard.pb.h"

namespace grpc {
class Channel;
}

namespace lightbone::gateway {

template <typename T>
using Done = std::function<void(absl::StatusOr<T>)>;

// One shard. Each method starts a call that ends by `deadline` and runs `done` exactly
// once, on any thread, with the reply or the error (its code as gRPC gave it). `done` must
// not block.
class ShardClient {
 public:
  virtual ~ShardClient() = default;
  virtual const std::string& address() const = 0;
  virtual void Put(const v1::PutRequest& request, absl::Time deadline,
                   Done<v1::PutResponse> done) = 0;
  virtual void Get(const v1::GetRequest& request, absl::Time deadline,
                   Done<v1::GetResponse> done) = 0;
  virtual void Delete(const v1::DeleteRequest& request, absl::Time deadline,
                      Done<v1::DeleteResponse> done) = 0;
  virtual void Search(const v1::ShardSearchRequest& request, absl::Time deadline,
                      Done<v1::ShardSearchResponse> done) = 0;
  virtual void List(const v1::ListRequest& request, absl::Time deadline,
                    Done<v1::ListResponse> done) = 0;
  virtual void Stats(const v1::ShardStatsRequest& request, absl::Time deadline,
                     Done<v1::ShardStatsResponse> done) = 0;
};

// A channel with Lightbone's message-size limits in both directions and a reconnect
// backoff capped at 1 s. Created once per peer at start; gRPC reconnects it as needed.
std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address, int max_message_bytes);

// A ShardClient over a gRPC channel (`address` is only for messages).
std::unique_ptr<ShardClient> NewGrpcShardClient(std::string address,
                                                std::shared_ptr<grpc::Channel> channel);

// Runs call(i, done_i) for every i in [0, n) at once and returns the n outcomes in order
// once every call has ended (each call's own deadline bounds the wait).
template <typename T>
std::vector<absl::StatusOr<T>> CallAll(size_t n,
                                       const std::function<void(size_t, Done<T>)>& call) {
  std::vector<absl::StatusOr<T>> results(n, absl::UnknownError("call did not run"));
  absl::BlockingCounter pending(static_cast<int>(n));
  for (size_t i = 0; i < n; ++i) {
    call(i, [&results, &pending, i](absl::StatusOr<T> result) {
      results[i] = std::move(result);
      pending.DecrementCount();
    });
  }
  pending.Wait();
  return results;
}

// One call, waited for.
template <typename T>
absl::StatusOr<T> CallOne(const std::function<void(Done<T>)>& call) {
  absl::StatusOr<T> result = absl::UnknownError("call did not run");
  absl::Notification finished;
  call([&result, &finished](absl::StatusOr<T> r) {
    result = std::move(r);
    finished.Notify();
  });
  finished.WaitForNotification();
  return result;
}

// The merge of a search fan-out.
struct MergedSearch {
  std::vector<v1::Hit> hits;                // global top k, HitBefore order
  std::vector<v1::ShardFailure> failures;   // in shard order
  uint32_t answered = 0;
};

// Merges the answers of shards 0..n-1 (`addresses[i]` names shard i) into the top `k`
// with index::MergeTopK (ascending distance, ties by id; distances are the shards' integer
// LightField distances carried as doubles, unchanged). Failed shards become failures with
// their code and message.
MergedSearch MergeShardSearches(const std::vector<absl::StatusOr<v1::ShardSearchResponse>>& answers,
                                const std::vector<std::string>& addresses, size_t k);

}  // namespace lightbone::gateway

#endif  // LIGHTBONE_SERVICES_GATEWAY_FANOUT_H_
