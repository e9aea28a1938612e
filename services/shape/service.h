// File: service.h
//
// The gRPC shell of the shape service (protos/lightbone/v1/shape.proto). Synchronous
// handlers on gRPC's threads (bounded by --threads): each call runs its library work with
// a progress callback that stops it as soon as the call's deadline passes or the client
// cancels (DEADLINE_EXCEEDED / CANCELLED). The *Stream twins write throttled Progress
// events (at most every 100 ms, and on each new stage) and then the result.
#ifndef LIGHTBONE_SERVICES_SHAPE_SERVICE_H_
#define LIGHTBONE_SERVICES_SHAPE_SERVICE_H_

#include "lightbone/v1/shape.grpc.pb.h"

namespace lightbone::shape {

class ShapeServiceImpl final : public v1::ShapeService::Service {
 public:
  grpc::Status FitImplicit(grpc::ServerContext* ctx, const v1::FitImplicitRequest* request,
                           v1::FitImplicitResponse* response) override;
  grpc::Status FitImplicitStream(grpc::ServerContext* ctx, const v1::FitImplicitRequest* request,
                                 grpc::ServerWriter<v1::FitImplicitEvent>* writer) override;
  grpc::Status Evaluate(grpc::ServerContext* ctx, const v1::EvaluateRequest* request,
                        v1::EvaluateResponse* response) override;
  grpc::Status ExtractSkeleton(grpc::ServerContext* ctx, const v1::ExtractSkeletonRequest* request,
                               v1::ExtractSkeletonResponse* response) override;
  grpc::Status ExtractSkeletonStream(grpc::ServerContext* ctx,
                                     const v1::ExtractSkeletonRequest* request,
                                     grpc::ServerWriter<v1::ExtractSkeletonEvent>* writer) override;
  grpc::Status Curvature(grpc::ServerContext* ctx, const v1::CurvatureRequest* request,
                         v1::CurvatureResponse* response) override;
  grpc::Status Silhouette(grpc::ServerContext* ctx, const v1::SilhouetteRequest* request,
                          v1::SilhouetteResponse* response) override;
  grpc::Status Prongs(grpc::ServerContext* ctx, const v1::ProngsRequest* request,
                      v1::ProngsResponse* response) override;
};

}  // namespace lightbone::shape

#endif  // LIGHTBONE_SERVICES_SHAPE_SERVICE_H_
