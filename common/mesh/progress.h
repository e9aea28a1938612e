// File: progress.h
//
// How long-running library work (fitting, skeletons, reconstruction, simplification) reports
// progress and learns that it should stop. Libraries call the callback now and then with the
// fraction done in [0, 1] and the stage's name; a false return asks them to stop, and they
// return absl::CancelledError promptly. Services bridge it to gRPC deadlines/cancellation and
// to streamed progress messages; the CLI prints it.
#ifndef LIGHTBONE_COMMON_MESH_PROGRESS_H_
#define LIGHTBONE_COMMON_MESH_PROGRESS_H_

#include <functional>
#include <string_view>

#include "absl/status/status.h"

namespace lightbone {

// Returns false to cancel. An empty ProgressFn never cancels.
using ProgressFn = std::function<bool(double fraction, std::string_view stage)>;

// Reports through `progress` (if set); CancelledError naming the stage if it says stop.
inline absl::Status ReportProgress(const ProgressFn& progress, double fraction,
                                   std::string_view stage) {
  if (progress && !progress(fraction, stage)) {
    return absl::CancelledError(std::string("cancelled during ") + std::string(stage));
  }
  return absl::OkStatus();
}

}  // namespace lightbone

#endif  // LIGHTBONE_COMMON_MESH_PROGRESS_H_
