#include "common/skeleton/quality.h"

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "gtest/gtest.h"
#include "common/skeleton/mesh_query.h"
#include "common/skeleton/winding_number.h"
#include "tests/unit/skeleton/skeleton_test_util.h"

namespace lightbone::skeleton {
namespace {

Skeleton Segment(const Eigen::Vector3d& a, const Eigen::Vector3d& b, int interior = 8) {
  Skeleton s;
  SkeletonNode na, nb;
  na.position = a;
  nb.position = b;
  s.nodes = {na, nb};
  SkeletonEdge e{0, 1, {}};
  for (int k = 0; k <= interior + 1; ++k) {
    const double t = double(k) / (interior + 1);
    e.polyline.push_back((1 - t) * a + t * b);
  }
  s.edges = {e};
  AssignNodeTypes(&s);
  return s;
}

TEST(MeshGenus, CgalMeshes) {
  int comps = 0, loops = 0;
  auto g = MeshGenus(testing::LoadCgal("eight.off"), &comps, &loops);
  ASSERT_TRUE(g.ok()) << g.status();
  EXPECT_EQ(*g, 2);
  EXPECT_EQ(comps, 1);
  EXPECT_EQ(loops, 0);
  EXPECT_EQ(*MeshGenus(testing::LoadCgal("sphere.off")), 0);
  EXPECT_EQ(*MeshGenus(testing::LoadCgal("knot1.off")), 1);  // a knotted torus
  EXPECT_EQ(*MeshGenus(testing::LoadCgal("elephant.off")), 3);
  // Open meshes: boundary loops are counted, not taken for handles.
  auto open = MeshGenus(testing::LoadCgal("cylinder.off"), &comps, &loops);
  ASSERT_TRUE(open.ok());
  EXPECT_EQ(*open, 0);
  EXPECT_GE(loops, 1);
  mesh::TriangleMesh tube = testing::Cylinder(0.2f, 2.0f);
  tube.faces.resize(tube.faces.size() - 2 * 32);  // drop both caps
  tube.vertices.resize(tube.vertices.size() - 2);
  ASSERT_TRUE(MeshGenus(tube, &comps, &loops).ok());
  EXPECT_EQ(*MeshGenus(tube), 0);
  EXPECT_EQ(loops, 2);
  EXPECT_EQ(MeshGenus(mesh::TriangleMesh{}).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(SkeletonCycles, CountsIndependentLoops) {
  Skeleton s = Segment({0, 0, 0}, {1, 0, 0});
  int comps = 0;
  EXPECT_EQ(SkeletonCycles(s, &comps), 0);
  EXPECT_EQ(comps, 1);
  s.edges.push_back({1, 0, {s.nodes[1].position, {0.5, 0.5, 0}, s.nodes[0].position}});
  EXPECT_EQ(SkeletonCycles(s), 1);
  SkeletonNode lone;
  s.nodes.push_back(lone);
  EXPECT_EQ(SkeletonCycles(s, &comps), 1);
  EXPECT_EQ(comps, 2);
}

TEST(EvaluateSkeleton, CylinderAxisBeatsAnOffAxisSegment) {
  const mesh::TriangleMesh cyl = testing::Cylinder(0.2f, 2.0f);
  const Skeleton axis = Segment({0, 0, -0.8}, {0, 0, 0.8});
  const Skeleton off = Segment({0.12, 0, -0.8}, {0.12, 0, 0.8});
  const Skeleton outside = Segment({0.5, 0, -0.8}, {0.5, 0, 0.8});
  auto qa = EvaluateSkeleton(cyl, axis);
  auto qo = EvaluateSkeleton(cyl, off);
  auto qx = EvaluateSkeleton(cyl, outside);
  ASSERT_TRUE(qa.ok()) << qa.status();
  ASSERT_TRUE(qo.ok() && qx.ok());
  EXPECT_EQ(qa->appendix_b_samples + qa->appendix_b_skipped, 20000);
  EXPECT_DOUBLE_EQ(qa->inside_fraction, 1.0);
  EXPECT_DOUBLE_EQ(qa->max_outside_distance, 0.0);
  EXPECT_DOUBLE_EQ(qx->inside_fraction, 0.0);
  EXPECT_NEAR(qx->max_outside_distance * qx->diagonal, 0.3, 0.01);
  EXPECT_EQ(qa->cycles, 0);
  EXPECT_EQ(qa->genus, 0);
  EXPECT_EQ(qa->end_points, 2);
  // Along the axis every side sample is at the radius of its nearest axis point, so the
  // Appendix B error is ~0 there; only the caps (beyond the segment's ends) add error.
  EXPECT_LT(qa->appendix_b_median, 0.02);
  EXPECT_GT(qo->appendix_b_median, 5 * qa->appendix_b_median + 0.05);
  EXPECT_LE(qa->appendix_b_median, qa->appendix_b_p95);
  EXPECT_GT(qa->appendix_b_rms, 0);
}

TEST(EvaluateSkeleton, OpenTubeIsJudgedByWindingNumber) {
  // A tube with both caps dropped: a ray from the axis along it leaves through an end
  // (parity 0), yet the axis is inside the solid the tube bounds (winding number ~1 in
  // the middle); beside the tube it is 0.
  mesh::TriangleMesh tube = testing::Cylinder(0.2f, 2.0f);
  tube.faces.resize(tube.faces.size() - 2 * 32);
  tube.vertices.resize(tube.vertices.size() - 2);
  auto qa = EvaluateSkeleton(tube, Segment({0, 0, -0.5}, {0, 0, 0.5}));
  auto qx = EvaluateSkeleton(tube, Segment({0.5, 0, -0.5}, {0.5, 0, 0.5}));
  ASSERT_TRUE(qa.ok()) << qa.status();
  ASSERT_TRUE(qx.ok()) << qx.status();
  EXPECT_EQ(qa->mesh_boundary_loops, 2);
  EXPECT_DOUBLE_EQ(qa->inside_fraction, 1.0);
  EXPECT_DOUBLE_EQ(qx->inside_fraction, 0.0);
}

// Query points for a winding-number check: uniform in the mesh's box grown by 10 %, and
// beside the surface (each vertex moved along its normal by +-0.2 % and +-2 % of the
// diagonal), where |w| passes through 1/2 and the near field matters most.
std::vector<Eigen::Vector3d> WindingQueries(const mesh::TriangleMesh& m, int count, uint64_t seed) {
  const mesh::Bounds b = mesh::ComputeBounds(m);
  const Eigen::Vector3d lo(b.min[0], b.min[1], b.min[2]), hi(b.max[0], b.max[1], b.max[2]);
  const double diag = (hi - lo).norm();
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  std::vector<Eigen::Vector3d> out;
  for (int i = 0; i < count; ++i) {
    out.push_back(lo - 0.1 * (hi - lo) +
                  Eigen::Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(1.2 * (hi - lo)));
  }
  std::vector<Eigen::Vector3d> normal(m.vertices.size(), Eigen::Vector3d::Zero());
  for (const mesh::Face& f : m.faces) {
    const Eigen::Vector3d p0(m.vertices[f[0]][0], m.vertices[f[0]][1], m.vertices[f[0]][2]);
    const Eigen::Vector3d p1(m.vertices[f[1]][0], m.vertices[f[1]][1], m.vertices[f[1]][2]);
    const Eigen::Vector3d p2(m.vertices[f[2]][0], m.vertices[f[2]][1], m.vertices[f[2]][2]);
    const Eigen::Vector3d n = (p1 - p0).cross(p2 - p0);
    for (uint32_t v : f) normal[v] += n;
  }
  std::uniform_int_distribution<size_t> pick(0, m.vertices.size() - 1);
  for (int i = 0; i < count; ++i) {
    const size_t v = pick(rng);
    if (!(normal[v].norm() > 0)) continue;
    const Eigen::Vector3d p(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]);
    const double off = (i % 2 == 0 ? 0.002 : 0.02) * diag * (i % 4 < 2 ? 1 : -1);
    out.push_back(p + off * normal[v].normalized());
  }
  return out;
}

TEST(WindingNumber, HierarchicalMatchesBruteForceOnOpenCgalMeshes) {
  // The open meshes of CGAL's set with a volume (boundary loops in brackets): pig (7),
  // elephant-with-holes (106), holes (7), head (3), lion (5), mushroom (1),
  // mannequin-devil (1), nefertiti (1), mech-holes-shark (4), blobby_3cc (4, three
  // components). The expansion errs by 1e-3 to 3e-3 at most; Inside() re-evaluates the
  // band around 1/2 more finely and then exactly, so it agrees with the brute force on
  // every point.
  for (const char* name : {"pig.off", "elephant-with-holes.off", "holes.off", "head.off",
                           "lion.off", "mushroom.off", "mannequin-devil.off", "nefertiti.off",
                           "mech-holes-shark.off", "blobby_3cc.off"}) {
    SCOPED_TRACE(name);
    const mesh::TriangleMesh m = testing::LoadCgal(name);
    ASSERT_FALSE(m.faces.empty());
    int loops = 0;
    ASSERT_TRUE(MeshGenus(m, nullptr, &loops).ok());
    EXPECT_GT(loops, 0);
    const WindingNumber winding(m);
    // The same test from a ray through the mesh closed by fans over its holes.
    const OpenMeshInside by_fans(m);
    EXPECT_GT(by_fans.fan_triangles(), 0u);
    double worst = 0;
    int in = 0, out = 0;
    for (const Eigen::Vector3d& p : WindingQueries(m, 150, 7)) {
      const double exact = BruteForceWindingNumber(m, p);
      const double fast = winding.Evaluate(p);
      worst = std::max(worst, std::abs(fast - exact));
      EXPECT_EQ(winding.Inside(p), std::abs(exact) >= 0.5) << p.transpose() << " w " << exact;
      EXPECT_EQ(by_fans.Inside(p), std::abs(exact) >= 0.5) << p.transpose() << " w " << exact;
      (std::abs(exact) >= 0.5 ? in : out) += 1;
    }
    EXPECT_LT(worst, 0.01);
    EXPECT_GT(in, 10);  // both sides are exercised
    EXPECT_GT(out, 10);
  }
}

// Turned inside out (every face reversed), an open mesh has the opposite winding number;
// |w| >= 1/2 is the same test, with the fans or without.
TEST(WindingNumber, OpenMeshTurnedInsideOutHasTheSameInside) {
  const mesh::TriangleMesh m = testing::LoadCgal("pig.off");
  mesh::TriangleMesh flipped = m;
  for (mesh::Face& f : flipped.faces) std::swap(f[1], f[2]);
  const OpenMeshInside a(m), b(flipped);
  EXPECT_EQ(a.fan_triangles(), b.fan_triangles());
  EXPECT_TRUE(a.oriented());
  EXPECT_TRUE(b.oriented());
  // Faces flipped at random are no orientation at all: the skeletons then use CGAL's
  // test on the soup it orients itself (oblong-shuffled.off: 623 edges run twice the same
  // way).
  EXPECT_FALSE(OpenMeshInside(testing::LoadCgal("oblong-shuffled.off")).oriented());
  int in = 0;
  for (const Eigen::Vector3d& p : WindingQueries(m, 200, 11)) {
    const bool want = std::abs(BruteForceWindingNumber(m, p)) >= 0.5;
    EXPECT_EQ(a.Inside(p), want) << p.transpose();
    EXPECT_EQ(b.Inside(p), want) << p.transpose();
    in += want;
  }
  EXPECT_GT(in, 10);
}

// Non-manifold and degenerate input: an open box (its missing face a square hole) glued
// along one edge to a closed tetrahedron (that edge then has three faces), plus a
// zero-area triangle inside the box. The fans close the square hole and the odd edge;
// the answers are the brute force's.
TEST(WindingNumber, OpenMeshInsideOnNonManifoldAndDegenerateInput) {
  mesh::TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0},
                {0, 0, 1}, {1, 0, 1}, {1, 1, 1}, {0, 1, 1},
                {2, 0.5f, 0.5f}, {0.2f, 0.2f, 0.2f}, {0.4f, 0.4f, 0.4f}, {0.6f, 0.6f, 0.6f}};
  m.faces = {{0, 2, 1}, {0, 3, 2},   // bottom
             {0, 1, 5}, {0, 5, 4},   // front
             {1, 2, 6}, {1, 6, 5},   // right
             {2, 3, 7}, {2, 7, 6},   // back
             {3, 0, 4}, {3, 4, 7},   // left; the top (4 5 6 7) is missing
             {1, 8, 2}, {1, 5, 8}, {5, 6, 8}, {2, 8, 6},  // a closed spike on the right face's edges
             {9, 10, 11}};           // collinear: no area
  ASSERT_TRUE(mesh::Validate(m).ok());
  const OpenMeshInside by_fans(m);
  EXPECT_GT(by_fans.fan_triangles(), 0u);
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.5, 2.5);
  int in = 0;
  for (int i = 0; i < 2000; ++i) {
    const Eigen::Vector3d p(u(rng), u(rng), u(rng));
    const bool want = std::abs(BruteForceWindingNumber(m, p)) >= 0.5;
    EXPECT_EQ(by_fans.Inside(p), want) << p.transpose();
    in += want;
  }
  EXPECT_GT(in, 20);
}

// With no far field (an infinite acceptance ratio) the evaluation sums every triangle's
// solid angle in the vectorized leaves (FastAtan2, a fitted polynomial): it must equal the
// brute force (std::atan2) to ~1e-10, near the surface and far from it.
TEST(WindingNumber, LeafSumsEqualTheBruteForce) {
  for (const char* name : {"pig.off", "elephant.off"}) {
    const mesh::TriangleMesh m = testing::LoadCgal(name);
    const WindingNumber winding(m);
    for (const Eigen::Vector3d& p : WindingQueries(m, 200, 13)) {
      EXPECT_NEAR(winding.Evaluate(p, std::numeric_limits<double>::infinity()),
                  BruteForceWindingNumber(m, p), 1e-9)
          << name << " " << p.transpose();
    }
  }
}

TEST(WindingNumber, ClosedMeshIsOneInsideAndZeroOutside) {
  const mesh::TriangleMesh m = testing::LoadCgal("elephant.off");
  const OpenMeshInside by_fans(m);  // no hole: the signed ray count alone
  EXPECT_EQ(by_fans.fan_triangles(), 0u);
  const WindingNumber winding(m);
  auto query = MeshQuery::Create(m);
  ASSERT_TRUE(query.ok()) << query.status();
  for (const Eigen::Vector3d& p : WindingQueries(m, 200, 3)) {
    const double w = winding.Evaluate(p);
    EXPECT_NEAR(std::abs(w), std::round(std::abs(w)), 0.01) << p.transpose();
    EXPECT_EQ(winding.Inside(p), (*query)->Inside(p)) << p.transpose();
    EXPECT_EQ(by_fans.Inside(p), (*query)->Inside(p)) << p.transpose();
  }
}

TEST(EvaluateSkeleton, HierarchicalWindingEqualsBruteForceOnAnOpenMesh) {
  // A skeleton sampled densely through the open elephant's body and out of it (a line
  // through the bounding box): the quality step's inside fraction is the brute force's.
  const mesh::TriangleMesh m = testing::LoadCgal("elephant-with-holes.off");
  const mesh::Bounds b = mesh::ComputeBounds(m);
  const Skeleton line = Segment({b.min[0] - 0.1, 0.5 * (b.min[1] + b.max[1]), 0.5 * (b.min[2] + b.max[2])},
                                {b.max[0] + 0.1, 0.5 * (b.min[1] + b.max[1]), 0.5 * (b.min[2] + b.max[2])}, 40);
  QualityOptions o;
  o.surface_samples = 1000;
  auto fast = EvaluateSkeleton(m, line, o);
  o.exact_winding = true;
  auto brute = EvaluateSkeleton(m, line, o);
  ASSERT_TRUE(fast.ok()) << fast.status();
  ASSERT_TRUE(brute.ok()) << brute.status();
  EXPECT_GT(fast->inside_fraction, 0.02);  // through the body, and out of it
  EXPECT_LT(fast->inside_fraction, 0.98);
  EXPECT_EQ(fast->inside_fraction, brute->inside_fraction);
  EXPECT_EQ(fast->max_outside_distance, brute->max_outside_distance);
  EXPECT_EQ(brute->exact_winding_samples, brute->skeleton_samples);
  EXPECT_LT(fast->exact_winding_samples, fast->skeleton_samples / 10);
}

TEST(EvaluateSkeleton, ProgressIsReportedAndCancellationStopsTheInsideLoop) {
  // A long skeleton (~11,000 samples) on an open mesh: the inside loop reports progress
  // every 2,048 samples; a false return ends the evaluation at once with Cancelled.
  const mesh::TriangleMesh m = testing::LoadCgal("pig.off");
  const mesh::Bounds b = mesh::ComputeBounds(m);
  Skeleton zigzag;
  for (int i = 0; i < 50; ++i) {
    SkeletonNode n;
    n.position = Eigen::Vector3d(i % 2 ? b.min[0] : b.max[0], b.min[1] + (b.max[1] - b.min[1]) * i / 49.0,
                                 0.5 * (b.min[2] + b.max[2]));
    zigzag.nodes.push_back(n);
    if (i > 0) zigzag.edges.push_back({i - 1, i, {zigzag.nodes[i - 1].position, n.position}});
  }
  QualityOptions o;
  o.surface_samples = 1000;
  std::vector<double> seen;
  auto q = EvaluateSkeleton(m, zigzag, o, [&](double f, std::string_view stage) {
    EXPECT_EQ(stage, "quality");
    seen.push_back(f);
    return true;
  });
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_GT(q->skeleton_samples, 10000);
  EXPECT_GE(seen.size(), 6u);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i], seen[i - 1]);
  EXPECT_EQ(seen.back(), 1.0);
  for (int stop_after : {0, 1, 4}) {
    int calls = 0;
    auto c = EvaluateSkeleton(m, zigzag, o, [&](double, std::string_view) { return calls++ < stop_after; });
    EXPECT_EQ(c.status().code(), absl::StatusCode::kCancelled) << stop_after;
    EXPECT_EQ(calls, stop_after + 1);  // nothing after the refusal
  }
  // The brute force reports after every sample.
  o.exact_winding = true;
  int calls = 0;
  auto c = EvaluateSkeleton(m, zigzag, o, [&](double, std::string_view) { return calls++ < 3; });
  EXPECT_EQ(c.status().code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(calls, 4);
}

TEST(EvaluateSkeleton, BadInput) {
  const mesh::TriangleMesh cyl = testing::Cylinder(0.2f, 2.0f);
  const Skeleton axis = Segment({0, 0, -0.8}, {0, 0, 0.8});
  QualityOptions o;
  o.surface_samples = 0;
  EXPECT_EQ(EvaluateSkeleton(cyl, axis, o).status().code(), absl::StatusCode::kInvalidArgument);
  o = {};
  o.skeleton_spacing = -1;
  EXPECT_EQ(EvaluateSkeleton(cyl, axis, o).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(EvaluateSkeleton(cyl, Skeleton{}).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh bad = cyl;
  bad.faces[3][1] = 1'000'000;
  EXPECT_EQ(EvaluateSkeleton(bad, axis).status().code(), absl::StatusCode::kInvalidArgument);
  bad = cyl;
  bad.vertices[0][2] = std::nanf("");
  EXPECT_EQ(EvaluateSkeleton(bad, axis).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(SkeletonDistance, ZeroForIdenticalAndScalesWithOffset) {
  const Skeleton a = Segment({0, 0, -1}, {0, 0, 1});
  EXPECT_NEAR(SkeletonDistance(a, a, 2.0), 0, 1e-12);
  double worst = 0;
  const Skeleton b = Segment({0.1, 0, -1}, {0.1, 0, 1});
  EXPECT_NEAR(SkeletonDistance(a, b, 2.0, 0.002, &worst), 0.05, 1e-3);
  EXPECT_NEAR(worst, 0.05, 1e-3);
  // A missing branch shows in the maximum.
  Skeleton c = a;
  SkeletonNode tip;
  tip.position = {1, 0, 0};
  c.nodes.push_back(tip);
  c.edges.push_back({0, 2, {c.nodes[0].position, tip.position}});
  SkeletonDistance(a, c, 2.0, 0.002, &worst);
  EXPECT_GT(worst, 0.4);
  EXPECT_TRUE(std::isinf(SkeletonDistance(a, Skeleton{}, 2.0)));
}

}  // namespace
}  // namespace lightbone::skeleton
