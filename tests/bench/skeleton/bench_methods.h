// File: bench_methods.h
//
// The skeleton methods lightbone-bench-skeleton compares. The RBF skeleton and CGAL's
// mean curvature flow skeleton are built in; another method (the DCG skeleton, helper
// "dcg") joins the same table by adding a source file to the lightbone-bench-skeleton
// target (target_sources in dcg_bench.cmake) that registers itself at static
// initialization:
//   static const bool kRegistered = lightbone::skeleton::bench::RegisterMethod(
//       "dcg", [](const mesh::TriangleMesh& m, bench::MethodRun* run) { ... });
#ifndef LIGHTBONE_TESTS_BENCH_SKELETON_BENCH_METHODS_H_
#define LIGHTBONE_TESTS_BENCH_SKELETON_BENCH_METHODS_H_

#include <functional>
#include <string>
#include <utility>
#include <vector>

#include "absl/status/status.h"
#include "common/mesh/mesh.h"
#include "common/skeleton/skeleton.h"

namespace lightbone::skeleton::bench {

struct MethodRun {
  Skeleton skeleton;
  // Named stages with wall and CPU seconds (e.g. {"fit", 0.2, 0.2}); the bench adds a
  // "total" stage from its own clock when the method gives none.
  struct Stage {
    std::string name;
    double wall = 0, cpu = 0;
  };
  std::vector<Stage> stages;
  std::vector<std::pair<std::string, double>> counters;  // method-specific figures
};

using MethodFn = std::function<absl::Status(const mesh::TriangleMesh&, MethodRun*)>;

struct Method {
  std::string name;
  MethodFn run;
};

inline std::vector<Method>& Methods() {
  static std::vector<Method> methods;
  return methods;
}

inline bool RegisterMethod(std::string name, MethodFn fn) {
  Methods().push_back({std::move(name), std::move(fn)});
  return true;
}

}  // namespace lightbone::skeleton::bench

#endif  // LIGHTBONE_TESTS_BENCH_SKELETON_BENCH_METHODS_H_
