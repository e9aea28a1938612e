#include "common/meshopt/simplify.h"

#include <cmath>
#include <limits>
#include <set>
#include <array>
#include <map>

#include "common/meshopt/hausdorff.h"
#include "common/meshopt/topology.h"
#include "gtest/gtest.h"
#include "tests/bench/meshopt/subdivide.h"
#include "tests/unit/meshopt/test_meshes.h"

namespace lightbone::meshopt {
namespace {

// Boundary edges as pairs of exact positions (so they can be compared across meshes).
std::set<std::array<float, 6>> BoundaryEdges(const mesh::TriangleMesh& m) {
  std::map<std::pair<uint32_t, uint32_t>, int> count;
  for (const mesh::Face& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = f[k], b = f[(k + 1) % 3];
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::set<std::array<float, 6>> out;
  for (const auto& [e, c] : count) {
    if (c != 1) continue;
    auto pa = m.vertices[e.first], pb = m.vertices[e.second];
    if (pb < pa) std::swap(pa, pb);
    out.insert({pa[0], pa[1], pa[2], pb[0], pb[1], pb[2]});
  }
  return out;
}

struct Case {
  const char* name;
  double fraction;
};

class MeshoptSimplifyClosed : public ::testing::TestWithParam<Case> {};

// A closed mesh reaches the face target exactly (each interior collapse removes two
// faces) and stays a closed 2-manifold with the same Euler characteristic (genus).
TEST_P(MeshoptSimplifyClosed, ReachesTargetKeepsClosedManifoldAndGenus) {
  const mesh::TriangleMesh in = Load(GetParam().name);
  const TopologyReport before = AnalyzeTopology(in);
  ASSERT_TRUE(before.IsClosedManifold()) << before.Summary();
  SimplifyOptions options;
  options.target_faces = static_cast<size_t>(in.faces.size() * GetParam().fraction);
  SimplifyReport report;
  auto out = Simplify(in, options, {}, &report);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_LE(out->faces.size(), options.target_faces);
  EXPECT_GE(out->faces.size() + 2, options.target_faces);
  EXPECT_TRUE(report.reached_target);
  EXPECT_EQ(report.output_faces, out->faces.size());
  const TopologyReport after = AnalyzeTopology(*out);
  EXPECT_TRUE(after.IsClosedManifold()) << after.Summary();
  EXPECT_EQ(after.euler, before.euler);
  EXPECT_EQ(after.components, before.components);
  EXPECT_EQ(after.vertices, out->vertices.size());  // no unreferenced vertices
}

INSTANTIATE_TEST_SUITE_P(CgalMeshes, MeshoptSimplifyClosed,
                         ::testing::Values(Case{"armadillo.off", 0.1}, Case{"armadillo.off", 0.01},
                                           Case{"eight.off", 0.2}, Case{"cow.off", 0.05},
                                           Case{"camel.off", 0.02}, Case{"fandisk.off", 0.1}));

// Sampled two-sided Hausdorff distance at 10 % and 1 % of the armadillo's 52 k faces. CGAL's
// Garland-Heckbert edge collapse measures 0.33 % and 1.98 % of the diagonal on this mesh
// (tests/bench/meshopt, BENCHMARKS.md); the bounds allow 1.5 x that.
TEST(MeshoptSimplify, HausdorffDistanceComparableToCgalGarlandHeckbert) {
  const mesh::TriangleMesh in = Load("armadillo.off");
  DistanceOptions d;
  d.samples = 60000;
  for (const auto& [fraction, bound] : {std::pair{0.1, 0.005}, std::pair{0.01, 0.03}}) {
    SimplifyOptions options;
    options.target_faces = static_cast<size_t>(in.faces.size() * fraction);
    auto out = Simplify(in, options);
    ASSERT_TRUE(out.ok()) << out.status();
    auto dist = MeasureDistance(in, *out, d);
    ASSERT_TRUE(dist.ok()) << dist.status();
    EXPECT_LT(dist->Relative(), bound) << "at " << fraction;
    EXPECT_GT(dist->Relative(), 0.0);
    // The mean is far below the max: the error is spread, not one fold.
    EXPECT_LT(dist->RelativeMean(), bound / 5);
  }
}

// Threads: the armadillo subdivided once (208 k faces) is cut into two or three slabs.
// The result is a closed manifold of the same genus at the target, as close to the input
// as the one-thread result (sampled Hausdorff and mean distance), and the same on every
// run whatever the scheduling.
TEST(MeshoptSimplify, SlabsOnThreadsKeepQualityAndAreDeterministic) {
  const mesh::TriangleMesh in = bench::LoopSubdivide(Load("armadillo.off"));
  ASSERT_EQ(in.faces.size(), 208000u);
  const TopologyReport before = AnalyzeTopology(in);
  DistanceOptions d;
  d.samples = 30000;
  for (double fraction : {0.1, 0.01}) {
    SimplifyOptions options;
    options.target_faces = static_cast<size_t>(in.faces.size() * fraction);
    options.threads = 1;
    SimplifyReport serial_report;
    auto serial = Simplify(in, options, {}, &serial_report);
    ASSERT_TRUE(serial.ok()) << serial.status();
    EXPECT_EQ(serial_report.threads, 1);
    auto serial_dist = MeasureDistance(in, *serial, d);
    ASSERT_TRUE(serial_dist.ok()) << serial_dist.status();
    for (int threads : {2, 3}) {
      options.threads = threads;
      SimplifyReport report;
      auto out = Simplify(in, options, {}, &report);
      ASSERT_TRUE(out.ok()) << out.status();
      EXPECT_EQ(report.threads, 2) << "100 k faces per thread at least";
      EXPECT_LE(out->faces.size(), options.target_faces);
      EXPECT_GE(out->faces.size() + 2, options.target_faces);
      const TopologyReport after = AnalyzeTopology(*out);
      EXPECT_TRUE(after.IsClosedManifold()) << after.Summary();
      EXPECT_EQ(after.euler, before.euler);
      EXPECT_EQ(after.components, before.components);
      if (threads == 2) {
        auto dist = MeasureDistance(in, *out, d);
        ASSERT_TRUE(dist.ok()) << dist.status();
        EXPECT_LT(dist->Relative(), 1.25 * serial_dist->Relative()) << fraction;
        EXPECT_LT(dist->RelativeMean(), 1.05 * serial_dist->RelativeMean()) << fraction;
      }
      auto again = Simplify(in, options);
      ASSERT_TRUE(again.ok()) << again.status();
      EXPECT_EQ(again->vertices, out->vertices);
      EXPECT_EQ(again->faces, out->faces);
    }
  }
}

// An error bound alone on threads: the slabs run until no collapse within the bound is
// left, then the strip; every collapse done is within the bound, and the face count is
// close to one thread's (the same greedy order up to the cuts).
TEST(MeshoptSimplify, ErrorBoundOnThreads) {
  const mesh::TriangleMesh in = bench::LoopSubdivide(Load("armadillo.off"));
  const TopologyReport before = AnalyzeTopology(in);
  SimplifyOptions options;
  options.max_error = 0.0005;
  size_t faces[2] = {0, 0};
  for (int threads : {1, 2}) {
    options.threads = threads;
    SimplifyReport report;
    auto out = Simplify(in, options, {}, &report);
    ASSERT_TRUE(out.ok()) << out.status();
    EXPECT_EQ(report.threads, threads);
    EXPECT_LE(report.max_error, options.max_error);
    EXPECT_LT(out->faces.size(), in.faces.size() / 2);
    const TopologyReport after = AnalyzeTopology(*out);
    EXPECT_TRUE(after.IsClosedManifold()) << after.Summary();
    EXPECT_EQ(after.euler, before.euler);
    faces[threads - 1] = out->faces.size();
  }
  EXPECT_NEAR(static_cast<double>(faces[1]), static_cast<double>(faces[0]), 0.02 * faces[0]);
}

// The error bound: every collapse done is within it, a tighter bound keeps more faces, and
// the surface stays within a small multiple of the bound.
TEST(MeshoptSimplify, ErrorBoundIsRespected) {
  const mesh::TriangleMesh in = Load("bull.off");
  size_t previous = 0;
  for (double bound : {0.004, 0.001, 0.0002}) {
    SimplifyOptions options;
    options.max_error = bound;
    SimplifyReport report;
    auto out = Simplify(in, options, {}, &report);
    ASSERT_TRUE(out.ok()) << out.status();
    EXPECT_LE(report.max_error, bound);
    EXPECT_LT(out->faces.size(), in.faces.size());
    EXPECT_GT(out->faces.size(), previous);
    previous = out->faces.size();
    EXPECT_TRUE(AnalyzeTopology(*out).IsClosedManifold());
    DistanceOptions d;
    d.samples = 20000;
    auto dist = MeasureDistance(in, *out, d);
    ASSERT_TRUE(dist.ok());
    EXPECT_LT(dist->Relative(), 20 * bound);
  }
}

// On open meshes the boundary is kept exactly by default: the same boundary edges, with
// bit-identical endpoints; with free boundaries it may shrink but stays manifold.
TEST(MeshoptSimplify, BoundariesKeptOnOpenMeshes) {
  for (const char* name : {"mushroom.off", "lion-head.off"}) {
    const mesh::TriangleMesh in = Load(name);
    const auto boundary = BoundaryEdges(in);
    ASSERT_FALSE(boundary.empty()) << name;
    SimplifyOptions options;
    options.target_faces = in.faces.size() / 10;
    auto out = Simplify(in, options);
    ASSERT_TRUE(out.ok()) << out.status();
    EXPECT_EQ(BoundaryEdges(*out), boundary) << name;
    const TopologyReport topo = AnalyzeTopology(*out);
    EXPECT_TRUE(topo.IsManifold()) << name << ": " << topo.Summary();
    EXPECT_EQ(topo.euler, AnalyzeTopology(in).euler) << name;
    EXPECT_LE(out->faces.size(), options.target_faces + 2);

    options.keep_boundary = false;
    auto free = Simplify(in, options);
    ASSERT_TRUE(free.ok()) << free.status();
    const TopologyReport ftopo = AnalyzeTopology(*free);
    EXPECT_TRUE(ftopo.IsManifold()) << name << ": " << ftopo.Summary();
    EXPECT_GT(ftopo.boundary_edges, 0u);
    EXPECT_LT(ftopo.boundary_edges, boundary.size()) << name;
    EXPECT_EQ(ftopo.euler, AnalyzeTopology(in).euler) << name;
  }
}

// A tetrahedron cannot lose a vertex without folding: nothing collapses, no crash.
TEST(MeshoptSimplify, TetrahedronIsMinimal) {
  mesh::TriangleMesh tet;
  tet.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tet.faces = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  SimplifyOptions options;
  options.target_faces = 1;
  SimplifyReport report;
  auto out = Simplify(tet, options, {}, &report);
  ASSERT_TRUE(out.ok());
  EXPECT_EQ(out->faces.size(), 4u);
  EXPECT_FALSE(report.reached_target);
  EXPECT_TRUE(AnalyzeTopology(*out).IsClosedManifold());
}

// Non-manifold input (three sheets on one edge) is simplified around its locked
// non-manifold vertices without crashing or adding new non-manifold elements.
TEST(MeshoptSimplify, NonManifoldEdgeIsLocked) {
  mesh::TriangleMesh in = Load("cow.off");
  const uint32_t a = in.faces[0][0], b = in.faces[0][1];
  in.vertices.push_back({10, 10, 10});
  in.faces.push_back({a, b, static_cast<uint32_t>(in.vertices.size() - 1)});
  const TopologyReport before = AnalyzeTopology(in);
  ASSERT_EQ(before.non_manifold_edges, 1u);
  SimplifyOptions options;
  options.target_faces = 500;
  auto out = Simplify(in, options);
  ASSERT_TRUE(out.ok()) << out.status();
  const TopologyReport after = AnalyzeTopology(*out);
  EXPECT_LE(out->faces.size(), 502u);
  EXPECT_EQ(after.non_manifold_edges, 1u) << after.Summary();
  EXPECT_EQ(after.inconsistent_edges, 0u);
}

TEST(MeshoptSimplify, BadInputIsInvalidArgument) {
  SimplifyOptions options;
  options.target_faces = 10;
  EXPECT_EQ(Simplify(mesh::TriangleMesh{}, options).status().code(),
            absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh m = Load("eight.off");
  mesh::TriangleMesh nan = m;
  nan.vertices[3][1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(Simplify(nan, options).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh range = m;
  range.faces[7][2] = 1u << 30;
  EXPECT_EQ(Simplify(range, options).status().code(), absl::StatusCode::kInvalidArgument);
  SimplifyOptions none;
  EXPECT_EQ(Simplify(m, none).status().code(), absl::StatusCode::kInvalidArgument);
  SimplifyOptions negative;
  negative.max_error = -1;
  EXPECT_EQ(Simplify(m, negative).status().code(), absl::StatusCode::kInvalidArgument);
  negative.max_error = std::numeric_limits<double>::quiet_NaN();
  EXPECT_EQ(Simplify(m, negative).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(MeshoptSimplify, ProgressCanCancel) {
  const mesh::TriangleMesh in = Load("armadillo.off");
  SimplifyOptions options;
  options.target_faces = 100;
  int calls = 0;
  auto out = Simplify(in, options, [&](double fraction, std::string_view stage) {
    EXPECT_GE(fraction, 0.0);
    EXPECT_LE(fraction, 1.0);
    EXPECT_EQ(stage, "simplify");
    return ++calls < 2;
  });
  EXPECT_EQ(out.status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(calls, 2);
}

// Cancelling while the slabs run on two threads: every thread stops at the same round and
// Simplify answers CancelledError (no partial mesh).
TEST(MeshoptSimplify, ProgressCanCancelOnThreads) {
  const mesh::TriangleMesh in = bench::LoopSubdivide(Load("armadillo.off"));
  SimplifyOptions options;
  options.target_faces = 1000;
  options.threads = 2;
  int calls = 0;
  auto out = Simplify(in, options, [&](double fraction, std::string_view) {
    EXPECT_GE(fraction, 0.0);
    EXPECT_LE(fraction, 1.0);
    return ++calls < 3;
  });
  EXPECT_EQ(out.status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(calls, 3);
}

}  // namespace
}  // namespace lightbone::meshopt
