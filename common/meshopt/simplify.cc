#include "common/meshopt/simplify.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <thread>

#include "absl/strings/str_cat.h"
#include "common/meshopt/edge_collapse.h"

namespace lightbone::meshopt {

absl::StatusOr<mesh::TriangleMesh> Simplify(const mesh::TriangleMesh& mesh,
                                            const SimplifyOptions& options,
                                            const ProgressFn& progress,
                                            SimplifyReport* report) {
  const auto start = std::chrono::steady_clock::now();
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  if (!(options.max_error >= 0) || !std::isfinite(options.max_error)) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_error must be a finite number >= 0, got ", options.max_error));
  }
  if (options.target_faces == 0 && options.max_error == 0) {
    return absl::InvalidArgumentError("give a target face count or an error bound (max_error)");
  }
  const mesh::Bounds box = mesh::ComputeBounds(mesh);
  const double dx = box.max[0] - box.min[0], dy = box.max[1] - box.min[1],
               dz = box.max[2] - box.min[2];
  const double diagonal = std::sqrt(dx * dx + dy * dy + dz * dz);

  internal::EdgeCollapser engine;
  internal::CollapseOptions copts;
  copts.keep_boundary = options.keep_boundary;
  copts.threads = options.threads > 0
                      ? options.threads
                      : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  if (absl::Status s = engine.Init(mesh, copts); !s.ok()) return s;
  internal::CollapseStats stats;
  const double bound = options.max_error > 0 ? options.max_error * diagonal : 0.0;
  if (absl::Status s = engine.Run(options.target_faces, bound, progress, {}, &stats); !s.ok()) {
    return s;
  }
  mesh::TriangleMesh out = engine.Extract();
  if (report != nullptr) {
    report->input_faces = mesh.faces.size();
    report->output_faces = out.faces.size();
    report->output_vertices = out.vertices.size();
    report->collapses = stats.collapses;
    report->rejected_topology = stats.rejected_topology;
    report->rejected_flip = stats.rejected_flip;
    report->max_error = diagonal > 0 ? stats.max_error / diagonal : 0.0;
    report->reached_target = options.target_faces > 0 && stats.reached_target;
    report->threads = stats.threads;
    report->seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return out;
}

}  // namespace lightbone::meshopt
