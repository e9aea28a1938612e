// File: service.h
//
// The gRPC face of a shard: lightbone.v1.ShardService over a ShardState. Each method logs
// one request line and delegates to its handler (handlers.h).
#ifndef LIGHTBONE_SERVICES_SHARD_SERVICE_H_
#define LIGHTBONE_SERVICES_SHARD_SERVICE_H_

#include "lightbone/v1/shard.grpc.pb.h"
#include "services/shard/handlers.h"

namespace lightbone::shard {

class ShardServiceImpl final : public v1::ShardService::Service {
 public:
  // `state` must outlive the service.
  explicit ShardServiceImpl(ShardState* state) : state_(state) {}

  grpc::Status Put(grpc::ServerContext* ctx, const v1::PutRequest* request,
                   v1::PutResponse* response) override;
  grpc::Status Get(grpc::ServerContext* ctx, const v1::GetRequest* request,
                   v1::GetResponse* response) override;
  grpc::Status Delete(grpc::ServerContext* ctx, const v1::DeleteRequest* request,
                      v1::DeleteResponse* response) override;
  grpc::Status Search(grpc::ServerContext* ctx, const v1::ShardSearchRequest* request,
                      v1::ShardSearchResponse* response) override;
  grpc::Status List(grpc::ServerContext* ctx, const v1::ListRequest* request,
                    v1::ListResponse* response) override;
  grpc::Status Stats(grpc::ServerContext* ctx, const v1::ShardStatsRequest* request,
                     v1::ShardStatsResponse* response) override;

 private:
  ShardState* state_;
};

}  // namespace lightbone::shard

#endif  // LIGHTBONE_SERVICES_SHARD_SERVICE_H_
