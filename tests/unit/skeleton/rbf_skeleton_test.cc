#include "common/skeleton/rbf_skeleton.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/skeleton/export.h"
#include "common/skeleton/point_grid.h"
#include "common/skeleton/quality.h"
#include "gtest/gtest.h"
#include "tests/bench/meshopt/subdivide.h"
#include "tests/unit/skeleton/skeleton_test_util.h"

namespace lightbone::skeleton {
namespace {

SkeletonQuality Evaluate(const mesh::TriangleMesh& m, const Skeleton& s) {
  QualityOptions o;
  o.surface_samples = 5000;  // enough for the checks here; the bench uses 20,000
  auto q = EvaluateSkeleton(m, s, o);
  EXPECT_TRUE(q.ok()) << q.status();
  return q.ok() ? *q : SkeletonQuality{};
}

// A skeleton of a RandomSimilarity copy in the original's frame: p = R^T (p' - t) / scale.
Skeleton MapBack(const Skeleton& in, const mesh::SimilarityParams& p) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = p.rotation[i];
  const Eigen::Vector3d t(p.translation[0], p.translation[1], p.translation[2]);
  auto back = [&](const Eigen::Vector3d& x) { return Eigen::Vector3d(r.transpose() * (x - t) / p.scale); };
  Skeleton out = in;
  for (SkeletonNode& n : out.nodes) n.position = back(n.position);
  for (SkeletonEdge& e : out.edges)
    for (Eigen::Vector3d& x : e.polyline) x = back(x);
  return out;
}

TEST(RbfSkeleton, CylinderSkeletonIsItsAxis) {
  const mesh::TriangleMesh cyl = testing::Cylinder(0.2f, 2.0f);
  RbfSkeletonStats st;
  auto s = ExtractRbfSkeleton(cyl, RbfSkeletonOptions{}, {}, &st);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->method, "rbf");
  ASSERT_TRUE(ValidateSkeleton(*s).ok());
  const SkeletonQuality q = Evaluate(cyl, *s);
  EXPECT_EQ(q.end_points, 2);
  EXPECT_EQ(q.joints, 0);
  EXPECT_EQ(q.cycles, 0);
  EXPECT_DOUBLE_EQ(q.inside_fraction, 1.0);
  // Every skeleton point within a quarter radius of the axis, spanning most of it.
  double zmin = 1, zmax = -1;
  for (const Eigen::Vector3d& p : SampleSkeleton(*s, 0.01)) {
    EXPECT_LT(std::hypot(p.x(), p.y()), 0.05) << p.transpose();
    zmin = std::min(zmin, p.z());
    zmax = std::max(zmax, p.z());
  }
  EXPECT_LT(zmin, -0.6);
  EXPECT_GT(zmax, 0.6);
  for (const SkeletonNode& n : s->nodes) EXPECT_NEAR(n.radius, 0.2, 0.05);
  EXPECT_GT(st.seeds, 0);
  EXPECT_GT(st.rbf.constraints, 0u);
}

TEST(RbfSkeleton, EightHasTwoCyclesInBothModes) {
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  for (RbfAscentStop stop : {RbfAscentStop::kRidge, RbfAscentStop::kLocalMaximum}) {
    RbfSkeletonOptions o;
    o.stop = stop;
    auto s = ExtractRbfSkeleton(eight, o);
    ASSERT_TRUE(s.ok()) << s.status();
    const SkeletonQuality q = Evaluate(eight, *s);
    EXPECT_EQ(q.genus, 2);
    EXPECT_EQ(q.cycles, 2) << "stop mode " << static_cast<int>(stop);
    EXPECT_DOUBLE_EQ(q.inside_fraction, 1.0);
  }
}

TEST(RbfSkeleton, InsideOutMeshGivesTheSameSkeleton) {
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  mesh::TriangleMesh inverted = eight;
  for (mesh::Face& f : inverted.faces) std::swap(f[1], f[2]);
  ASSERT_LT(mesh::SignedVolume(inverted), 0);
  auto a = ExtractRbfSkeleton(eight, {});
  auto b = ExtractRbfSkeleton(inverted, {});
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  EXPECT_EQ(SkeletonToJson(*a), SkeletonToJson(*b));
  EXPECT_EQ(Evaluate(eight, *b).cycles, 2);
}

TEST(RbfSkeleton, HandHasThumbAndWristBranches) {
  // CGAL's hand.off is a fist: the thumb and the cut wrist stick out; the four fingers
  // are curled into the palm, fused side by side, and protrude by less than their width,
  // so they may or may not get a branch (at most one each).
  const mesh::TriangleMesh hand = testing::LoadCgal("hand.off");
  auto s = ExtractRbfSkeleton(hand, RbfSkeletonOptions{});
  ASSERT_TRUE(s.ok()) << s.status();
  const SkeletonQuality q = Evaluate(hand, *s);
  EXPECT_GE(q.end_points, 2);
  EXPECT_LE(q.end_points, 6);
  EXPECT_GE(q.joints, 1);
  EXPECT_EQ(q.cycles, 0);
  EXPECT_GE(q.inside_fraction, 0.99);
  for (const SkeletonNode& n : s->nodes) {
    EXPECT_GT(n.radius, 0);
    EXPECT_LT(n.radius, 0.5 * q.diagonal);
  }
}

// One end point per limb on meshes whose limbs are unambiguous: CGAL's camel has four
// long legs, a head at the end of its neck and a hanging tail, and no other part longer
// than it is wide (its ears and hump are not); the cow has the same six limbs, two horns,
// thin and longer than wide, which are limbs by the same rule, and two ears, short but
// prongs of the surface (the prong rule keeps one: 9 ends).
struct EndRange {
  const char* mesh;
  int min_ends, max_ends;
};

// The default RBF skeleton of `c.mesh` with its stats and quality; its end points must be
// in the range.
void ExtractWithEnds(const EndRange& c, RbfSkeletonStats* st, SkeletonQuality* q) {
  const mesh::TriangleMesh m = testing::LoadCgal(c.mesh);
  auto s = ExtractRbfSkeleton(m, RbfSkeletonOptions{}, {}, st);
  ASSERT_TRUE(s.ok()) << c.mesh << ": " << s.status();
  *q = Evaluate(m, *s);
  EXPECT_GE(q->end_points, c.min_ends) << c.mesh;
  EXPECT_LE(q->end_points, c.max_ends) << c.mesh;
}

TEST(RbfSkeleton, OneEndPointPerLimb) {
  for (const EndRange& c : {EndRange{"camel.off", 6, 6}, EndRange{"cow.off", 6, 10}}) {
    RbfSkeletonStats st;
    SkeletonQuality q;
    ExtractWithEnds(c, &st, &q);
    EXPECT_GT(st.pruned_spurs, 0) << c.mesh;  // both have spurs to prune
    EXPECT_EQ(q.cycles, 0) << c.mesh;
    EXPECT_DOUBLE_EQ(q.inside_fraction, 1.0) << c.mesh;
  }
}

// Prongs thinner than the clustering's resolution on joints in one region thinner than it
// are the flattened tip of one limb: armadillo.off's clawed hand, dino.off's two feet and
// one of elephant.off's flat ears forked into two ends before the rule (armadillo 10 ends,
// dino 8, elephant 11 with the ears' fans); each limb now has one. The camel's and cow's
// limbs are thicker than the resolution and keep their ends (above).
TEST(RbfSkeleton, UnresolvedForksAreOneLimb) {
  for (const EndRange& c : {EndRange{"armadillo.off", 6, 8}, EndRange{"dino.off", 6, 6},
                            EndRange{"elephant.off", 6, 8}}) {
    RbfSkeletonStats st;
    SkeletonQuality q;
    ExtractWithEnds(c, &st, &q);
    EXPECT_GT(st.merged_prongs, 0) << c.mesh;
    EXPECT_LE(st.merged_prongs, st.pruned_spurs) << c.mesh;
    EXPECT_EQ(q.cycles, q.genus) << c.mesh;
    EXPECT_DOUBLE_EQ(q.inside_fraction, 1.0) << c.mesh;
  }
  // A regular cylinder has no fork to merge.
  RbfSkeletonStats st;
  auto s = ExtractRbfSkeleton(testing::Cylinder(0.2f, 2.0f), RbfSkeletonOptions{}, {}, &st);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(st.merged_prongs, 0);
}

// A spur whose balls lie inside the convex hull of the rest's balls widens the shape in
// no direction and is not a visible limb. bull.off had 10 ends, legs + head + tail + 2
// horns and two such spurs (a twig under the jaw, a bump between the hind legs), both
// longer than wide by extrusion; now 8. The elephant's strand inside the loop of its
// trunk and tusk hangs from a cycle and stays (8 ends, cycles = genus); the camel and
// the cow have no spur inside the hull.
TEST(RbfSkeleton, SpursInsideTheHullOfTheRestAreNotLimbs) {
  const mesh::TriangleMesh bull = testing::LoadCgal("bull.off");
  RbfSkeletonOptions without;
  without.prune_inside_hull = false;
  RbfSkeletonStats st0;
  auto s0 = ExtractRbfSkeleton(bull, without, {}, &st0);
  ASSERT_TRUE(s0.ok()) << s0.status();
  const SkeletonQuality q0 = Evaluate(bull, *s0);
  EXPECT_EQ(st0.hull_spurs, 0);
  EXPECT_GT(q0.end_points, 8);  // the two spurs are limbs by extrusion alone
  RbfSkeletonStats st;
  SkeletonQuality q;
  ExtractWithEnds(EndRange{"bull.off", 6, 8}, &st, &q);
  EXPECT_GT(st.hull_spurs, 0);
  EXPECT_EQ(q.end_points + st.hull_spurs, q0.end_points);
  EXPECT_EQ(q.cycles, 0);
  EXPECT_DOUBLE_EQ(q.inside_fraction, 1.0);
  for (const EndRange& c : {EndRange{"elephant.off", 8, 8}, EndRange{"camel.off", 6, 6}}) {
    RbfSkeletonStats sc;
    SkeletonQuality qc;
    ExtractWithEnds(c, &sc, &qc);
    EXPECT_EQ(sc.hull_spurs, 0) << c.mesh;
    EXPECT_EQ(qc.cycles, qc.genus) << c.mesh;
  }
}

// A spur carrying a prong tip of the surface (meshopt/prongs.h) or an open end of it is a
// limb at a smaller extrusion. pig.off's legs are open tubes, short next to the body: its
// front legs reach out of the body by 1.7-1.9 times their thickness and a hind leg by
// 1.96, under limb_extrusion, but their soles are prongs of the geodesic scale function
// or holes; with the rule every sole gets its end point.
TEST(RbfSkeleton, SpursCarryingAProngNeedLessExtrusion) {
  const mesh::TriangleMesh pig = testing::LoadCgal("pig.off");
  const std::vector<testing::Loop> soles = testing::BoundaryLoops(pig, 8);
  ASSERT_EQ(soles.size(), 4u);
  auto soles_with_an_end = [&](const Skeleton& s) {
    int n = 0;
    for (const testing::Loop& sole : soles) {
      double nearest = std::numeric_limits<double>::infinity();
      for (const SkeletonNode& node : s.nodes)
        if (node.type == NodeType::kEnd) nearest = std::min(nearest, (node.position - sole.centre).norm());
      n += nearest < 3 * sole.spread;
    }
    return n;
  };
  RbfSkeletonOptions off;
  off.prong_limb_extrusion = 0;
  RbfSkeletonStats st0, st;
  auto s0 = ExtractRbfSkeleton(pig, off, {}, &st0);
  auto s = ExtractRbfSkeleton(pig, RbfSkeletonOptions{}, {}, &st);
  ASSERT_TRUE(s0.ok()) << s0.status();
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(st0.prong_spurs, 0);
  EXPECT_EQ(st0.prongs, 0);  // not even detected when off
  EXPECT_GE(st.prong_spurs, 2);
  EXPECT_GT(st.prongs, 4);
  const SkeletonQuality q0 = Evaluate(pig, *s0), q = Evaluate(pig, *s);
  EXPECT_GE(q.end_points, q0.end_points + 2);
  EXPECT_GE(soles_with_an_end(*s), soles_with_an_end(*s0) + 2);
  EXPECT_EQ(soles_with_an_end(*s), 4);
  EXPECT_GT(st.open_edges, 40);  // the four soles' 11 edges each and a few cracks
  // Its flat ears are thinner than the clustering's resolution: an ear whose ridge the
  // clusters sampled as a fork of the head's joint is one limb (the two tips see each
  // other through the ear). Four legs, the snout and two ears at most.
  EXPECT_GE(st.merged_prongs, 1);
  EXPECT_LE(q.end_points, 7);
  EXPECT_DOUBLE_EQ(q.inside_fraction, 1.0);  // by the winding number: the pig is open
  EXPECT_EQ(q.cycles, 0);
  // A closed regular cylinder: its two caps are prongs, and its two ends were limbs anyway.
  RbfSkeletonStats sc;
  auto c = ExtractRbfSkeleton(testing::Cylinder(0.2f, 2.0f), RbfSkeletonOptions{}, {}, &sc);
  ASSERT_TRUE(c.ok()) << c.status();
  EXPECT_EQ(Evaluate(testing::Cylinder(0.2f, 2.0f), *c).end_points, 2);
  EXPECT_EQ(sc.prong_spurs, 0);
}

// Above 50,000 vertices the prongs are found on a vertex clustering of the surface (the
// geodesic sweeps' cost stays bounded): armadillo.off Loop-subdivided once (104,002
// vertices; the subdivision smooths the claws a little) keeps its end points within one
// of the original's, prongs are found, and the skeleton stays inside.
TEST(RbfSkeleton, LargeMeshesFindProngsOnACoarserSurface) {
  const mesh::TriangleMesh armadillo = testing::LoadCgal("armadillo.off");
  const mesh::TriangleMesh fine = meshopt::bench::LoopSubdivide(armadillo);
  ASSERT_GT(fine.vertices.size(), 100000u);
  RbfSkeletonStats st0, st;
  auto s0 = ExtractRbfSkeleton(armadillo, RbfSkeletonOptions{}, {}, &st0);
  auto s = ExtractRbfSkeleton(fine, RbfSkeletonOptions{}, {}, &st);
  ASSERT_TRUE(s0.ok()) << s0.status();
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_GT(st.prongs, 4);
  const SkeletonQuality q0 = Evaluate(armadillo, *s0), q = Evaluate(fine, *s);
  EXPECT_NEAR(q.end_points, q0.end_points, 1);
  EXPECT_GE(q.end_points, 6);
  EXPECT_EQ(q.cycles, 0);
  EXPECT_DOUBLE_EQ(q.inside_fraction, 1.0);
}

TEST(RbfSkeleton, CentreAndSeedBudgetsBoundTheFitAndTheAscent) {
  const mesh::TriangleMesh hand = testing::LoadCgal("hand.off");
  RbfSkeletonStats full;
  auto base = ExtractRbfSkeleton(hand, RbfSkeletonOptions{}, {}, &full);
  ASSERT_TRUE(base.ok()) << base.status();
  // Off by default: the fit keeps DefaultSkeletonRbfOptions' 1,000 centres.
  EXPECT_EQ(full.rbf.vertices_used, std::min<size_t>(1000, full.welded_vertices));
  RbfSkeletonOptions o;
  o.centres_per_sqrt_vertex = 10;
  o.seeds_per_centre = 2;
  RbfSkeletonStats st;
  auto s = ExtractRbfSkeleton(hand, o, {}, &st);
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_TRUE(ValidateSkeleton(*s).ok());
  EXPECT_LE(st.rbf.vertices_used, std::ceil(10 * std::sqrt(double(hand.vertices.size()))));
  EXPECT_LT(st.rbf.vertices_used, full.rbf.vertices_used);
  EXPECT_LE(st.seeds, 2 * static_cast<int>(st.rbf.vertices_used));
  EXPECT_LT(st.ascent_evaluations, full.ascent_evaluations);
  // (Its skeleton keeps fewer limbs than the default's: the budgets are opt-in.)
  const SkeletonQuality q = Evaluate(hand, *s);
  EXPECT_GE(q.end_points, 2);
  EXPECT_EQ(q.cycles, 0);
  EXPECT_DOUBLE_EQ(q.inside_fraction, 1.0);
  o.seeds_per_centre = -1;
  EXPECT_EQ(ExtractRbfSkeleton(hand, o).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(RbfSkeleton, InvariantUnderRandomSimilarity) {
  const mesh::TriangleMesh eight = testing::LoadCgal("eight.off");
  auto base = ExtractRbfSkeleton(eight, RbfSkeletonOptions{});
  ASSERT_TRUE(base.ok()) << base.status();
  const mesh::Bounds b = mesh::ComputeBounds(eight);
  const double diag = std::hypot(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]);
  for (uint64_t seed : {3u, 11u}) {
    mesh::SimilarityParams p;
    auto moved = mesh::RandomSimilarity(eight, seed, {}, &p);
    ASSERT_TRUE(moved.ok());
    auto s = ExtractRbfSkeleton(*moved, RbfSkeletonOptions{});
    ASSERT_TRUE(s.ok()) << s.status();
    const Skeleton mapped = MapBack(*s, p);
    double worst = 0;
    const double mean = SkeletonDistance(*base, mapped, diag, 0.002, &worst);
    EXPECT_LT(mean, 0.01) << "seed " << seed;
    EXPECT_LT(worst, 0.06) << "seed " << seed;
    EXPECT_EQ(SkeletonCycles(mapped), SkeletonCycles(*base));
  }
}

// With principal_frame the extraction runs in the hand's own principal axes, so a rotated,
// scaled, moved copy gives the same skeleton mapped (in the world frame the hand's
// skeleton moves by 3 % of the diagonal on average under such a copy: its box changes).
TEST(RbfSkeleton, PrincipalFrameMakesItRotationInvariant) {
  const mesh::TriangleMesh hand = testing::LoadCgal("hand.off");
  RbfSkeletonOptions o;
  o.principal_frame = true;
  auto base = ExtractRbfSkeleton(hand, o);
  ASSERT_TRUE(base.ok()) << base.status();
  const mesh::Bounds b = mesh::ComputeBounds(hand);
  const double diag = std::hypot(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]);
  mesh::SimilarityOptions so;
  so.max_translation = 1;
  so.min_scale = 0.5f;
  so.max_scale = 2;
  so.allow_mirror = false;
  for (uint64_t seed : {5u, 23u}) {
    mesh::SimilarityParams p;
    auto moved = mesh::RandomSimilarity(hand, seed, so, &p);
    ASSERT_TRUE(moved.ok());
    auto s = ExtractRbfSkeleton(*moved, o);
    ASSERT_TRUE(s.ok()) << s.status();
    const Skeleton mapped = MapBack(*s, p);
    double worst = 0;
    const double mean = SkeletonDistance(*base, mapped, diag, 0.002, &worst);
    EXPECT_LT(mean, 0.003) << "seed " << seed;
    EXPECT_LT(worst, 0.03) << "seed " << seed;
    EXPECT_EQ(Evaluate(hand, mapped).end_points, Evaluate(hand, *base).end_points);
  }
}

// The contraction's dense cell grid must visit exactly PointGrid's points in PointGrid's
// order (the mean shift's sums, and so the skeleton, are then the same to the last bit):
// on the armadillo's 26,002 vertices, radii from a quarter of the cell to several cells,
// query centres on and off the points, and a cell size whose box is too large to bin.
TEST(RbfSkeleton, DenseCellGridVisitsPointGridsPointsInItsOrder) {
  const mesh::TriangleMesh arm = testing::LoadCgal("armadillo.off");
  std::vector<Eigen::Vector3d> pts;
  for (const mesh::Vec3& v : arm.vertices) pts.emplace_back(v[0], v[1], v[2]);
  const mesh::Bounds b = mesh::ComputeBounds(arm);
  const double diag = std::hypot(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]);
  for (double cell : {0.01 * diag, 0.04 * diag}) {
    internal::DenseCellGrid dense;
    ASSERT_TRUE(dense.Build(pts, cell, size_t{1} << 22));
    PointGrid sparse(&pts, cell);
    size_t visited = 0;
    for (size_t k = 0; k < pts.size(); k += 97) {
      for (double radius : {0.25 * cell, 1.0 * cell, 3.7 * cell}) {
        const Eigen::Vector3d q = pts[k] + Eigen::Vector3d(0.3, -0.2, 0.1) * cell * (k % 3);
        std::vector<int> a, c;
        dense.ForEachWithin(q, radius, [&](int i) { a.push_back(i); });
        sparse.ForEachWithin(q, radius, [&](int i) { c.push_back(i); });
        ASSERT_EQ(a, c) << "point " << k << " radius " << radius;
        visited += a.size();
      }
    }
    EXPECT_GT(visited, pts.size());  // the queries saw many points
    // A query box off the points' box finds nothing.
    std::vector<int> none;
    dense.ForEachWithin(Eigen::Vector3d::Constant(10 * diag), cell, [&](int i) { none.push_back(i); });
    EXPECT_TRUE(none.empty());
  }
  internal::DenseCellGrid tiny;
  EXPECT_FALSE(tiny.Build(pts, 1e-5 * diag, size_t{1} << 22));  // ~1e14 cells: refused
}

// A query radius far above the cell (the clustering's radius on a part much thinner than
// it: its grid's cell is the median distance to the surface) once made a query visit
// millions of empty cells, and the skeleton of a thin railing took minutes. Past twice
// the points, both grids measure every point instead, visiting them in the same order
// (cells by x, y, z; by index within a cell).
TEST(RbfSkeleton, GridQueriesFarWiderThanTheirCellsVisitEveryPointInOrder) {
  const mesh::TriangleMesh arm = testing::LoadCgal("armadillo.off");
  std::vector<Eigen::Vector3d> pts;
  for (size_t i = 0; i < arm.vertices.size(); i += 7) {
    const mesh::Vec3& v = arm.vertices[i];
    pts.emplace_back(v[0], v[1], v[2]);
  }
  const mesh::Bounds b = mesh::ComputeBounds(arm);
  const double diag = std::hypot(b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]);
  const double cell = 0.004 * diag;
  internal::DenseCellGrid dense;
  ASSERT_TRUE(dense.Build(pts, cell, size_t{1} << 24));
  PointGrid sparse(&pts, cell);
  const auto cell_of = [&](const Eigen::Vector3d& p) {
    return std::array<int64_t, 3>{static_cast<int64_t>(std::floor(p.x() / cell)),
                                  static_cast<int64_t>(std::floor(p.y() / cell)),
                                  static_cast<int64_t>(std::floor(p.z() / cell))};
  };
  for (double radius : {0.02 * diag, 0.1 * diag, 0.3 * diag, 2.0 * diag}) {
    const Eigen::Vector3d q = pts[pts.size() / 3];
    // The points within the radius, in the grids' visiting order.
    std::vector<std::pair<std::array<int64_t, 3>, int>> ref;
    for (size_t i = 0; i < pts.size(); ++i)
      if ((pts[i] - q).squaredNorm() <= radius * radius) ref.push_back({cell_of(pts[i]), static_cast<int>(i)});
    std::sort(ref.begin(), ref.end());
    std::vector<int> want, a, c;
    for (const auto& r : ref) want.push_back(r.second);
    dense.ForEachWithin(q, radius, [&](int i) { a.push_back(i); });
    sparse.ForEachWithin(q, radius, [&](int i) { c.push_back(i); });
    EXPECT_EQ(a, want) << "dense, radius " << radius / diag;
    EXPECT_EQ(c, want) << "sparse, radius " << radius / diag;
    EXPECT_FALSE(want.empty());
  }
  // Nearest from far outside the points' box (rings of millions of cells): the true
  // nearest point.
  const Eigen::Vector3d far = Eigen::Vector3d(b.max[0], b.max[1], b.max[2]).cast<double>() +
                              Eigen::Vector3d::Constant(3 * diag);
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& p : pts) best = std::min(best, (p - far).norm());
  double got = 0;
  const int nearest = sparse.Nearest(far, &got);
  ASSERT_GE(nearest, 0);
  EXPECT_DOUBLE_EQ(got, best);
}

// A railing of the furniture catalogue (thin bars: most ascended points lie within 1 %
// of the diagonal of the surface) took over 100 s in the clustering's grid queries; now
// 0.23 s (BENCHMARKS.md; a relapse runs into the test's timeout, no clock is read here),
// and its bars' cycles are all kept.
TEST(RbfSkeleton, ThinBarsOfARailingKeepTheirCycles) {
  const std::string path = lightbone::testing::FurnitureRoot() +
                           "/Scopia/scopia/iron-railing-3/iron-railing-3.obj";
  absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
  if (!m.ok()) GTEST_SKIP() << "no furniture catalogue: " << m.status();
  RbfSkeletonOptions o;
  o.threads = 1;
  o.rbf.threads = 1;
  RbfSkeletonStats st;
  absl::StatusOr<Skeleton> s = ExtractRbfSkeleton(*m, o, {}, &st);
  ASSERT_TRUE(s.ok()) << s.status();
  const SkeletonQuality q = Evaluate(*m, *s);
  EXPECT_GE(q.genus, 10);  // a grille of bars
  EXPECT_EQ(q.cycles, q.genus);
  EXPECT_GE(q.inside_fraction, 0.999);
}

// CGAL's blade.off is a turbine blade 0.5 % as thick as it is long: thinner than the
// fit's normal offset, so the offset constraints of one face land next to the other
// face's and the dense fit cannot reproduce them. The partition-of-unity fit on more
// centres resolves the walls and the skeleton lies inside the blade; with the fallback
// off the extraction fails with the dense fit's error.
TEST(RbfSkeleton, ThinWallsFallBackToThePartitionOfUnityFit) {
  const mesh::TriangleMesh m = testing::LoadCgal("blade.off");
  RbfSkeletonOptions o;
  RbfSkeletonStats st;
  absl::StatusOr<Skeleton> s = ExtractRbfSkeleton(m, o, {}, &st);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_TRUE(st.pu_fallback);
  EXPECT_EQ(st.rbf.solver, implicit::RbfSolver::kPartitionOfUnity);
  EXPECT_GT(st.rbf.vertices_used, o.rbf.max_vertices);
  const SkeletonQuality q = Evaluate(m, *s);
  EXPECT_GE(q.inside_fraction, 0.999);
  EXPECT_GE(q.end_points, 2);  // root and tip
  EXPECT_EQ(q.cycles, q.genus);

  o.pu_fallback_vertices = 0;
  absl::StatusOr<Skeleton> off = ExtractRbfSkeleton(m, o);
  ASSERT_FALSE(off.ok());
  EXPECT_EQ(off.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(off.status().message().find("numerically singular"), std::string::npos) << off.status();

  // A closed animal's dense fit needs no fallback.
  RbfSkeletonStats hand;
  ASSERT_TRUE(ExtractRbfSkeleton(testing::LoadCgal("hand.off"), RbfSkeletonOptions{}, {}, &hand).ok());
  EXPECT_FALSE(hand.pu_fallback);
  EXPECT_EQ(hand.rbf.solver, implicit::RbfSolver::kDense);
}

// The clustering measures the contracted points' distances lazily, in the order of upper
// bounds; measuring all of them first must give the same skeleton to the last bit, with
// fewer distance queries (about half on the hand and the cow).
TEST(RbfSkeleton, LazyContractedDistancesGiveTheSameSkeleton) {
  for (const char* name : {"hand.off", "cow.off"}) {
    const mesh::TriangleMesh m = testing::LoadCgal(name);
    const absl::StatusOr<implicit::RbfImplicit> f = implicit::FitRbf(m, DefaultSkeletonRbfOptions());
    ASSERT_TRUE(f.ok()) << f.status();
    RbfSkeletonOptions all;
    all.lazy_contracted_distances = false;
    RbfSkeletonStats st_lazy, st_all;
    auto lazy = ExtractRbfSkeletonWithImplicit(m, *f, RbfSkeletonOptions{}, {}, &st_lazy);
    auto full = ExtractRbfSkeletonWithImplicit(m, *f, all, {}, &st_all);
    ASSERT_TRUE(lazy.ok() && full.ok()) << name;
    EXPECT_EQ(SkeletonToJson(*lazy), SkeletonToJson(*full)) << name;
    EXPECT_EQ(st_lazy.clusters, st_all.clusters) << name;
    const int accepted = st_all.seeds - st_all.rejected_seeds;
    EXPECT_EQ(st_all.contracted_distances, accepted) << name;
    EXPECT_GE(st_lazy.contracted_distances, st_lazy.clusters) << name;
    EXPECT_LT(st_lazy.contracted_distances, 3 * accepted / 4) << name;  // hand, cow: ~48 %
  }
}

// The skeleton's discrete decisions do not hang on rounding: f (1 + e s(p)) with e far
// above a factorization's rounding gives the same graph, its nodes moved by about e. The
// hand (1e-6; a cycle cut that followed the order a cycle was found in changed it from 4
// ends to 5 there, and under a blocked Cholesky of the same residual) and the elephant,
// whose three genus cycles are kept by the cuts (1e-9).
TEST(RbfSkeleton, StableUnderTinyPerturbationsOfTheFit) {
  for (const auto& [name, e] : {std::pair<const char*, double>{"hand.off", 1e-6},
                                std::pair<const char*, double>{"elephant.off", 1e-9}}) {
    const mesh::TriangleMesh m = testing::LoadCgal(name);
    RbfSkeletonOptions o;
    auto a = ExtractRbfSkeleton(m, o);
    o.field_perturbation = e;
    auto b = ExtractRbfSkeleton(m, o);
    ASSERT_TRUE(a.ok() && b.ok()) << name;
    const SkeletonQuality qa = Evaluate(m, *a), qb = Evaluate(m, *b);
    EXPECT_EQ(qa.end_points, qb.end_points) << name;
    EXPECT_EQ(qa.joints, qb.joints) << name;
    EXPECT_EQ(qa.cycles, qb.cycles) << name;
    ASSERT_EQ(a->nodes.size(), b->nodes.size()) << name;
    ASSERT_EQ(a->edges.size(), b->edges.size()) << name;
    for (size_t i = 0; i < a->edges.size(); ++i) {
      EXPECT_EQ(a->edges[i].a, b->edges[i].a) << name;
      EXPECT_EQ(a->edges[i].b, b->edges[i].b) << name;
    }
    for (size_t i = 0; i < a->nodes.size(); ++i)
      EXPECT_LT((a->nodes[i].position - b->nodes[i].position).norm(), 1e-4 * qa.diagonal) << name;
  }
}

TEST(RbfSkeleton, CentringMovesPolylinesToTheMiddleOfTheirLimbs) {
  // The snakes follow the ridge of f, which runs off the middle of thick parts; centring
  // then moves each chain (its polylines and connection nodes) to the centre of its
  // cross-sections. Same graph (ends and joints stay put), every sample still inside, the
  // Appendix B median down.
  const mesh::TriangleMesh m = testing::LoadCgal("camel.off");
  RbfSkeletonOptions off;
  off.centring_iterations = 0;
  absl::StatusOr<Skeleton> before = ExtractRbfSkeleton(m, off);
  absl::StatusOr<Skeleton> after = ExtractRbfSkeleton(m, {});
  ASSERT_TRUE(before.ok()) << before.status();
  ASSERT_TRUE(after.ok()) << after.status();
  ASSERT_EQ(after->nodes.size(), before->nodes.size());
  ASSERT_EQ(after->edges.size(), before->edges.size());
  int moved = 0;
  for (size_t i = 0; i < after->nodes.size(); ++i) {
    EXPECT_EQ(after->nodes[i].type, before->nodes[i].type) << i;
    if (after->nodes[i].type != NodeType::kConnection) {
      EXPECT_EQ(after->nodes[i].position, before->nodes[i].position) << i;  // ends, joints
    } else {
      moved += after->nodes[i].position != before->nodes[i].position;
    }
  }
  EXPECT_GE(moved, 5);  // connection nodes follow their chains' polylines
  QualityOptions q;
  q.surface_samples = 20000;  // the bench's density (the measure grows with it)
  absl::StatusOr<SkeletonQuality> qb = EvaluateSkeleton(m, *before, q);
  absl::StatusOr<SkeletonQuality> qa = EvaluateSkeleton(m, *after, q);
  ASSERT_TRUE(qb.ok()) << qb.status();
  ASSERT_TRUE(qa.ok()) << qa.status();
  EXPECT_EQ(qa->inside_fraction, 1.0) << "max outside " << qa->max_outside_distance;
  EXPECT_LT(qa->appendix_b_median, 0.85 * qb->appendix_b_median);
}

TEST(RbfSkeleton, BadInputAndCancellation) {
  RbfSkeletonOptions o;
  EXPECT_EQ(ExtractRbfSkeleton(mesh::TriangleMesh{}, o).status().code(),
            absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh m = testing::Cylinder(0.2f, 2.0f, 16, 10);
  mesh::TriangleMesh bad = m;
  bad.vertices[5][0] = std::nanf("");
  EXPECT_EQ(ExtractRbfSkeleton(bad, o).status().code(), absl::StatusCode::kInvalidArgument);
  bad = m;
  bad.faces[0][2] = 99999;
  EXPECT_EQ(ExtractRbfSkeleton(bad, o).status().code(), absl::StatusCode::kInvalidArgument);
  RbfSkeletonOptions small = o;
  small.max_seeds = 0;
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  small = o;
  small.w1 = std::nan("");
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  small = o;
  small.field_perturbation = 0.5;
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  small = o;
  small.centring_iterations = -1;
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  small = o;
  small.prong_limb_extrusion = 2.5;  // above limb_extrusion
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  small = o;
  small.prong_smoothness_ratio = std::nan("");
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  small = o;
  small.prong_geodesic_sources = 0;
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  small = o;
  small.max_ascent_steps = 1'000'000'000;
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  small = o;
  small.pu_fallback_vertices = 20'000'000;
  EXPECT_EQ(ExtractRbfSkeleton(m, small).status().code(), absl::StatusCode::kInvalidArgument);
  // All vertices in one point: no extent.
  mesh::TriangleMesh flat;
  flat.vertices = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  flat.faces = {{0, 1, 2}};
  EXPECT_FALSE(ExtractRbfSkeleton(flat, o).ok());
  // Cancellation from the progress callback.
  int calls = 0;
  auto cancelled = ExtractRbfSkeleton(m, o, [&](double, std::string_view) { return ++calls < 3; });
  EXPECT_EQ(cancelled.status().code(), absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace lightbone::skeleton
