// File: service.h
//
// The gateway: Lightbone's public API (protos/lightbone/v1/gateway.proto). Stateless. It
// routes each model to its shard (routing.h), gets descriptors from the descriptor
// service, fans searches out to every shard in parallel and merges them (fanout.h).
// Every outbound call carries a deadline, bounded by the caller's own.
#ifndef LIGHTBONE_SERVICES_GATEWAY_SERVICE_H_
#define LIGHTBONE_SERVICES_GATEWAY_SERVICE_H_

#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/time/time.h"
#include "lightbone/v1/descriptor.grpc.pb.h"
#include "lightbone/v1/gateway.grpc.pb.h"
#include "lightbone/v1/shape.grpc.pb.h"
#include "grpc/health/v1/health.grpc.pb.h"
#include "services/gateway/fanout.h"

namespace lightbone::gateway {

struct GatewayOptions {
  std::string descriptor_address;               // for ClusterStatus and messages
  absl::Duration shard_timeout = absl::Seconds(5);
  absl::Duration describe_timeout = absl::Seconds(120);
  absl::Duration status_timeout = absl::Seconds(2);
  // Largest number of hits a search may ask for.
  uint32_t max_k = 10000;
  // Mesh queries are described in this many camera orientations (ExtractRequest.
  // query_orientations; 1 = the stored descriptor only) and the shards score each model
  // by the smallest distance over them (ShardSearchRequest.extra_lfd). At most
  // lfd::kMaxQueryOrientations (16).
  uint32_t query_orientations = 1;
  // Mesh queries whose surface is rough (a quarter of its edge length folds by more than
  // query_erosion_min_fold_degrees; 0 = every query) are also described with their
  // silhouettes eroded by this many pixels (ExtractRequest.query_erosion; 0 = never), one
  // more descriptor the shards take the minimum over, so that a query with surface noise
  // still finds its kind while clean queries are described as stored. At most
  // lfd::kMaxQueryErosion (16). Defaults: BENCHMARKS.md "Vertex noise: rough queries only".
  uint32_t query_erosion = 3;
  float query_erosion_min_fold_degrees = 15;
  // With a shape service (lightbone-gateway --shape): each ingested model's RBF skeleton
  // is extracted (in parallel with its descriptor, bounded by this deadline) and its
  // signature stored with the model; searches may then re-rank by the combined
  // LightField + skeleton distance (SearchRequest.skeleton_weight).
  std::string shape_address;
  absl::Duration skeleton_timeout = absl::Seconds(30);
  // Re-ranked searches: the skeleton term's split histogram : scalars = 1 : this
  // (CombinedRankOptions::scalar_share).
  double skeleton_scalar_share = 2.0;
};

class GatewayServiceImpl final : public v1::GatewayService::Service {
 public:
  // `shards[i]` is shard i. Precondition: at least one shard.
  // `shape` may be null: no skeleton signatures at ingest, and re-ranked searches fail
  // with FAILED_PRECONDITION for mesh queries.
  GatewayServiceImpl(GatewayOptions options, std::shared_ptr<grpc::Channel> descriptor,
                     std::vector<std::unique_ptr<ShardClient>> shards,
                     std::shared_ptr<grpc::Channel> shape = nullptr);

  grpc::Status Ingest(grpc::ServerContext* ctx, const v1::IngestRequest* request,
                      v1::IngestResponse* response) override;
  grpc::Status Search(grpc::ServerContext* ctx, const v1::SearchRequest* request,
                      v1::SearchResponse* response) override;
  grpc::Status GetModel(grpc::ServerContext* ctx, const v1::GetModelRequest* request,
                        v1::GetModelResponse* response) override;
  grpc::Status ListModels(grpc::ServerContext* ctx, const v1::ListModelsRequest* request,
                          v1::ListModelsResponse* response) override;
  grpc::Status Delete(grpc::ServerContext* ctx, const v1::DeleteModelRequest* request,
                      v1::DeleteModelResponse* response) override;
  grpc::Status ClusterStatus(grpc::ServerContext* ctx, const v1::ClusterStatusRequest* request,
                             v1::ClusterStatusResponse* response) override;

 private:
  absl::Status DoIngest(absl::Time deadline, const v1::IngestRequest& request,
                        v1::IngestResponse* response);
  absl::Status DoSearch(grpc::ServerContext* ctx, absl::Time deadline,
                        const v1::SearchRequest& request, v1::SearchResponse* response);
  absl::Status DoGetModel(absl::Time deadline, const v1::GetModelRequest& request,
                          v1::GetModelResponse* response);
  absl::Status DoListModels(absl::Time deadline, const v1::ListModelsRequest& request,
                            v1::ListModelsResponse* response);
  absl::Status DoDelete(absl::Time deadline, const v1::DeleteModelRequest& request);
  void DoClusterStatus(absl::Time deadline, v1::ClusterStatusResponse* response);

  // The query descriptor of a search, and the ids its hits must not include.
  // Also fills `response`'s query_eroded and query_fold_degrees for mesh queries.
  // With `query_skeleton` non-null, also the query's skeleton signature (left unset, with
  // *skeleton_note saying why, when it has none).
  absl::Status Describe(absl::Time deadline, const v1::SearchRequest& request,
                        v1::ShardSearchRequest* shard_request, v1::SearchResponse* response,
                        v1::SkeletonSignature* query_skeleton, std::string* skeleton_note);
  // Re-ranks the first `depth` of `hits` (the LightField top hits, signatures attached)
  // by the combined distance to `query` (the rest follow in LightField order), keeps the
  // first k and strips the signatures. False (hits in LightField order, *note saying why)
  // when the query's signature cannot be decoded.
  bool Rerank(const v1::SkeletonSignature& query, double weight, uint32_t depth, uint32_t k,
              std::vector<v1::Hit>* hits, std::string* note) const;
  // Owner shard of `id` and a message prefix naming it.
  uint32_t Owner(const std::string& id) const;
  std::string ShardName(uint32_t shard) const;
  absl::Status AboutShard(uint32_t shard, const absl::Status& status) const;
  absl::Time ShardDeadline(absl::Time caller, absl::Duration timeout) const;

  GatewayOptions options_;
  std::unique_ptr<v1::DescriptorService::Stub> descriptor_;
  std::unique_ptr<grpc::health::v1::Health::Stub> descriptor_health_;
  std::unique_ptr<v1::ShapeService::Stub> shape_;  // null without a shape service
  std::unique_ptr<grpc::health::v1::Health::Stub> shape_health_;
  std::vector<std::unique_ptr<ShardClient>> shards_;
  std::vector<std::string> addresses_;
};

}  // namespace lightbone::gateway

#endif  // LIGHTBONE_SERVICES_GATEWAY_SERVICE_H_
