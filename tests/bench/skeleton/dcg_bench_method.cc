// File: dcg_bench_method.cc
//
// The Domain Connected Graph skeleton (common/skeleton/dcg.h, default options) as a
// method of lightbone-bench-skeleton, so that it is timed and scored in the same process
// and table as the RBF skeleton and CGAL's mean curvature flow skeleton. Its stages are
// the ones ExtractDcgSkeleton reports (wall and thread CPU per stage).
#include "common/skeleton/dcg.h"
#include "tests/bench/skeleton/bench_methods.h"

namespace lightbone::skeleton::bench {
namespace {

absl::Status RunDcg(const mesh::TriangleMesh& m, MethodRun* run) {
  DcgStats stats;
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, DcgOptions{}, {}, &stats);
  if (!s.ok()) return s.status();
  run->skeleton = *std::move(s);
  for (size_t i = 0; i < stats.stage_ms.size(); ++i) {
    const double cpu_ms = i < stats.stage_cpu_ms.size() ? stats.stage_cpu_ms[i].second : 0.0;
    run->stages.push_back({stats.stage_ms[i].first, stats.stage_ms[i].second / 1000.0, cpu_ms / 1000.0});
  }
  run->counters.push_back({"essential_balls", static_cast<double>(stats.essential_balls)});
  run->counters.push_back({"prongs", static_cast<double>(stats.prongs)});
  run->counters.push_back({"moved_inside", static_cast<double>(stats.moved_inside)});
  return absl::OkStatus();
}

const bool kRegistered = RegisterMethod("dcg", RunDcg);

}  // namespace
}  // namespace lightbone::skeleton::bench
