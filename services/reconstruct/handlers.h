// File: handlers.h
//
// The reconstruction service's request handlers, free of any server: each validates its
// request, calls common/meshopt or common/reconstruct, and fills the reply. `progress`
// is polled by the long-running library work; a false return (the call's deadline passed
// or the client cancelled) stops it with CancelledError. Tested without a server.
#ifndef LIGHTBONE_SERVICES_RECONSTRUCT_HANDLERS_H_
#define LIGHTBONE_SERVICES_RECONSTRUCT_HANDLERS_H_

#include <cstddef>
#include <functional>
#include <vector>

#include "absl/status/status.h"
#include "common/mesh/progress.h"
#include "lightbone/v1/reconstruct.pb.h"

namespace lightbone::reconstruct_service {

inline constexpr size_t kMaxScans = 1000;
inline constexpr size_t kMaxScanBytesTotal = size_t{2} << 30;

// True when this build has the reconstruction pipeline (common/reconstruct).
bool HaveReconstruction();

// Reconstructs from the messages of one Reconstruct call (options from the first).
// InvalidArgument: no scans, a depth image without intrinsics, a pose that is not 16
// numbers, unreadable data; FailedPrecondition: scans overlapping nothing; Unimplemented
// when the build lacks common/reconstruct.
absl::Status HandleReconstruct(const std::vector<v1::ReconstructRequest>& requests,
                               v1::ReconstructResponse* response, const ProgressFn& progress = {});

absl::Status HandleSimplify(const v1::SimplifyRequest& request, v1::SimplifyResponse* response,
                            const ProgressFn& progress = {});

absl::Status HandleBuildProgressive(const v1::BuildProgressiveRequest& request,
                                    v1::BuildProgressiveResponse* response,
                                    const ProgressFn& progress = {});

// Encodes (or validates a given LBPM stream) then hands `emit` the messages in order:
// progress while encoding, then the data pieces (header + base first). `emit` returns
// false when the client is gone, which ends the call with CancelledError.
absl::Status HandleStreamProgressive(
    const v1::StreamProgressiveRequest& request,
    const std::function<bool(const v1::StreamProgressiveResponse&)>& emit);

}  // namespace lightbone::reconstruct_service

#endif  // LIGHTBONE_SERVICES_RECONSTRUCT_HANDLERS_H_
