#include "services/shape/service.h"

#include <chrono>
#include <mutex>
#include <string>

#include "common/mesh/progress.h"
#include "common/service/grpc_status.h"
#include "common/service/server.h"
#include "services/shape/handlers.h"

namespace lightbone::shape {
namespace {

constexpr char kService[] = "lightbone-shape";

bool DeadlinePassed(grpc::ServerContext* ctx) {
  const auto deadline = ctx->deadline();
  return deadline != std::chrono::system_clock::time_point::max() &&
         std::chrono::system_clock::now() >= deadline;
}

// Progress callback that says stop once the call is dead.
ProgressFn AliveProgress(grpc::ServerContext* ctx) {
  return [ctx](double, std::string_view) { return !ctx->IsCancelled() && !DeadlinePassed(ctx); };
}

// A library Cancelled caused by the deadline is reported as DEADLINE_EXCEEDED.
absl::Status MapCancel(absl::Status s, grpc::ServerContext* ctx) {
  if (s.code() == absl::StatusCode::kCancelled && DeadlinePassed(ctx))
    return absl::DeadlineExceededError(std::string(s.message()));
  return s;
}

// Progress callback for a streaming call: stops like AliveProgress, and writes throttled
// Progress events through `writer`.
template <typename Event>
class StreamProgress {
 public:
  StreamProgress(grpc::ServerContext* ctx, grpc::ServerWriter<Event>* writer)
      : ctx_(ctx), writer_(writer) {}
  ProgressFn Fn() {
    return [this](double fraction, std::string_view stage) {
      if (ctx_->IsCancelled() || DeadlinePassed(ctx_)) return false;
      std::lock_guard<std::mutex> lock(mu_);
      const auto now = std::chrono::steady_clock::now();
      if (stage != last_stage_ || now - last_ >= std::chrono::milliseconds(100)) {
        last_ = now;
        last_stage_ = std::string(stage);
        Event ev;
        ev.mutable_progress()->set_fraction(fraction);
        ev.mutable_progress()->set_stage(std::string(stage));
        if (!writer_->Write(ev)) return false;
      }
      return true;
    };
  }

 private:
  grpc::ServerContext* ctx_;
  grpc::ServerWriter<Event>* writer_;
  std::mutex mu_;
  std::chrono::steady_clock::time_point last_{};
  std::string last_stage_;
};

void LogMesh(service::RequestLog* log, const v1::MeshFile& mesh) {
  log->Add("filename", mesh.filename());
  log->Add("bytes", static_cast<double>(mesh.data().size()));
}

}  // namespace

grpc::Status ShapeServiceImpl::FitImplicit(grpc::ServerContext* ctx,
                                           const v1::FitImplicitRequest* request,
                                           v1::FitImplicitResponse* response) {
  service::RequestLog log(kService, "FitImplicit", ctx);
  LogMesh(&log, request->mesh());
  absl::Status s = MapCancel(HandleFitImplicit(*request, response, AliveProgress(ctx)), ctx);
  if (s.ok()) {
    log.Add("constraints", static_cast<double>(response->stats().constraints()));
    log.Add("fit_s", response->stats().fit_seconds());
  }
  return log.Done(service::ToGrpcStatus(s));
}

grpc::Status ShapeServiceImpl::FitImplicitStream(grpc::ServerContext* ctx,
                                                 const v1::FitImplicitRequest* request,
                                                 grpc::ServerWriter<v1::FitImplicitEvent>* writer) {
  service::RequestLog log(kService, "FitImplicitStream", ctx);
  LogMesh(&log, request->mesh());
  StreamProgress<v1::FitImplicitEvent> progress(ctx, writer);
  v1::FitImplicitEvent result;
  absl::Status s = MapCancel(
      HandleFitImplicit(*request, result.mutable_result(), progress.Fn()), ctx);
  if (s.ok() && !writer->Write(result)) s = absl::CancelledError("the client went away");
  return log.Done(service::ToGrpcStatus(s));
}

grpc::Status ShapeServiceImpl::Evaluate(grpc::ServerContext* ctx, const v1::EvaluateRequest* request,
                                        v1::EvaluateResponse* response) {
  service::RequestLog log(kService, "Evaluate", ctx);
  LogMesh(&log, request->mesh());
  log.Add("points", static_cast<double>(request->points_size() / 3));
  return log.Done(service::ToGrpcStatus(
      MapCancel(HandleEvaluate(*request, response, AliveProgress(ctx)), ctx)));
}

grpc::Status ShapeServiceImpl::ExtractSkeleton(grpc::ServerContext* ctx,
                                               const v1::ExtractSkeletonRequest* request,
                                               v1::ExtractSkeletonResponse* response) {
  service::RequestLog log(kService, "ExtractSkeleton", ctx);
  LogMesh(&log, request->mesh());
  absl::Status s = MapCancel(HandleExtractSkeleton(*request, response, AliveProgress(ctx)), ctx);
  if (s.ok()) {
    log.Add("method", response->method());
    log.Add("nodes", static_cast<double>(response->node_count()));
  }
  return log.Done(service::ToGrpcStatus(s));
}

grpc::Status ShapeServiceImpl::ExtractSkeletonStream(
    grpc::ServerContext* ctx, const v1::ExtractSkeletonRequest* request,
    grpc::ServerWriter<v1::ExtractSkeletonEvent>* writer) {
  service::RequestLog log(kService, "ExtractSkeletonStream", ctx);
  LogMesh(&log, request->mesh());
  StreamProgress<v1::ExtractSkeletonEvent> progress(ctx, writer);
  v1::ExtractSkeletonEvent result;
  absl::Status s = MapCancel(
      HandleExtractSkeleton(*request, result.mutable_result(), progress.Fn()), ctx);
  if (s.ok() && !writer->Write(result)) s = absl::CancelledError("the client went away");
  return log.Done(service::ToGrpcStatus(s));
}

grpc::Status ShapeServiceImpl::Curvature(grpc::ServerContext* ctx, const v1::CurvatureRequest* request,
                                         v1::CurvatureResponse* response) {
  service::RequestLog log(kService, "Curvature", ctx);
  LogMesh(&log, request->mesh());
  return log.Done(service::ToGrpcStatus(HandleCurvature(*request, response)));
}

grpc::Status ShapeServiceImpl::Silhouette(grpc::ServerContext* ctx,
                                          const v1::SilhouetteRequest* request,
                                          v1::SilhouetteResponse* response) {
  service::RequestLog log(kService, "Silhouette", ctx);
  LogMesh(&log, request->mesh());
  return log.Done(service::ToGrpcStatus(HandleSilhouette(*request, response)));
}

grpc::Status ShapeServiceImpl::Prongs(grpc::ServerContext* ctx, const v1::ProngsRequest* request,
                                      v1::ProngsResponse* response) {
  service::RequestLog log(kService, "Prongs", ctx);
  LogMesh(&log, request->mesh());
  return log.Done(service::ToGrpcStatus(HandleProngs(*request, response)));
}

}  // namespace lightbone::shape
