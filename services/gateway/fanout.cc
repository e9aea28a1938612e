#include "services/gateway/fanout.h"

#include <grpcpp/grpcpp.h>

#include <cmath>
#include <utility>

#include "absl/container/flat_hash_map.h"
#include "common/index/topk.h"
#include "common/service/grpc_status.h"
#include "lightbone/v1/shard.grpc.pb.h"

namespace lightbone::gateway {
namespace {

class GrpcShardClient final : public ShardClient {
 public:
  GrpcShardClient(std::string address, std::shared_ptr<grpc::Channel> channel)
      : address_(std::move(address)), stub_(v1::ShardService::NewStub(std::move(channel))) {}

  const std::string& address() const override { return address_; }

  void Put(const v1::PutRequest& request, absl::Time deadline,
           Done<v1::PutResponse> done) override {
    Start(request, deadline, std::move(done), [](auto* async, auto* ctx, auto* req, auto* resp,
                                                 auto cb) { async->Put(ctx, req, resp, cb); });
  }
  void Get(const v1::GetRequest& request, absl::Time deadline,
           Done<v1::GetResponse> done) override {
    Start(request, deadline, std::move(done), [](auto* async, auto* ctx, auto* req, auto* resp,
                                                 auto cb) { async->Get(ctx, req, resp, cb); });
  }
  void Delete(const v1::DeleteRequest& request, absl::Time deadline,
              Done<v1::DeleteResponse> done) override {
    Start(request, deadline, std::move(done),
          [](auto* async, auto* ctx, auto* req, auto* resp, auto cb) {
            async->Delete(ctx, req, resp, cb);
          });
  }
  void Search(const v1::ShardSearchRequest& request, absl::Time deadline,
              Done<v1::ShardSearchResponse> done) override {
    Start(request, deadline, std::move(done),
          [](auto* async, auto* ctx, auto* req, auto* resp, auto cb) {
            async->Search(ctx, req, resp, cb);
          });
  }
  void List(const v1::ListRequest& request, absl::Time deadline,
            Done<v1::ListResponse> done) override {
    Start(request, deadline, std::move(done), [](auto* async, auto* ctx, auto* req, auto* resp,
                                                 auto cb) { async->List(ctx, req, resp, cb); });
  }
  void Stats(const v1::ShardStatsRequest& request, absl::Time deadline,
             Done<v1::ShardStatsResponse> done) override {
    Start(request, deadline, std::move(done),
          [](auto* async, auto* ctx, auto* req, auto* resp, auto cb) {
            async->Stats(ctx, req, resp, cb);
          });
  }

 private:
  // Owns everything a callback call needs until its completion runs.
  template <typename Req, typename Resp, typename Invoke>
  void Start(const Req& request, absl::Time deadline, Done<Resp> done, Invoke invoke) {
    struct Call {
      grpc::ClientContext ctx;
      Req request;
      Resp response;
      Done<Resp> done;
    };
    auto* call = new Call;
    call->request = request;
    call->done = std::move(done);
    call->ctx.set_deadline(absl::ToChronoTime(deadline));
    invoke(stub_->async(), &call->ctx, &call->request, &call->response,
           std::function<void(grpc::Status)>([call](grpc::Status status) {
             if (status.ok()) {
               call->done(std::move(call->response));
             } else {
               call->done(service::ToAbslStatus(status));
             }
             delete call;
           }));
  }

  std::string address_;
  std::unique_ptr<v1::ShardService::Stub> stub_;
};

}  // namespace

std::shared_ptr<grpc::Channel> MakeChannel(const std::string& address, int max_message_bytes) {
  grpc::ChannelArguments args;
  args.SetMaxReceiveMessageSize(max_message_bytes);
  args.SetMaxSendMessageSize(max_message_bytes);
  // A restarted peer is used again within about a second: gRPC's default reconnect
  // backoff grows to two minutes, during which every call to that peer fails at once.
  args.SetInt(GRPC_ARG_INITIAL_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MIN_RECONNECT_BACKOFF_MS, 100);
  args.SetInt(GRPC_ARG_MAX_RECONNECT_BACKOFF_MS, 1000);
  return grpc::CreateCustomChannel(address, grpc::InsecureChannelCredentials(), args);
}

std::unique_ptr<ShardClient> NewGrpcShardClient(std::string address,
                                                std::shared_ptr<grpc::Channel> channel) {
  return std::make_unique<GrpcShardClient>(std::move(address), std::move(channel));
}

MergedSearch MergeShardSearches(
    const std::vector<absl::StatusOr<v1::ShardSearchResponse>>& answers,
    const std::vector<std::string>& addresses, size_t k) {
  MergedSearch merged;
  std::vector<std::vector<index::SearchHit>> lists;
  absl::flat_hash_map<std::string, std::string> names;
  // Stored skeleton signatures of the hits (shard searches with want_skeleton).
  absl::flat_hash_map<std::string, v1::SkeletonSignature> skeletons;
  for (size_t shard = 0; shard < answers.size(); ++shard) {
    const auto& answer = answers[shard];
    if (!answer.ok()) {
      v1::ShardFailure* failure = &merged.failures.emplace_back();
      failure->set_shard(static_cast<uint32_t>(shard));
      if (shard < addresses.size()) failure->set_address(addresses[shard]);
      failure->set_code(static_cast<int32_t>(answer.status().code()));
      failure->set_message(std::string(answer.status().message()));
      continue;
    }
    ++merged.answered;
    std::vector<index::SearchHit>& list = lists.emplace_back();
    list.reserve(answer->hits_size());
    for (const v1::Hit& hit : answer->hits()) {
      // Shard distances are integers (sums of 8-bit L1 differences) carried as doubles.
      const double d = std::max(0.0, std::round(hit.distance()));
      list.push_back({hit.id(), d >= 4294967295.0 ? 4294967295u : static_cast<uint32_t>(d)});
      names.try_emplace(hit.id(), hit.name());
      if (hit.has_skeleton()) skeletons.try_emplace(hit.id(), hit.skeleton());
    }
  }
  for (index::SearchHit& hit : index::MergeTopK(std::move(lists), k)) {
    v1::Hit* out = &merged.hits.emplace_back();
    out->set_distance(static_cast<double>(hit.distance));
    out->set_name(names[hit.id]);
    if (auto it = skeletons.find(hit.id); it != skeletons.end()) {
      *out->mutable_skeleton() = std::move(it->second);
    }
    out->set_id(std::move(hit.id));
  }
  return merged;
}

}  // namespace lightbone::gateway
