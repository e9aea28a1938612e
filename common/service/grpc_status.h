// File: grpc_status.h
//
// The one conversion point between absl::Status (inside Lightbone) and grpc::Status (on
// the wire). The two share code numbers, so the code maps by cast; messages are cut at
// 1,024 characters so a hostile input cannot make a reply huge.
#ifndef LIGHTBONE_COMMON_SERVICE_GRPC_STATUS_H_
#define LIGHTBONE_COMMON_SERVICE_GRPC_STATUS_H_

#include <grpcpp/support/status.h>

#include "absl/status/status.h"

namespace lightbone::service {

grpc::Status ToGrpcStatus(const absl::Status& status);
absl::Status ToAbslStatus(const grpc::Status& status);

}  // namespace lightbone::service

#endif  // LIGHTBONE_COMMON_SERVICE_GRPC_STATUS_H_
