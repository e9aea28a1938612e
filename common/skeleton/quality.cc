// File: quality.cc
#include "common/skeleton/quality.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <numeric>
#include <random>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "common/mesh/topology.h"
#include "common/mesh/union_find.h"
#include "common/skeleton/export.h"
#include "common/skeleton/mesh_query.h"
#include "common/skeleton/kd_tree.h"
#include "common/skeleton/winding_number.h"

namespace lightbone::skeleton {
namespace {

double Uniform01(std::mt19937_64& rng) { return (rng() >> 11) * (1.0 / 9007199254740992.0); }

Eigen::Vector3d V(const mesh::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

double Diagonal(const mesh::TriangleMesh& m) {
  const mesh::Bounds b = mesh::ComputeBounds(m);
  return (V(b.max) - V(b.min)).norm();
}

// Area-uniform samples of the surface.
std::vector<Eigen::Vector3d> SampleSurface(const mesh::TriangleMesh& m, int n, uint64_t seed) {
  std::vector<double> cdf(m.faces.size());
  double total = 0;
  for (size_t f = 0; f < m.faces.size(); ++f) {
    const Eigen::Vector3d a = V(m.vertices[m.faces[f][0]]);
    const Eigen::Vector3d b = V(m.vertices[m.faces[f][1]]);
    const Eigen::Vector3d c = V(m.vertices[m.faces[f][2]]);
    total += 0.5 * (b - a).cross(c - a).norm();
    cdf[f] = total;
  }
  std::vector<Eigen::Vector3d> out;
  if (total <= 0) return out;
  std::mt19937_64 rng(seed);
  out.reserve(n);
  for (int i = 0; i < n; ++i) {
    const double t = Uniform01(rng) * total;
    size_t f = std::lower_bound(cdf.begin(), cdf.end(), t) - cdf.begin();
    f = std::min(f, cdf.size() - 1);
    double u = Uniform01(rng), v = Uniform01(rng);
    if (u + v > 1) {
      u = 1 - u;
      v = 1 - v;
    }
    const Eigen::Vector3d a = V(m.vertices[m.faces[f][0]]);
    const Eigen::Vector3d b = V(m.vertices[m.faces[f][1]]);
    const Eigen::Vector3d c = V(m.vertices[m.faces[f][2]]);
    out.push_back(a + u * (b - a) + v * (c - a));
  }
  return out;
}

double Quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  const size_t k = std::min(v.size() - 1, static_cast<size_t>(q * (v.size() - 1) + 0.5));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[k];
}

Eigen::AlignedBox3d SkeletonBox(const Skeleton& s) {
  Eigen::AlignedBox3d box;
  for (const SkeletonNode& n : s.nodes) box.extend(n.position);
  for (const SkeletonEdge& e : s.edges)
    for (const Eigen::Vector3d& p : e.polyline) box.extend(p);
  return box;
}

}  // namespace

std::vector<Eigen::Vector3d> SampleSkeleton(const Skeleton& s, double step) {
  constexpr size_t kMax = 5'000'000;
  std::vector<Eigen::Vector3d> out;
  for (const SkeletonNode& n : s.nodes) out.push_back(n.position);
  if (!(step > 0)) return out;
  for (const SkeletonEdge& e : s.edges) {
    for (size_t i = 0; i + 1 < e.polyline.size() && out.size() < kMax; ++i) {
      const Eigen::Vector3d& a = e.polyline[i];
      const Eigen::Vector3d& b = e.polyline[i + 1];
      const double len = (b - a).norm();
      const int pieces = std::min<double>(kMax, std::max(1.0, std::ceil(len / step)));
      // a (j = 0) is included; b is the next segment's a or the node itself.
      for (int j = (i == 0 ? 1 : 0); j < pieces && out.size() < kMax; ++j) {
        out.push_back(a + (b - a) * (static_cast<double>(j) / pieces));
      }
    }
  }
  return out;
}

int SkeletonCycles(const Skeleton& s, int* components) {
  mesh::UnionFind uf(s.nodes.size());
  int comps = static_cast<int>(s.nodes.size());
  int valid_edges = 0;
  for (const SkeletonEdge& e : s.edges) {
    if (e.a < 0 || e.b < 0 || e.a >= static_cast<int>(s.nodes.size()) ||
        e.b >= static_cast<int>(s.nodes.size())) {
      continue;
    }
    ++valid_edges;
    if (uf.Union(e.a, e.b)) --comps;
  }
  if (components != nullptr) *components = comps;
  return valid_edges - static_cast<int>(s.nodes.size()) + comps;
}

absl::StatusOr<int> MeshGenus(const mesh::TriangleMesh& m, int* components, int* boundary_loops) {
  absl::Status valid = mesh::Validate(m);
  if (!valid.ok()) return valid;
  // Welded by exact position: CGAL .off files are indexed, but exported meshes often
  // repeat corners.
  const mesh::SurfaceTopology t = mesh::ComputeSurfaceTopology(m, mesh::VertexIdentity::kPosition);
  if (components != nullptr) *components = t.components;
  if (boundary_loops != nullptr) *boundary_loops = t.boundary_loops;
  return t.genus;
}

double SkeletonDistance(const Skeleton& a, const Skeleton& b, double diagonal, double spacing,
                        double* max_distance) {
  const double inf = std::numeric_limits<double>::infinity();
  if (max_distance != nullptr) *max_distance = inf;
  if (a.nodes.empty() || b.nodes.empty()) return inf;
  if (diagonal <= 0) diagonal = SkeletonBox(a).diagonal().norm();
  if (!(diagonal > 0) || !std::isfinite(diagonal)) return inf;
  if (!(spacing > 0)) spacing = 0.002;
  const std::vector<Eigen::Vector3d> sa = SampleSkeleton(a, spacing * diagonal);
  const std::vector<Eigen::Vector3d> sb = SampleSkeleton(b, spacing * diagonal);
  auto one_way = [&](const std::vector<Eigen::Vector3d>& from,
                     const std::vector<Eigen::Vector3d>& to, double* worst) {
    KdTree grid(&to);
    double sum = 0;
    *worst = 0;
    for (const Eigen::Vector3d& p : from) {
      double d = 0;
      grid.Nearest(p, &d);
      sum += d;
      *worst = std::max(*worst, d);
    }
    return sum / from.size();
  };
  double wa = 0, wb = 0;
  const double mean = 0.5 * (one_way(sa, sb, &wa) + one_way(sb, sa, &wb));
  if (max_distance != nullptr) *max_distance = std::max(wa, wb) / diagonal;
  return mean / diagonal;
}

absl::StatusOr<SkeletonQuality> EvaluateSkeleton(const mesh::TriangleMesh& m,
                                                 const Skeleton& s,
                                                 const QualityOptions& options,
                                                 const ProgressFn& progress) {
  if (options.surface_samples < 1 || options.surface_samples > 10'000'000) {
    return absl::InvalidArgumentError(
        absl::StrCat("surface_samples ", options.surface_samples, " not in [1, 10000000]"));
  }
  if (!(options.skeleton_spacing > 0 && options.skeleton_spacing <= 1)) {
    return absl::InvalidArgumentError("skeleton_spacing must be in (0, 1]");
  }
  absl::Status valid = mesh::Validate(m);
  if (!valid.ok()) return valid;
  absl::Status sv = ValidateSkeleton(s);
  if (!sv.ok()) return sv;
  if (s.nodes.empty()) return absl::InvalidArgumentError("skeleton has no nodes");

  SkeletonQuality q;
  q.diagonal = Diagonal(m);
  if (!(q.diagonal > 0)) return absl::InvalidArgumentError("mesh has no extent");
  q.nodes = static_cast<int>(s.nodes.size());
  q.edges = static_cast<int>(s.edges.size());
  {
    Skeleton typed = s;
    AssignNodeTypes(&typed);
    for (const SkeletonNode& n : typed.nodes) {
      if (n.type == NodeType::kEnd) ++q.end_points;
      if (n.type == NodeType::kJoint) ++q.joints;
      if (n.type == NodeType::kConnection) ++q.connections;
    }
  }
  q.cycles = SkeletonCycles(s, &q.skeleton_components);
  absl::StatusOr<int> genus = MeshGenus(m, &q.mesh_components, &q.mesh_boundary_loops);
  if (!genus.ok()) return genus.status();
  q.genus = *genus;

  // Bounded O(F log F) set-up (genus, AABB tree, winding hierarchy), with a chance to
  // cancel between its parts.
  if (absl::Status st = ReportProgress(progress, 0.0, "quality"); !st.ok()) return st;
  absl::StatusOr<std::unique_ptr<MeshQuery>> query = MeshQuery::Create(m);
  if (!query.ok()) return query.status();
  if (absl::Status st = ReportProgress(progress, 0.03, "quality"); !st.ok()) return st;

  const std::vector<Eigen::Vector3d> ks = SampleSkeleton(s, options.skeleton_spacing * q.diagonal);
  q.skeleton_samples = static_cast<int>(ks.size());
  // On an open mesh the crossing parity of a ray depends on whether the ray leaves
  // through a hole; the generalized winding number (the solid angle of the surface seen
  // from the point over 4 pi) does not: it is 1 inside and 0 outside a closed surface,
  // and a hole only lowers it by the solid angle the hole subtends. Inside is >= 1/2,
  // evaluated hierarchically (winding_number.h), more finely and then exactly near 1/2.
  const bool open = q.mesh_boundary_loops > 0;
  std::unique_ptr<WindingNumber> winding;
  if (open && !options.exact_winding) winding = std::make_unique<WindingNumber>(m);
  if (absl::Status st = ReportProgress(progress, 0.05, "quality"); !st.ok()) return st;
  int inside = 0;
  // Progress (and a chance to cancel) every kReportEvery samples and after every
  // brute-force winding number (O(faces) each).
  constexpr int kReportEvery = 2048;
  int since_report = 0;
  for (size_t i = 0; i < ks.size(); ++i) {
    const Eigen::Vector3d& k = ks[i];
    bool in = false, exact = false;
    if (!open) {
      in = (*query)->Inside(k);
    } else if (options.exact_winding) {
      in = std::abs(BruteForceWindingNumber(m, k)) >= 0.5;
      exact = true;
    } else {
      bool refined = false;
      in = winding->Inside(k, &exact, &refined);
      if (refined) since_report += kReportEvery / 16;
    }
    if (exact) ++q.exact_winding_samples;
    since_report += exact ? kReportEvery : 1;
    if (in) {
      ++inside;
    } else {
      q.max_outside_distance = std::max(q.max_outside_distance, (*query)->Distance(k));
    }
    if (since_report >= kReportEvery) {
      since_report = 0;
      if (absl::Status st = ReportProgress(progress, 0.05 + 0.85 * (i + 1) / ks.size(), "quality");
          !st.ok()) {
        return st;
      }
    }
  }
  q.inside_fraction = ks.empty() ? 0 : static_cast<double>(inside) / ks.size();
  q.max_outside_distance /= q.diagonal;

  // Appendix B.
  if (absl::Status st = ReportProgress(progress, 0.9, "quality"); !st.ok()) return st;
  const std::vector<Eigen::Vector3d> vs = SampleSurface(m, options.surface_samples, options.seed);
  KdTree grid(&ks);
  std::vector<int> owner(vs.size());
  std::vector<double> rho(vs.size());
  std::vector<double> r(ks.size(), std::numeric_limits<double>::infinity());
  for (size_t i = 0; i < vs.size(); ++i) {
    owner[i] = grid.Nearest(vs[i], &rho[i]);
    r[owner[i]] = std::min(r[owner[i]], rho[i]);
  }
  std::vector<double> e;
  e.reserve(vs.size());
  double sum2 = 0;
  for (size_t i = 0; i < vs.size(); ++i) {
    const double rk = r[owner[i]];
    if (rk < 1e-9 * q.diagonal) {
      ++q.appendix_b_skipped;
      continue;
    }
    const double ev = (rho[i] - rk) / rk;
    e.push_back(ev);
    sum2 += ev * ev;
  }
  q.appendix_b_samples = static_cast<int>(e.size());
  q.appendix_b_rms = e.empty() ? 0 : std::sqrt(sum2 / e.size());
  q.appendix_b_median = Quantile(e, 0.5);
  q.appendix_b_p95 = Quantile(e, 0.95);
  if (absl::Status st = ReportProgress(progress, 1.0, "quality"); !st.ok()) return st;
  return q;
}

}  // namespace lightbone::skeleton
