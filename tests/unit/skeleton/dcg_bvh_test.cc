// Tests of the DCG skeleton's triangle BVH and mesh oracle (common/skeleton/dcg_bvh.h,
// dcg_internal.h) against brute force over every triangle and CGAL's inside test, on
// CGAL meshes: a closed one of genus 3 (elephant) and an open one (pig).
#include "common/skeleton/dcg_bvh.h"

#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <utility>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/mesh/mesh_io.h"
#include "common/skeleton/dcg_internal.h"
#include "common/skeleton/winding_number.h"
#include "common/skeleton/mesh_query.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::skeleton::dcg_internal {
namespace {

using Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();

mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

struct Soup {
  std::vector<Vector3d> a, b, c;
  std::vector<uint32_t> id;
  Vector3d lo, hi;
};

Soup MakeSoup(const mesh::TriangleMesh& m) {
  Soup s;
  auto at = [&](uint32_t v) {
    return Vector3d(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]);
  };
  s.lo = Vector3d::Constant(kInf);
  s.hi = -s.lo;
  for (size_t i = 0; i < m.faces.size(); ++i) {
    const mesh::Face& f = m.faces[i];
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
    s.a.push_back(at(f[0]));
    s.b.push_back(at(f[1]));
    s.c.push_back(at(f[2]));
    s.id.push_back(static_cast<uint32_t>(i));
    for (const Vector3d& p : {s.a.back(), s.b.back(), s.c.back()}) {
      s.lo = s.lo.cwiseMin(p);
      s.hi = s.hi.cwiseMax(p);
    }
  }
  return s;
}

// Ray-triangle by the plane hit and the signs of the sub-triangle orientations (a
// formulation independent of the BVH's Moller-Trumbore test).
double BruteFirstHit(const Soup& s, const Vector3d& p, const Vector3d& d) {
  double best = kInf;
  for (size_t i = 0; i < s.a.size(); ++i) {
    const Vector3d n = (s.b[i] - s.a[i]).cross(s.c[i] - s.a[i]);
    const double dn = d.dot(n);
    if (dn == 0) continue;
    const double t = (s.a[i] - p).dot(n) / dn;
    if (!(t >= 0)) continue;
    const Vector3d x = p + t * d;
    const double w0 = (s.b[i] - x).cross(s.c[i] - x).dot(n);
    const double w1 = (s.c[i] - x).cross(s.a[i] - x).dot(n);
    const double w2 = (s.a[i] - x).cross(s.b[i] - x).dot(n);
    if (w0 >= 0 && w1 >= 0 && w2 >= 0) best = std::min(best, t * d.norm());
  }
  return best;
}

// Closest point on a triangle by minimizing over the face (projection, if inside) and
// the three edges.
Vector3d BruteClosestOnTriangle(const Vector3d& p, const Vector3d& a, const Vector3d& b,
                                const Vector3d& c) {
  auto on_segment = [&](const Vector3d& x, const Vector3d& y) {
    const Vector3d e = y - x;
    const double t = std::clamp((p - x).dot(e) / e.squaredNorm(), 0.0, 1.0);
    return Vector3d(x + t * e);
  };
  const Vector3d n = (b - a).cross(c - a).normalized();
  const Vector3d q = p - (p - a).dot(n) * n;
  const double w0 = (b - q).cross(c - q).dot(n), w1 = (c - q).cross(a - q).dot(n),
               w2 = (a - q).cross(b - q).dot(n);
  if (w0 >= 0 && w1 >= 0 && w2 >= 0) return q;
  Vector3d best = on_segment(a, b);
  for (const Vector3d& e : {on_segment(b, c), on_segment(c, a)}) {
    if ((e - p).squaredNorm() < (best - p).squaredNorm()) best = e;
  }
  return best;
}

std::vector<Vector3d> QueryPoints(const Soup& s, int count, uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Vector3d ext = s.hi - s.lo;
  std::vector<Vector3d> out;
  for (int i = 0; i < count; ++i) {
    // The box grown by 10 % on each side, so some points are outside the mesh's box.
    out.push_back(s.lo - 0.1 * ext +
                  Vector3d(u(rng), u(rng), u(rng)).cwiseProduct(1.2 * ext));
  }
  return out;
}

TEST(DcgBvhTest, FirstHitMatchesBruteForce) {
  for (const char* name : {"elephant.off", "pig.off"}) {
    const mesh::TriangleMesh m = Load(name);
    ASSERT_FALSE(m.faces.empty());
    const Soup s = MakeSoup(m);
    const TriangleBvh bvh(s.a, s.b, s.c, s.id);
    const double diag = (s.hi - s.lo).norm();
    const std::vector<Vector3d> dirs = SphereDirections(24);
    int hits = 0, misses = 0;
    for (const Vector3d& p : QueryPoints(s, 60, 7)) {
      for (const Vector3d& d : dirs) {
        const double want = BruteFirstHit(s, p, d);
        const double got = bvh.FirstHit(p, d);
        if (std::isinf(want)) {
          // Only a ray within rounding of an edge may differ: none of these.
          EXPECT_TRUE(std::isinf(got)) << name << " " << p.transpose() << " / " << d.transpose();
          ++misses;
        } else {
          EXPECT_NEAR(got, want, 1e-9 * diag) << name << " " << p.transpose();
          ++hits;
        }
      }
    }
    EXPECT_GT(hits, 100) << name;
    EXPECT_GT(misses, 100) << name;
    // A ray scaled by 3 reports the distance, not the ray parameter.
    const Vector3d p = s.lo - 0.1 * (s.hi - s.lo);
    const Vector3d d = ((s.a[0] + s.b[0] + s.c[0]) / 3.0 - p).normalized();
    ASSERT_TRUE(std::isfinite(bvh.FirstHit(p, d))) << name;
    EXPECT_NEAR(bvh.FirstHit(p, 3 * d), bvh.FirstHit(p, d), 1e-12 * diag) << name;
  }
}

TEST(DcgBvhTest, ClosestMatchesBruteForceAndBreaksTiesByPlaneDistance) {
  const mesh::TriangleMesh m = Load("elephant.off");
  ASSERT_FALSE(m.faces.empty());
  const Soup s = MakeSoup(m);
  const TriangleBvh bvh(s.a, s.b, s.c, s.id);
  const double diag = (s.hi - s.lo).norm();
  std::vector<Vector3d> queries = QueryPoints(s, 150, 3);
  // Points straight off vertices: their closest point is the vertex, on every face
  // around it (a tie).
  for (size_t v = 0; v < m.vertices.size(); v += 97) {
    const Vector3d x(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]);
    Vector3d n = Vector3d::Zero();
    for (const mesh::Face& f : m.faces) {
      if (f[0] != v && f[1] != v && f[2] != v) continue;
      const auto at = [&](uint32_t k) {
        return Vector3d(m.vertices[k][0], m.vertices[k][1], m.vertices[k][2]);
      };
      n += (at(f[1]) - at(f[0])).cross(at(f[2]) - at(f[0]));
    }
    queries.push_back(x + 1e-3 * diag * n.normalized());
  }
  for (const Vector3d& p : queries) {
    double want = kInf;
    std::vector<double> d2(s.a.size());
    for (size_t i = 0; i < s.a.size(); ++i) {
      d2[i] = (BruteClosestOnTriangle(p, s.a[i], s.b[i], s.c[i]) - p).squaredNorm();
      want = std::min(want, d2[i]);
    }
    Vector3d closest;
    uint32_t face = 0;
    const double got = bvh.Closest(p, &closest, &face);
    EXPECT_NEAR(got, std::sqrt(want), 1e-9 * diag);
    EXPECT_NEAR((closest - p).norm(), got, 1e-9 * diag);
    // The reported face is a nearest one and, among the nearest, one whose plane is
    // farthest from p.
    double best_plane = -1, face_plane = -1;
    bool face_nearest = false;
    for (size_t i = 0; i < s.a.size(); ++i) {
      if (d2[i] > want * (1 + 1e-9) + 1e-24) continue;
      const Vector3d n = (s.b[i] - s.a[i]).cross(s.c[i] - s.a[i]).normalized();
      const double plane = std::abs((p - s.a[i]).dot(n));
      best_plane = std::max(best_plane, plane);
      if (s.id[i] == face) {
        face_nearest = true;
        face_plane = plane;
      }
    }
    ASSERT_TRUE(face_nearest) << p.transpose();
    EXPECT_NEAR(face_plane, best_plane, 1e-9 * diag) << p.transpose();
  }
}

// A closed mesh: the parity test agrees with CGAL's Side_of_triangle_mesh. An open one
// (pig.off: its legs are open tubes): with the brute-force winding number, |w| >= 1/2,
// the definition the quality measures use (CGAL's test needs a closed surface).
TEST(DcgBvhTest, OracleInsideAgreesWithCgalOrTheWindingNumber) {
  for (const char* name : {"elephant.off", "pig.off"}) {
    const mesh::TriangleMesh m = Load(name);
    ASSERT_FALSE(m.faces.empty());
    const bool open = std::string(name) == "pig.off";
    absl::StatusOr<std::unique_ptr<MeshOracle>> oracle = MeshOracle::Create(m);
    ASSERT_TRUE(oracle.ok()) << oracle.status();
    absl::StatusOr<std::unique_ptr<MeshQuery>> query = MeshQuery::Create(m);
    ASSERT_TRUE(query.ok()) << query.status();
    const Soup s = MakeSoup(m);
    int inside = 0, outside = 0, cgal_differs = 0;
    for (const Vector3d& p : QueryPoints(s, 2000, 5)) {
      const bool cgal = (*query)->Inside(p);
      const bool want = open ? std::abs(BruteForceWindingNumber(m, p)) >= 0.5 : cgal;
      EXPECT_EQ((*oracle)->Inside(p), want) << name << " " << p.transpose();
      cgal_differs += cgal != want;
      ++(want ? inside : outside);
    }
    EXPECT_GT(inside, 50) << name;
    EXPECT_GT(outside, 50) << name;
    if (open) {
      EXPECT_GT(cgal_differs, 0) << "no query point near the pig's open soles";
    } else {
      // On the surface counts as inside (vertices: the parity rays start on a triangle
      // and the exact CGAL test decides).
      for (size_t i = 0; i < s.a.size(); i += 101) {
        EXPECT_TRUE((*oracle)->Inside(s.a[i])) << name << " " << s.a[i].transpose();
      }
    }
  }
}

// The boundary-loop discs of an open mesh, as the DCG builds them (dcg.h): centroid of
// the loop's vertices, normal of the closing fan, radius to the farthest vertex.
std::vector<CutDisc> LoopDiscs(const mesh::TriangleMesh& m) {
  std::map<std::pair<uint32_t, uint32_t>, int> uses;
  for (const mesh::Face& f : m.faces)
    for (int k = 0; k < 3; ++k) ++uses[{std::min(f[k], f[(k + 1) % 3]), std::max(f[k], f[(k + 1) % 3])}];
  std::vector<uint32_t> parent(m.vertices.size());
  for (size_t i = 0; i < parent.size(); ++i) parent[i] = static_cast<uint32_t>(i);
  auto find = [&](uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  for (const auto& [e, n] : uses)
    if (n == 1) parent[find(e.first)] = find(e.second);
  std::map<uint32_t, std::set<uint32_t>> loop_vertices;
  for (const auto& [e, n] : uses)
    if (n == 1) loop_vertices[find(e.first)].insert({e.first, e.second});
  std::map<uint32_t, CutDisc> disc;
  auto at = [&](uint32_t v) { return Vector3d(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]); };
  for (const auto& [root, vs] : loop_vertices) {
    CutDisc d;
    d.centre = Vector3d::Zero();
    d.normal = Vector3d::Zero();
    for (uint32_t v : vs) d.centre += at(v);
    d.centre /= static_cast<double>(vs.size());
    for (uint32_t v : vs) d.radius = std::max(d.radius, (at(v) - d.centre).norm());
    disc[root] = d;
  }
  for (const mesh::Face& f : m.faces)
    for (int k = 0; k < 3; ++k) {
      const uint32_t p = f[k], q = f[(k + 1) % 3];
      if (uses[{std::min(p, q), std::max(p, q)}] != 1) continue;
      CutDisc& d = disc[find(p)];
      d.normal += (at(p) - at(q)).cross(d.centre - at(q));
    }
  std::vector<CutDisc> out;
  for (auto& [root, d] : disc) {
    if (!(d.normal.norm() > 0)) continue;
    d.normal.normalize();
    out.push_back(d);
  }
  return out;
}

// DistanceBelow(y, limit) must give LinearDistance(y) whenever that is <= limit, and a
// value above the limit otherwise: the DCG only compares the distance with a limit.
void ExpectDiscTreeMatches(const std::vector<CutDisc>& discs, const std::vector<Vector3d>& queries) {
  const DiscTree tree(discs);
  ASSERT_EQ(tree.size(), discs.size());
  int checked = 0, within = 0, past = 0;
  for (const Vector3d& y : queries) {
    const double linear = tree.LinearDistance(y);
    if (linear < 0) ++past;
    for (double limit : {0.0, 1e-6, 1e-3, 1e-2, 0.1, 1.0, kInf}) {
      const double fast = tree.DistanceBelow(y, limit);
      if (linear <= limit) {
        EXPECT_EQ(fast, linear) << y.transpose() << " limit " << limit;
        ++within;
      } else {
        EXPECT_GT(fast, limit) << y.transpose() << " linear " << linear;
      }
      ++checked;
    }
  }
  EXPECT_GT(within, checked / 20);
  EXPECT_GT(past, 0);
}

TEST(DcgBvhTest, DiscTreeMatchesTheLinearScanOnRealHoles) {
  // elephant-with-holes (106 loops) and pig (7): queries in the box and beside each disc
  // (on its axis, either side, and just off its rim).
  for (const char* name : {"elephant-with-holes.off", "pig.off"}) {
    SCOPED_TRACE(name);
    const mesh::TriangleMesh m = Load(name);
    const std::vector<CutDisc> discs = LoopDiscs(m);
    ASSERT_GE(discs.size(), 5u);
    std::vector<Vector3d> queries = QueryPoints(MakeSoup(m), 2000, 5);
    std::mt19937_64 rng(9);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    for (const CutDisc& d : discs) {
      for (int i = 0; i < 20; ++i) {
        const Vector3d side = Vector3d(u(rng), u(rng), u(rng)).cross(d.normal);
        const double along = 1.5 * d.radius * u(rng);
        const Vector3d lateral =
            side.norm() > 0 ? Vector3d(1.2 * d.radius * std::abs(u(rng)) * side.normalized())
                            : Vector3d::Zero();
        queries.push_back(d.centre + along * d.normal + lateral);
      }
    }
    ExpectDiscTreeMatches(discs, queries);
  }
}

TEST(DcgBvhTest, DiscTreeMatchesTheLinearScanOnThousandsOfDiscs) {
  // 5,000 discs of radii from 1e-3 to 0.1 on a unit sphere, normals near the outward
  // radial direction; queries uniform in [-1.5, 1.5]^3 and near the sphere.
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<CutDisc> discs;
  while (discs.size() < 5000) {
    const Vector3d p(u(rng), u(rng), u(rng));
    if (!(p.norm() > 0.1 && p.norm() <= 1)) continue;
    CutDisc d;
    d.centre = p.normalized();
    d.normal = (d.centre + 0.3 * Vector3d(u(rng), u(rng), u(rng))).normalized();
    d.radius = std::pow(10.0, -2 + u(rng));
    discs.push_back(d);
  }
  std::vector<Vector3d> queries;
  for (int i = 0; i < 3000; ++i) queries.push_back(1.5 * Vector3d(u(rng), u(rng), u(rng)));
  for (int i = 0; i < 3000; ++i) {
    const CutDisc& d = discs[i % discs.size()];
    queries.push_back(d.centre + d.radius * Vector3d(u(rng), u(rng), u(rng)));
  }
  ExpectDiscTreeMatches(discs, queries);
  const DiscTree none({});
  EXPECT_EQ(none.DistanceBelow(Vector3d::Zero(), 1.0), kInf);
  EXPECT_EQ(none.LinearDistance(Vector3d::Zero()), kInf);
}

}  // namespace
}  // namespace lightbone::skeleton::dcg_internal
