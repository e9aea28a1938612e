// Tests of the Domain Connected Graph skeleton (common/skeleton/dcg.h) on the CGAL meshes.
#include "common/skeleton/dcg.h"

#include <cmath>
#include <limits>
#include <map>
#include <random>
#include <set>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/mesh/topology.h"
#include "common/skeleton/quality.h"
#include "tests/bench/meshopt/subdivide.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/unit/skeleton/skeleton_test_util.h"
#include "tests/util/test_data.h"

namespace lightbone::skeleton {
namespace {

mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

// Only the inside fraction and the topology are asserted here: few Appendix B samples.
QualityOptions FastQuality() {
  QualityOptions o;
  o.surface_samples = 1000;
  return o;
}

double Diagonal(const mesh::TriangleMesh& m) {
  const mesh::Bounds b = mesh::ComputeBounds(m);
  return std::sqrt(std::pow(b.max[0] - b.min[0], 2) + std::pow(b.max[1] - b.min[1], 2) +
                   std::pow(b.max[2] - b.min[2], 2));
}

Eigen::Vector3d P(const mesh::TriangleMesh& m, size_t i) {
  return Eigen::Vector3d(m.vertices[i][0], m.vertices[i][1], m.vertices[i][2]);
}

std::vector<Eigen::Vector3d> EndPoints(const Skeleton& s) {
  std::vector<Eigen::Vector3d> out;
  for (const SkeletonNode& n : s.nodes) {
    if (n.type == NodeType::kEnd) out.push_back(n.position);
  }
  return out;
}

double NearestEnd(const Skeleton& s, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const Eigen::Vector3d& e : EndPoints(s)) best = std::min(best, (e - p).norm());
  return best;
}

// Groups the vertices with coordinate `axis` below min + fraction x extent into
// connected pieces (over mesh edges) and returns each piece's centroid: the tips of the
// limbs that reach down (a quadruped's hooves) or a cut end (the hand's wrist).
std::vector<Eigen::Vector3d> LowCaps(const mesh::TriangleMesh& m, int axis, double fraction) {
  const mesh::Bounds b = mesh::ComputeBounds(m);
  const double limit = b.min[axis] + fraction * (b.max[axis] - b.min[axis]);
  const size_t n = m.vertices.size();
  std::vector<int> parent(n);
  for (size_t i = 0; i < n; ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  auto low = [&](uint32_t v) { return m.vertices[v][axis] < limit; };
  for (const mesh::Face& f : m.faces) {
    for (int k = 0; k < 3; ++k) {
      if (low(f[k]) && low(f[(k + 1) % 3])) parent[find(f[k])] = find(f[(k + 1) % 3]);
    }
  }
  std::vector<Eigen::Vector3d> sum(n, Eigen::Vector3d::Zero());
  std::vector<int> count(n, 0);
  for (size_t v = 0; v < n; ++v) {
    if (!low(static_cast<uint32_t>(v))) continue;
    sum[find(static_cast<int>(v))] += P(m, v);
    ++count[find(static_cast<int>(v))];
  }
  std::vector<Eigen::Vector3d> caps;
  for (size_t v = 0; v < n; ++v) {
    if (count[v] > 0) caps.push_back(sum[v] / count[v]);
  }
  return caps;
}

TEST(DcgTest, EightHasTwoCyclesAndStaysInside) {
  const mesh::TriangleMesh m = Load("eight.off");
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {});
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->method, "dcg");
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, *s, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->genus, 2);
  EXPECT_EQ(q->cycles, 2);
  EXPECT_EQ(q->skeleton_components, 1);
  EXPECT_EQ(q->inside_fraction, 1.0) << "max outside " << q->max_outside_distance;
}

TEST(DcgTest, KnottedTorusAndDoubleTorusKeepTheirCycles) {
  // knot.off is a knotted torus (genus 1): the skeleton is one loop following the knot.
  for (const char* name : {"knot.off", "double-torus-example.off"}) {
    const mesh::TriangleMesh m = Load(name);
    absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {});
    ASSERT_TRUE(s.ok()) << s.status();
    absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, *s, FastQuality());
    ASSERT_TRUE(q.ok()) << q.status();
    EXPECT_GE(q->genus, 1) << name;
    EXPECT_EQ(q->cycles, q->genus) << name;
    EXPECT_EQ(q->skeleton_components, 1) << name;
    EXPECT_EQ(q->inside_fraction, 1.0) << name << " max outside " << q->max_outside_distance;
  }
}

TEST(DcgTest, ElephantKeepsItsThreeGenusCycles) {
  const mesh::TriangleMesh m = Load("elephant.off");
  DcgStats stats;
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {}, {}, &stats);
  ASSERT_TRUE(s.ok()) << s.status();
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, *s, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->genus, 3);
  EXPECT_EQ(stats.genus, 3);
  EXPECT_EQ(q->cycles, 3);
  // Pruning removed the other cycles of the domain-surface adjacency.
  EXPECT_GT(stats.links_before_pruning - stats.links, 0);
  EXPECT_EQ(q->inside_fraction, 1.0) << "max outside " << q->max_outside_distance;
  // Four legs and the trunk at least (the elephant rears: its feet are not all low).
  EXPECT_GE(q->end_points, 5);
}

TEST(DcgTest, CowHasAnEndPointPerHoofAndIsATree) {
  const mesh::TriangleMesh m = Load("cow.off");
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {});
  ASSERT_TRUE(s.ok()) << s.status();
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, *s, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->genus, 0);
  EXPECT_EQ(q->cycles, 0);
  EXPECT_EQ(q->skeleton_components, 1);
  EXPECT_EQ(q->inside_fraction, 1.0) << "max outside " << q->max_outside_distance;
  const double diag = Diagonal(m);
  const std::vector<Eigen::Vector3d> hooves = LowCaps(m, 1, 0.04);
  ASSERT_EQ(hooves.size(), 4u);
  for (const Eigen::Vector3d& hoof : hooves) EXPECT_LT(NearestEnd(*s, hoof), 0.12 * diag);
  // Every node is a domain point inside the shape with its distance to the surface.
  for (const SkeletonNode& n : s->nodes) EXPECT_GT(n.radius, 0);
}

TEST(DcgTest, HandHasAnEndPointAtTheWrist) {
  // CGAL's hand.off is a closed fist: the fingers are curled against the palm, the wrist
  // is a flat cut at the bottom (lowest z), the thumb sticks out.
  const mesh::TriangleMesh m = Load("hand.off");
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {});
  ASSERT_TRUE(s.ok()) << s.status();
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, *s, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->cycles, 0);
  EXPECT_GE(q->end_points, 2);
  EXPECT_EQ(q->inside_fraction, 1.0) << "max outside " << q->max_outside_distance;
  const std::vector<Eigen::Vector3d> wrist = LowCaps(m, 2, 0.02);
  ASSERT_EQ(wrist.size(), 1u);
  EXPECT_LT(NearestEnd(*s, wrist[0]), 0.15 * Diagonal(m));
}

TEST(DcgTest, CentringMovesArmadillosSkeletonOffTheSurface) {
  // Armadillo's torso is packed with small balls in the gaps next to its surface between
  // the large ones; their connection points (and the polylines through them) lay near the
  // surface (Appendix B median 0.171, CGAL MCF 0.120-0.126). Centring keeps the graph and
  // moves every connection point and polyline point to the centre of its cross-section.
  const mesh::TriangleMesh m = Load("armadillo.off");
  DcgOptions off;
  off.centring_iterations = 0;
  absl::StatusOr<Skeleton> before = ExtractDcgSkeleton(m, off);
  absl::StatusOr<Skeleton> after = ExtractDcgSkeleton(m, {});
  ASSERT_TRUE(before.ok()) << before.status();
  ASSERT_TRUE(after.ok()) << after.status();
  // The same graph: the same nodes, joints and ends stay, connection points only get
  // farther from the surface.
  ASSERT_EQ(after->nodes.size(), before->nodes.size());
  ASSERT_EQ(after->edges.size(), before->edges.size());
  int moved = 0;
  for (size_t i = 0; i < after->nodes.size(); ++i) {
    EXPECT_EQ(after->nodes[i].type, before->nodes[i].type) << i;
    EXPECT_GE(after->nodes[i].radius, before->nodes[i].radius * (1 - 1e-9)) << i;
    if (after->nodes[i].type != NodeType::kConnection) {
      EXPECT_EQ(after->nodes[i].position, before->nodes[i].position) << i;
    } else if (after->nodes[i].radius > 1.5 * before->nodes[i].radius) {
      ++moved;
    }
  }
  EXPECT_GE(moved, 10);  // the gap fillers (radius 2-4 in a torso of 15-26)
  absl::StatusOr<SkeletonQuality> qb = EvaluateSkeleton(m, *before);
  absl::StatusOr<SkeletonQuality> qa = EvaluateSkeleton(m, *after);
  ASSERT_TRUE(qb.ok()) << qb.status();
  ASSERT_TRUE(qa.ok()) << qa.status();
  EXPECT_EQ(qa->inside_fraction, 1.0) << "max outside " << qa->max_outside_distance;
  EXPECT_EQ(qa->cycles, 0);
  EXPECT_GT(qb->appendix_b_median, 0.15);
  EXPECT_LT(qa->appendix_b_median, 0.12);  // below CGAL MCF's lowest
  EXPECT_LT(qa->appendix_b_p95, qb->appendix_b_p95);
}

TEST(DcgTest, InvariantUnderSimilarity) {
  const mesh::TriangleMesh m = Load("cow.off");
  DcgStats sa, sb;
  absl::StatusOr<Skeleton> a = ExtractDcgSkeleton(m, {}, {}, &sa);
  ASSERT_TRUE(a.ok()) << a.status();
  mesh::SimilarityParams drawn;
  absl::StatusOr<mesh::TriangleMesh> moved = mesh::RandomSimilarity(m, 7, {}, &drawn);
  ASSERT_TRUE(moved.ok()) << moved.status();
  absl::StatusOr<Skeleton> b = ExtractDcgSkeleton(*moved, {}, {}, &sb);
  ASSERT_TRUE(b.ok()) << b.status();
  // Map b back: p = R^T (p' - t) / s.
  Eigen::Matrix3d r;
  for (int i = 0; i < 9; ++i) r(i / 3, i % 3) = drawn.rotation[i];
  const Eigen::Vector3d t(drawn.translation[0], drawn.translation[1], drawn.translation[2]);
  auto back = [&](const Eigen::Vector3d& p) { return Eigen::Vector3d(r.transpose() * (p - t) / drawn.scale); };
  for (SkeletonNode& n : b->nodes) n.position = back(n.position);
  for (SkeletonEdge& e : b->edges) {
    for (Eigen::Vector3d& p : e.polyline) p = back(p);
  }
  double max_d = 0;
  const double mean_d = SkeletonDistance(*a, *b, Diagonal(m), 0.002, &max_d);
  EXPECT_LT(mean_d, 0.02) << "max " << max_d << " nodes " << a->nodes.size() << " " << b->nodes.size() << " edges " << a->edges.size() << " " << b->edges.size();
  EXPECT_EQ(EndPoints(*a).size(), EndPoints(*b).size());
}

TEST(DcgTest, TwoComponentsGiveTwoSkeletons) {
  mesh::TriangleMesh m = Load("eight.off");
  const mesh::TriangleMesh cow = Load("cow.off");
  // The cow scaled to the eight's size and moved beside it.
  const double s = Diagonal(m) / Diagonal(cow);
  const uint32_t base = static_cast<uint32_t>(m.vertices.size());
  for (const mesh::Vec3& v : cow.vertices) {
    m.vertices.push_back({static_cast<float>(v[0] * s + 3 * Diagonal(m)),
                          static_cast<float>(v[1] * s), static_cast<float>(v[2] * s)});
  }
  for (const mesh::Face& f : cow.faces) m.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  DcgStats stats;
  absl::StatusOr<Skeleton> sk = ExtractDcgSkeleton(m, {}, {}, &stats);
  ASSERT_TRUE(sk.ok()) << sk.status();
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, *sk, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->mesh_components, 2);
  EXPECT_EQ(q->skeleton_components, 2);
  EXPECT_EQ(q->cycles, 2);
  // The cow at a quarter of the scene's diagonal is sampled coarsely: a few links cut a
  // concave corner that neither the snake, the boundary centroid nor the straight segment
  // avoids; the extractor reports them (uncovered_segments) instead of hiding them.
  if (stats.uncovered_segments == 0) {
    EXPECT_EQ(q->inside_fraction, 1.0) << "max outside " << q->max_outside_distance;
  } else {
    EXPECT_GE(q->inside_fraction, 0.99) << "max outside " << q->max_outside_distance;
    EXPECT_LT(q->max_outside_distance, 0.005);
  }
}

// The Delaunay cells live in a per-thread arena and the essential balls are chosen
// lazily: a second run on the same thread and a run on a fresh thread must give the same
// skeleton, bit for bit.
TEST(DcgTest, RepeatedRunsAndOtherThreadsGiveTheSameSkeleton) {
  for (const char* name : {"eight.off", "pig.off"}) {
    SCOPED_TRACE(name);
    const mesh::TriangleMesh m = Load(name);
    DcgStats first_stats, second_stats, thread_stats;
    absl::StatusOr<Skeleton> first = ExtractDcgSkeleton(m, {}, {}, &first_stats);
    absl::StatusOr<Skeleton> second = ExtractDcgSkeleton(m, {}, {}, &second_stats);
    absl::StatusOr<Skeleton> other = absl::UnknownError("not run");
    std::thread([&] { other = ExtractDcgSkeleton(m, {}, {}, &thread_stats); }).join();
    ASSERT_TRUE(first.ok()) << first.status();
    ASSERT_TRUE(second.ok()) << second.status();
    ASSERT_TRUE(other.ok()) << other.status();
    EXPECT_GT(first_stats.essential_balls, 0);
    EXPECT_LE(first_stats.essential_balls, first_stats.candidates);
    for (const DcgStats* st : {&second_stats, &thread_stats}) {
      EXPECT_EQ(st->candidates, first_stats.candidates);
      EXPECT_EQ(st->essential_balls, first_stats.essential_balls);
    }
    for (const Skeleton* s : {&*second, &*other}) {
      ASSERT_EQ(s->nodes.size(), first->nodes.size());
      for (size_t i = 0; i < s->nodes.size(); ++i) {
        EXPECT_EQ(s->nodes[i].position, first->nodes[i].position);
      }
      ASSERT_EQ(s->edges.size(), first->edges.size());
      for (size_t i = 0; i < s->edges.size(); ++i) {
        EXPECT_EQ(s->edges[i].a, first->edges[i].a);
        EXPECT_EQ(s->edges[i].b, first->edges[i].b);
        EXPECT_EQ(s->edges[i].polyline, first->edges[i].polyline);
      }
    }
  }
}

TEST(DcgTest, InsideOutMeshGivesTheSameSkeleton) {
  // tetrahedron.off winds its faces inwards; eight.off turned inside out must give the
  // skeleton of eight.off itself.
  const mesh::TriangleMesh tet = Load("tetrahedron.off");
  ASSERT_LT(mesh::SignedVolume(tet), 0);
  absl::StatusOr<Skeleton> t = ExtractDcgSkeleton(tet);
  ASSERT_TRUE(t.ok()) << t.status();
  EXPECT_FALSE(t->nodes.empty());
  const mesh::TriangleMesh eight = Load("eight.off");
  mesh::TriangleMesh inverted = eight;
  for (mesh::Face& f : inverted.faces) std::swap(f[1], f[2]);
  absl::StatusOr<Skeleton> a = ExtractDcgSkeleton(eight);
  absl::StatusOr<Skeleton> b = ExtractDcgSkeleton(inverted);
  ASSERT_TRUE(a.ok()) << a.status();
  ASSERT_TRUE(b.ok()) << b.status();
  ASSERT_EQ(a->nodes.size(), b->nodes.size());
  for (size_t i = 0; i < a->nodes.size(); ++i) EXPECT_EQ(a->nodes[i].position, b->nodes[i].position);
  ASSERT_EQ(a->edges.size(), b->edges.size());
  for (size_t i = 0; i < a->edges.size(); ++i) EXPECT_EQ(a->edges[i].polyline, b->edges[i].polyline);
}

TEST(DcgTest, OpenPigIsAccepted) {
  // pig.off has holes (its four soles are open); the skeleton is a tree inside the solid
  // the surface bounds (judged by winding number on an open mesh): no domain ball lies
  // past a sole's disc and no end point is pulled out through it.
  const mesh::TriangleMesh m = Load("pig.off");
  DcgStats stats;
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {}, {}, &stats);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_GT(stats.boundary_edges, 0);
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, *s, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_GT(q->mesh_boundary_loops, 0);
  EXPECT_EQ(q->cycles, 0);
  EXPECT_GE(q->end_points, 4);
  EXPECT_EQ(q->inside_fraction, 1.0) << "max outside " << q->max_outside_distance;
}

TEST(DcgTest, OpenMeshesStayInsideTheirClosedSolid) {
  // Other open meshes of CGAL's set (a head with an open neck, a lion, an elephant with
  // holes cut in its skin): the skeleton stays in the solid (by winding number;
  // elephant-with-holes was at 92 % before the discs).
  for (const char* name : {"nefertiti.off", "lion.off"}) {
    const mesh::TriangleMesh m = Load(name);
    DcgStats stats;
    absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {}, {}, &stats);
    ASSERT_TRUE(s.ok()) << name << ": " << s.status();
    EXPECT_GT(stats.boundary_edges, 0) << name;
    absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, *s, FastQuality());
    ASSERT_TRUE(q.ok()) << q.status();
    EXPECT_GE(q->inside_fraction, 0.999) << name << " max outside " << q->max_outside_distance;
  }
  const mesh::TriangleMesh holes = Load("elephant-with-holes.off");
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(holes, {});
  ASSERT_TRUE(s.ok()) << s.status();
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(holes, *s, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_GE(q->inside_fraction, 0.99) << "max outside " << q->max_outside_distance;
  // mannequin-devil.off's neck is open and flares: a joint placed in its mouth, where
  // |winding number| < 1/2 with no surface in between, goes back to its ball's centre.
  const mesh::TriangleMesh devil = Load("mannequin-devil.off");
  DcgStats devil_stats;
  absl::StatusOr<Skeleton> d = ExtractDcgSkeleton(devil, {}, {}, &devil_stats);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_GT(devil_stats.nodes_moved_inside, 0);
  absl::StatusOr<SkeletonQuality> qd = EvaluateSkeleton(devil, *d, FastQuality());
  ASSERT_TRUE(qd.ok()) << qd.status();
  EXPECT_GE(qd->inside_fraction, 0.999) << "max outside " << qd->max_outside_distance;
}

TEST(DcgTest, QualityOnOpenMeshesIsTheBruteForceWindingNumbers) {
  // The quality step's hierarchical winding number classifies every skeleton sample of
  // these DCG skeletons as the brute force does (QualityOptions::exact_winding).
  for (const char* name : {"pig.off", "elephant-with-holes.off", "head.off", "mushroom.off"}) {
    SCOPED_TRACE(name);
    const mesh::TriangleMesh m = Load(name);
    absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {});
    ASSERT_TRUE(s.ok()) << s.status();
    QualityOptions o = FastQuality();
    absl::StatusOr<SkeletonQuality> fast = EvaluateSkeleton(m, *s, o);
    o.exact_winding = true;
    absl::StatusOr<SkeletonQuality> brute = EvaluateSkeleton(m, *s, o);
    ASSERT_TRUE(fast.ok() && brute.ok());
    EXPECT_GT(fast->mesh_boundary_loops, 0);
    EXPECT_EQ(fast->inside_fraction, brute->inside_fraction);
    EXPECT_EQ(fast->max_outside_distance, brute->max_outside_distance);
    EXPECT_EQ(brute->exact_winding_samples, brute->skeleton_samples);
  }
}

// `m` with `count` random faces (from `seed`) deleted: no two deleted faces share a
// vertex, or, when corners_may_touch, no two share an edge (they may share a corner).
mesh::TriangleMesh CutHoles(const mesh::TriangleMesh& m, int count, uint64_t seed,
                            bool corners_may_touch) {
  std::vector<char> drop(m.faces.size(), 0), touched(m.vertices.size(), 0);
  std::set<std::pair<uint32_t, uint32_t>> cut;
  auto key = [](uint32_t a, uint32_t b) { return std::make_pair(std::min(a, b), std::max(a, b)); };
  std::mt19937_64 rng(seed);
  for (int deleted = 0, tries = 0; deleted < count && tries < 1'000'000; ++tries) {
    const size_t f = rng() % m.faces.size();
    const mesh::Face& t = m.faces[f];
    const bool blocked =
        corners_may_touch ? drop[f] || cut.count(key(t[0], t[1])) || cut.count(key(t[1], t[2])) ||
                                cut.count(key(t[2], t[0]))
                          : touched[t[0]] || touched[t[1]] || touched[t[2]];
    if (blocked) continue;
    for (int k = 0; k < 3; ++k) {
      touched[t[k]] = 1;
      cut.insert(key(t[k], t[(k + 1) % 3]));
    }
    drop[f] = 1;
    ++deleted;
  }
  mesh::TriangleMesh holes;
  holes.vertices = m.vertices;
  for (size_t f = 0; f < m.faces.size(); ++f)
    if (!drop[f]) holes.faces.push_back(m.faces[f]);
  return holes;
}

TEST(DcgTest, ManyHolesKeepTheShapeAndItsGenus) {
  // eight.off Loop-subdivided twice with 1,200 random faces deleted, no two sharing a
  // vertex: 1,200 triangular boundary loops, each a disc the poles are tested against
  // (through the disc tree). The shape is still the eight: a skeleton inside the solid
  // (by winding number) with its two genus cycles.
  mesh::TriangleMesh m = Load("eight.off");
  for (int k = 0; k < 2; ++k) m = meshopt::bench::LoopSubdivide(m);
  const mesh::TriangleMesh holes = CutHoles(m, 1200, 4, /*corners_may_touch=*/false);
  DcgStats stats;
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(holes, {}, {}, &stats);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(stats.boundary_edges, 3 * 1200);
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(holes, *s, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->mesh_boundary_loops, 1200);
  EXPECT_EQ(q->genus, 2);
  EXPECT_EQ(q->cycles, 2);
  EXPECT_GE(q->inside_fraction, 0.995) << "max outside " << q->max_outside_distance;
  EXPECT_LT(q->max_outside_distance, 0.005);  // 99.88 % and 0.29 % of the diagonal
}

TEST(DcgTest, HolesTouchingAtCornersKeepTheGenusCycles) {
  // As above, but deleted faces may share a corner (not an edge): the shared corners are
  // pinched vertices, where holes touch. The genus the cycle pruning keeps must still be
  // the eight's 2 (counting each pinched vertex once made it hundreds).
  mesh::TriangleMesh m = Load("eight.off");
  for (int k = 0; k < 2; ++k) m = meshopt::bench::LoopSubdivide(m);
  const mesh::TriangleMesh holes = CutHoles(m, 1200, 5, /*corners_may_touch=*/true);
  ASSERT_GT(mesh::ComputeSurfaceTopology(holes).pinched_vertices, 100);
  DcgStats stats;
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(holes, {}, {}, &stats);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(stats.genus, 2);
  absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(holes, *s, FastQuality());
  ASSERT_TRUE(q.ok()) << q.status();
  EXPECT_EQ(q->genus, 2);
  EXPECT_EQ(q->cycles, 2);
}

TEST(DcgTest, OpenPigHasAnEndPointPerLeg) {
  // pig.off's four legs are open tubes: each sole is a boundary loop (11 edges; the other
  // holes are cracks of 3-4 edges). The hind legs are too short to be prongs of the scale
  // function next to the rump; each leg must still end in an end point near its sole.
  const mesh::TriangleMesh m = Load("pig.off");
  const std::vector<testing::Loop> soles = testing::BoundaryLoops(m, 8);
  ASSERT_EQ(soles.size(), 4u);
  DcgStats stats;
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {}, {}, &stats);
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_GE(stats.open_ends, 1);
  for (const testing::Loop& sole : soles) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const SkeletonNode& n : s->nodes)
      if (n.type == NodeType::kEnd) nearest = std::min(nearest, (n.position - sole.centre).norm());
    EXPECT_LT(nearest, 3 * sole.spread) << "sole at " << sole.centre.transpose();
  }
}

TEST(DcgTest, ProgressIsMonotoneAndCancellationStops) {
  const mesh::TriangleMesh m = Load("eight.off");
  std::vector<double> seen;
  absl::StatusOr<Skeleton> s = ExtractDcgSkeleton(m, {}, [&](double f, std::string_view) {
    seen.push_back(f);
    return true;
  });
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_GE(seen.size(), 5u);
  for (size_t i = 1; i < seen.size(); ++i) EXPECT_GE(seen[i], seen[i - 1]);
  EXPECT_EQ(seen.back(), 1.0);
  for (int stop_after : {0, 3, 8}) {
    int calls = 0;
    absl::StatusOr<Skeleton> c =
        ExtractDcgSkeleton(m, {}, [&](double, std::string_view) { return calls++ < stop_after; });
    EXPECT_EQ(c.status().code(), absl::StatusCode::kCancelled) << stop_after;
    EXPECT_EQ(calls, stop_after + 1);
  }
}

TEST(DcgTest, BadInputIsRefused) {
  mesh::TriangleMesh empty;
  EXPECT_EQ(ExtractDcgSkeleton(empty, {}).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh m = Load("eight.off");
  mesh::TriangleMesh nan = m;
  nan.vertices[3][1] = std::numeric_limits<float>::quiet_NaN();
  EXPECT_EQ(ExtractDcgSkeleton(nan, {}).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh bad_index = m;
  bad_index.faces[5][2] = 100000;
  EXPECT_EQ(ExtractDcgSkeleton(bad_index, {}).status().code(),
            absl::StatusCode::kInvalidArgument);
  // A flat sheet has no interior.
  mesh::TriangleMesh sheet;
  sheet.vertices = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  sheet.faces = {{0, 1, 2}, {0, 2, 3}};
  absl::Status st = ExtractDcgSkeleton(sheet, {}).status();
  EXPECT_EQ(st.code(), absl::StatusCode::kInvalidArgument) << st;
  // Options out of range.
  for (int k = 0; k < 7; ++k) {
    DcgOptions o;
    if (k == 0) o.smoothness_ratio = 0;
    if (k == 1) o.surface_samples = 5'000'000;
    if (k == 2) o.force_rays = 1;
    if (k == 3) o.polyline_spacing = std::numeric_limits<double>::quiet_NaN();
    if (k == 4) o.geodesic_sources = 0;
    if (k == 5) o.snake_iterations = -1;
    if (k == 6) o.centring_iterations = -1;
    EXPECT_EQ(ExtractDcgSkeleton(m, o).status().code(), absl::StatusCode::kInvalidArgument) << k;
  }
}

}  // namespace
}  // namespace lightbone::skeleton
