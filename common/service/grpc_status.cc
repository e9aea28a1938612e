#include "common/service/grpc_status.h"

#include <string>

#include "absl/strings/string_view.h"

namespace lightbone::service {
namespace {
constexpr size_t kMaxMessage = 1024;

std::string Cut(absl::string_view message) {
  if (message.size() <= kMaxMessage) return std::string(message);
  return std::string(message.substr(0, kMaxMessage - 3)) + "...";
}
}  // namespace

grpc::Status ToGrpcStatus(const absl::Status& status) {
  if (status.ok()) return grpc::Status::OK;
  return grpc::Status(static_cast<grpc::StatusCode>(status.code()), Cut(status.message()));
}

absl::Status ToAbslStatus(const grpc::Status& status) {
  if (status.ok()) return absl::OkStatus();
  return absl::Status(static_cast<absl::StatusCode>(status.error_code()),
                      Cut(status.error_message()));
}

}  // namespace lightbone::service
