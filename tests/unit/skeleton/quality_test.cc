#include "common/skeleton/quality.h"

#include <cmath>

#include "gtest/gtest.h"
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
