// File: service.h
//
// The gRPC shell of the reconstruction service (protos/lightbone/v1/reconstruct.proto).
// Each call runs on its gRPC thread (the server's --threads bounds how many run at once);
// the library work polls the call through a ProgressFn, so a call whose deadline passes
// or that the client cancels stops within one progress step with DEADLINE_EXCEEDED or
// CANCELLED. Progress of long calls is logged as structured events (and streamed by
// StreamProgressive).
#ifndef LIGHTBONE_SERVICES_RECONSTRUCT_SERVICE_H_
#define LIGHTBONE_SERVICES_RECONSTRUCT_SERVICE_H_

#include "lightbone/v1/reconstruct.grpc.pb.h"

namespace lightbone::reconstruct_service {

class ReconstructServiceImpl final : public v1::ReconstructService::Service {
 public:
  grpc::Status Reconstruct(grpc::ServerContext* ctx,
                           grpc::ServerReader<v1::ReconstructRequest>* reader,
                           v1::ReconstructResponse* response) override;
  grpc::Status Simplify(grpc::ServerContext* ctx, const v1::SimplifyRequest* request,
                        v1::SimplifyResponse* response) override;
  grpc::Status BuildProgressive(grpc::ServerContext* ctx,
                                const v1::BuildProgressiveRequest* request,
                                v1::BuildProgressiveResponse* response) override;
  grpc::Status StreamProgressive(grpc::ServerContext* ctx,
                                 const v1::StreamProgressiveRequest* request,
                                 grpc::ServerWriter<v1::StreamProgressiveResponse>* writer) override;
};

}  // namespace lightbone::reconstruct_service

#endif  // LIGHTBONE_SERVICES_RECONSTRUCT_SERVICE_H_
