// File: dcg_bench.cc
//
// lightbone-bench-dcg: the Domain Connected Graph skeleton on the shared CGAL meshes, one
// core, time per stage (wall) and process CPU time, with the quality measures of
// common/skeleton/quality.h (Appendix B with 20,000 surface samples, inside fraction,
// cycles vs genus, end points). Prints a markdown table. Usage:
//   lightbone-bench-dcg [--repeat N] [--smoothness R] [--samples N] [--end-fraction F]
//                       [mesh.off ...]   (default: the nine meshes)
#include <ctime>
#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "common/mesh/mesh_io.h"
#include "common/skeleton/dcg.h"
#include "common/skeleton/quality.h"
#include "tests/util/test_data.h"

namespace {

double CpuSeconds() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

double WallSeconds() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace lightbone;
  int repeat = 3;
  std::vector<std::string> names;
  skeleton::DcgOptions options;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--repeat") == 0 && i + 1 < argc) {
      repeat = std::max(1, std::atoi(argv[++i]));
    } else if (std::strcmp(argv[i], "--smoothness") == 0 && i + 1 < argc) {
      options.smoothness_ratio = std::atof(argv[++i]);
    } else if (std::strcmp(argv[i], "--samples") == 0 && i + 1 < argc) {
      options.surface_samples = std::atoi(argv[++i]);
    } else if (std::strcmp(argv[i], "--end-fraction") == 0 && i + 1 < argc) {
      options.end_radius_fraction = std::atof(argv[++i]);
    } else {
      names.push_back(argv[i]);
    }
  }
  if (names.empty()) {
    names = {"pig.off", "bull.off", "cow.off", "hand.off", "dino.off",
             "eight.off", "elephant.off", "armadillo.off", "camel.off"};
  }
  std::printf(
      "| mesh | V | wall s | CPU s | CPU ms per stage (voronoi/prongs/balls/connect/"
      "joints+cycles/refine) | balls | prongs | ends | joints | cycles/genus | inside | AppB median | p95 "
      "| rms |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (const std::string& name : names) {
    const std::string path = name.find('/') == std::string::npos ? testing::CgalMesh(name) : name;
    absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
    if (!m.ok()) {
      std::printf("| %s | load failed: %s |\n", name.c_str(), m.status().ToString().c_str());
      continue;
    }
    skeleton::DcgStats stats;
    absl::StatusOr<skeleton::Skeleton> s;
    double best_wall = 1e300, best_cpu = 1e300;
    skeleton::DcgStats best_stats;
    for (int r = 0; r < repeat; ++r) {
      const double w0 = WallSeconds(), c0 = CpuSeconds();
      s = skeleton::ExtractDcgSkeleton(*m, options, {}, &stats);
      const double w = WallSeconds() - w0, c = CpuSeconds() - c0;
      if (!s.ok()) break;
      if (c < best_cpu) {
        best_cpu = c;
        best_wall = w;
        best_stats = stats;
      }
    }
    if (!s.ok()) {
      std::printf("| %s | %zu | failed: %s |\n", name.c_str(), m->VertexCount(),
                  s.status().ToString().c_str());
      continue;
    }
    std::string stages;
    for (const auto& [stage, ms] : best_stats.stage_cpu_ms) {
      if (!stages.empty()) stages += "/";
      char buf[32];
      std::snprintf(buf, sizeof(buf), "%.0f", ms);
      stages += buf;
    }
    absl::StatusOr<skeleton::SkeletonQuality> q = skeleton::EvaluateSkeleton(*m, *s);
    if (!q.ok()) {
      std::printf("| %s | quality failed: %s |\n", name.c_str(), q.status().ToString().c_str());
      continue;
    }
    std::printf("| %s | %zu | %.3f | %.3f | %s | %d | %d | %d | %d | %d/%d | %.4f | %.4f | %.4f "
                "| %.3f |\n",
                name.c_str(), m->VertexCount(), best_wall, best_cpu, stages.c_str(),
                best_stats.essential_balls, best_stats.prongs, q->end_points, q->joints, q->cycles,
                q->genus, q->inside_fraction, q->appendix_b_median, q->appendix_b_p95,
                q->appendix_b_rms);
    std::fflush(stdout);
  }
  return 0;
}
