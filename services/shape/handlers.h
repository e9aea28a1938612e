// File: handlers.h
//
// The shape service's request handlers: parse the request, call one library function
// (common/implicit, common/skeleton, common/meshopt), fill the response. No gRPC server
// types: tested directly and called by service.cc. `progress` is the library's progress
// callback (false = stop: the call's deadline passed or it was cancelled).
#ifndef LIGHTBONE_SERVICES_SHAPE_HANDLERS_H_
#define LIGHTBONE_SERVICES_SHAPE_HANDLERS_H_

#include "absl/status/status.h"
#include "common/mesh/progress.h"
#include "lightbone/v1/shape.pb.h"

namespace lightbone::shape {

absl::Status HandleFitImplicit(const v1::FitImplicitRequest& request,
                               v1::FitImplicitResponse* response, const ProgressFn& progress);
absl::Status HandleEvaluate(const v1::EvaluateRequest& request, v1::EvaluateResponse* response,
                            const ProgressFn& progress);
absl::Status HandleExtractSkeleton(const v1::ExtractSkeletonRequest& request,
                                   v1::ExtractSkeletonResponse* response,
                                   const ProgressFn& progress);
absl::Status HandleCurvature(const v1::CurvatureRequest& request, v1::CurvatureResponse* response);
absl::Status HandleSilhouette(const v1::SilhouetteRequest& request,
                              v1::SilhouetteResponse* response);
absl::Status HandleProngs(const v1::ProngsRequest& request, v1::ProngsResponse* response);

}  // namespace lightbone::shape

#endif  // LIGHTBONE_SERVICES_SHAPE_HANDLERS_H_
