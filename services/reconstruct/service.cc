#include "services/reconstruct/service.h"

#include <chrono>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/mesh/progress.h"
#include "common/service/grpc_status.h"
#include "common/service/server.h"
#include "services/reconstruct/handlers.h"

namespace lightbone::reconstruct_service {
namespace {

constexpr char kService[] = "lightbone-reconstruct";

bool Expired(grpc::ServerContext* ctx) {
  const auto deadline = ctx->deadline();
  return deadline != std::chrono::system_clock::time_point::max() &&
         std::chrono::system_clock::now() >= deadline;
}

// False once the call is dead; logs a progress event at most every 10 % per stage.
ProgressFn CallProgress(grpc::ServerContext* ctx, const char* method) {
  auto last = std::make_shared<std::pair<std::string, double>>("", -1.0);
  return [ctx, method, last](double fraction, std::string_view stage) {
    if (last->first != stage || fraction - last->second >= 0.1) {
      last->first = std::string(stage);
      last->second = fraction;
      service::LogEvent(kService, "progress",
                        absl::StrFormat("%s %s %.0f%%", method, std::string(stage), 100 * fraction));
    }
    return !ctx->IsCancelled() && !Expired(ctx);
  };
}

// A CancelledError from the library becomes DEADLINE_EXCEEDED when the deadline passed.
grpc::Status Finish(grpc::ServerContext* ctx, const absl::Status& status) {
  if (absl::IsCancelled(status) && Expired(ctx)) {
    return service::ToGrpcStatus(
        absl::DeadlineExceededError(absl::StrCat("deadline passed: ", status.message())));
  }
  return service::ToGrpcStatus(status);
}

}  // namespace

grpc::Status ReconstructServiceImpl::Reconstruct(grpc::ServerContext* ctx,
                                                 grpc::ServerReader<v1::ReconstructRequest>* reader,
                                                 v1::ReconstructResponse* response) {
  service::RequestLog log(kService, "Reconstruct", ctx);
  std::vector<v1::ReconstructRequest> requests;
  size_t bytes = 0, scans = 0;
  v1::ReconstructRequest message;
  while (reader->Read(&message)) {
    bytes += message.ByteSizeLong();
    scans += message.scans_size();
    if (bytes > kMaxScanBytesTotal || scans > kMaxScans) {
      return log.Done(service::ToGrpcStatus(absl::ResourceExhaustedError(absl::StrCat(
          "too much scan data (", scans, " scans, ", bytes, " bytes; at most ", kMaxScans,
          " scans and ", kMaxScanBytesTotal, " bytes)"))));
    }
    requests.push_back(std::move(message));
    message.Clear();
  }
  log.Add("scans", static_cast<double>(scans));
  log.Add("bytes", static_cast<double>(bytes));
  const absl::Status status =
      HandleReconstruct(requests, response, CallProgress(ctx, "Reconstruct"));
  if (status.ok()) {
    log.Add("faces", static_cast<double>(response->face_count()));
    log.Add("low_confidence", response->low_confidence() ? 1.0 : 0.0);
  }
  return log.Done(Finish(ctx, status));
}

grpc::Status ReconstructServiceImpl::Simplify(grpc::ServerContext* ctx,
                                              const v1::SimplifyRequest* request,
                                              v1::SimplifyResponse* response) {
  service::RequestLog log(kService, "Simplify", ctx);
  log.Add("filename", request->mesh().filename());
  log.Add("bytes", static_cast<double>(request->mesh().data().size()));
  const absl::Status status = HandleSimplify(*request, response, CallProgress(ctx, "Simplify"));
  if (status.ok()) {
    log.Add("input_faces", static_cast<double>(response->input_faces()));
    log.Add("output_faces", static_cast<double>(response->output_faces()));
  }
  return log.Done(Finish(ctx, status));
}

grpc::Status ReconstructServiceImpl::BuildProgressive(grpc::ServerContext* ctx,
                                                      const v1::BuildProgressiveRequest* request,
                                                      v1::BuildProgressiveResponse* response) {
  service::RequestLog log(kService, "BuildProgressive", ctx);
  log.Add("filename", request->mesh().filename());
  const absl::Status status =
      HandleBuildProgressive(*request, response, CallProgress(ctx, "BuildProgressive"));
  if (status.ok()) log.Add("lbpm_bytes", static_cast<double>(response->lbpm().size()));
  return log.Done(Finish(ctx, status));
}

grpc::Status ReconstructServiceImpl::StreamProgressive(
    grpc::ServerContext* ctx, const v1::StreamProgressiveRequest* request,
    grpc::ServerWriter<v1::StreamProgressiveResponse>* writer) {
  service::RequestLog log(kService, "StreamProgressive", ctx);
  size_t messages = 0;
  const absl::Status status =
      HandleStreamProgressive(*request, [&](const v1::StreamProgressiveResponse& msg) {
        if (ctx->IsCancelled() || Expired(ctx)) return false;
        ++messages;
        return writer->Write(msg);
      });
  log.Add("messages", static_cast<double>(messages));
  return log.Done(Finish(ctx, status));
}

}  // namespace lightbone::reconstruct_service
