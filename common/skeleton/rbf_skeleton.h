// File: rbf_skeleton.h
//
// The RBF skeleton of Ma, Wu & Ouhyoung, "Skeleton Extraction of 3D Objects with Radial
// Basis Functions" (sec. 5; the report's sec. 4.2):
//   1. Fit an RBF implicit f to the mesh (common/implicit/rbf.h; f = 0 on the surface,
//      growing inwards): dense on at most 1,000 centres, or, where that fit cannot
//      reproduce its constraints (walls thinner than its normal offset), the partition
//      of unity on more (`pu_fallback_vertices`).
//   2. Gradient ascent of surface points (the welded mesh vertices, or a voxel-grid
//      resampling of at most `max_seeds` of them: the paper's "dense sampling" remark),
//      v <- v + step * grad f / |grad f|, halving the step whenever f would decrease.
//   3. Cluster the end points of the ascent.
//   4. Links inherited from mesh edges: two vertices joined by a mesh edge whose points
//      land in different clusters link those clusters. Vertices that were not ascended
//      (or whose ascent was rejected, see below) take the cluster of the nearest ascended
//      vertex along the mesh (multi-source Dijkstra).
//   5. Snake refinement of every link on planes perpendicular to it (snake.h, Appendix A).
//   6. (Lightbone, closed surfaces) Centring: the ridge of f the snakes follow runs off the
//      middle of thick parts, so each chain's points climb the distance to the surface
//      in their normal planes (centring.h), the moves smoothed along the chain; ends
//      and joints stay, connection nodes follow (`centring_iterations`).
//
// Where the ascent stops (`stop`):
//  - kLocalMaximum (the paper): until f stops increasing (step below 1e-4 diagonal).
//    Known weakness (the paper's sec. 6): thin limbs usually hold no local maximum of f of
//    their own, so fingers, tails and ears drain into the body and get no branch.
//  - kRidge (Lightbone's default): until the ascent direction has turned by more than
//    `ridge_angle_deg` from its starting direction (the point has crossed the ridge of f,
//    the medial axis of its limb; the crossing is then bisected). A rejected ascent (it
//    ran along a limb instead: travelled more than `max_travel_ratio` times its final
//    distance to the surface, or ended outside) inherits its cluster from its
//    neighbours. Clusters then sample the whole medial curve, so every limb gets a branch.
//
// Topology clean-up (both modes): links inherited from mesh edges form a triangle
// wherever three clusters meet at a mesh face; those triangles are 2-cells of the
// cluster complex and are collapsed through their weakest free edge (an elementary
// collapse keeps the homotopy type), and any remaining cycle beyond the mesh genus is cut
// at the weakest edge of the shortest cycle. Spurs whose balls reach out of the union of
// the other clusters' balls by less than `limb_extrusion` times their own thickness are
// removed, least significant first (rbf_skeleton.cc, PruneInsignificantBranches); then
// prongs thinner than the clustering's resolution (min_cluster_radius x diagonal) whose
// joints lie in one connected region of clusters thinner than it keep only the most
// significant prong: clusters spaced at that resolution sample the flattened tip of one
// limb (a hoof, a clawed foot, a flat ear) as a fork or a fan, so its prongs are one limb;
// so are two spurs of one joint whose tips, thinner than the resolution, see each other
// through a part thinner than it (a flat ear forked at the head's joint).
// Last, a spur whose balls lie inside the convex hull of the other clusters' balls widens
// the shape in no direction (a bump between two legs, a twig under the jaw) and is not a
// visible limb: removed, weakest first, unless its joint lies on a cycle (the hull around
// a hole is not the body).
// Chains
// of degree-2 clusters are merged into edges whose nodes are kept at most `node_spacing`
// apart. A snake candidate that left the mesh returns to its start; then each polyline is
// checked every `inside_spacing` and points outside are pushed back inside along the
// surface normal (counted in the stats).
//
// Node types follow the degrees (end 1, joint >= 3, connection 2); node radius = distance
// to the surface.
#ifndef LIGHTBONE_COMMON_SKELETON_RBF_SKELETON_H_
#define LIGHTBONE_COMMON_SKELETON_RBF_SKELETON_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/implicit/rbf.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"
#include "common/skeleton/skeleton.h"

namespace lightbone::skeleton {

enum class RbfAscentStop { kLocalMaximum, kRidge };

// The implicit the skeleton uses by default: the paper's IMQ basis, c = 0.1, dense, on
// at most 1,000 centres (2,000 constraints, the size of the paper's Table 1).
inline implicit::RbfOptions DefaultSkeletonRbfOptions() {
  implicit::RbfOptions o;
  o.basis = implicit::RbfBasis::kInverseMultiquadric;
  o.solver = implicit::RbfSolver::kDense;
  o.max_vertices = 1000;
  o.threads = 1;
  return o;
}

struct RbfSkeletonOptions {
  implicit::RbfOptions rbf = DefaultSkeletonRbfOptions();
  // Centre budget of ExtractRbfSkeleton's fit: if > 0, at most this x sqrt(V) centres
  // (V: the vertices the faces use; and at most rbf.max_vertices). The dense fit costs
  // O(centres^3) and the ascent O(seeds x centres), so centres ~ sqrt(V) balances the
  // two. Off by default: at 10 (hand 2.4x, pig 1.9x faster) the voxel-decimated centres'
  // uneven pattern puts bumps in f that become spurious ridges (a regular cylinder grows
  // 5 end points instead of 2), cow.off's skeleton enters its self-intersecting neck
  // (99.6 % inside by ray parity) and hand.off keeps 3 of its 6 limbs under the
  // limb_extrusion pruning; see BENCHMARKS.md. 0 = rbf.max_vertices alone.
  double centres_per_sqrt_vertex = 0;
  RbfAscentStop stop = RbfAscentStop::kRidge;
  size_t max_seeds = 3000;        // surface points ascended, in [16, 1,000,000]
  // If > 0, at most this x (the implicit's centres) seeds as well (off by default, as
  // above: with 2, seeds much denser than the centres are not ascended).
  double seeds_per_centre = 0;
  int max_ascent_steps = 300;     // per point
  double ascent_step = 0.01;      // initial step, x diagonal
  double ridge_angle_deg = 60;    // kRidge
  double max_travel_ratio = 2.0;  // kRidge: reject ascents travelling farther
  // Clustering: points within cluster_ratio x (the centre's distance to the surface),
  // at least min_cluster_radius x diagonal, join one cluster. kLocalMaximum uses
  // max(min_cluster_radius, paper_cluster_radius) x diagonal.
  double cluster_ratio = 1.0;
  // kRidge: mean-shift steps contracting the ridge points onto their limb's axis (each
  // moves to the mean of the ridge points within its distance to the surface).
  int contraction_steps = 6;
  double min_cluster_radius = 0.02;
  // The clustering measures the distances to the surface of the contracted points lazily
  // (only those that start a cluster or come near the top of the order; bounded above by
  // the surface points found in the ascent). false measures every point: the reference,
  // with the same clusters.
  bool lazy_contracted_distances = true;
  double paper_cluster_radius = 0.04;
  // A spur is kept as a limb when its balls reach out of the other clusters' balls by
  // more than limb_extrusion x its thickness (its largest inscribed radius outside its
  // joint's ball); 2: a limb at least as long as it is wide.
  double limb_extrusion = 2.0;
  // A spur whose clusters hold the tip of a prong of the surface (the watershed of the
  // geodesic scale function, common/meshopt/prongs.h, with prong_smoothness_ratio: the
  // DCG's end points) or an open end of it (a vertex of an edge with one face: a limb
  // cut open at its end) is kept when it protrudes by more than prong_limb_extrusion x
  // its thickness instead: two independent signs of a limb. In [0, limb_extrusion]; 0
  // or limb_extrusion: off.
  double prong_limb_extrusion = 1.5;
  double prong_smoothness_ratio = 0.85;
  int prong_geodesic_sources = 16;
  // Then spurs whose balls all lie inside the convex hull of the other clusters' balls
  // are removed (not a visible limb: they widen the shape in no direction), unless their
  // joint lies on a cycle; weakest first. false: the extrusion and fork rules alone.
  bool prune_inside_hull = true;
  double node_spacing = 0.08;     // x diagonal, between kept connection nodes
  // Snake (Appendix A): w1 external (implicit gradient), w2 internal (Hooke springs).
  double w1 = 1.0;
  double w2 = 0.5;
  int snake_iterations = 40;
  double snake_spacing = 0.01;    // rest spacing of snake candidates, x diagonal
  // After the snakes, on a closed surface, every interior polyline point climbs the
  // distance to the surface in its normal plane, at most its own distance away
  // (centring.h, as the DCG's last step), this many tries; 0: the snakes' polylines as
  // they are. Open surfaces keep the snakes' polylines (the distance to a surface with
  // holes does not bound the solid).
  int centring_iterations = 8;
  double inside_spacing = 0.002;  // polylines checked inside the mesh at this step, x diag
  int threads = 1;                // ascent and snakes; 0 = hardware concurrency
  // ExtractRbfSkeleton works on the mesh turned into its area-weighted principal axes
  // (common/mesh/principal_frame.h, signs by skewness) and turns the skeleton back, so
  // that the box-relative parts (the fit's 2x2x2 frame, the voxel thinning of centres and
  // seeds, spacings as fractions of the diagonal) turn with the model: a rotated copy
  // gets the rotated skeleton (mean distance to the original's 0-1 % of the diagonal on
  // the nine CGAL meshes, against 0.5-3 % in the world frame). Off by default: on those
  // meshes, modelled upright, it costs quality (cow 99.75 % inside, camel 4 ends for 6,
  // armadillo's Appendix B median above CGAL MCF's; BENCHMARKS.md).
  bool principal_frame = false;
  // Stability probe (tests and benchmarks): if > 0, the skeleton is extracted from
  // f (1 + e sin(w . p + phi)) instead of f, with e this relative amount and a fixed
  // smooth pattern (w ~ 3 / diagonal): a perturbation of the fit as a different but
  // equally accurate factorization would give (relative residuals ~1e-15 .. 1e-12 move f
  // by about that much). A stable skeleton does not change under e = 1e-9. In [0, 1e-2].
  double field_perturbation = 0;
  // When the dense fit (rbf) does not reproduce its constraints (walls thinner than its
  // normal offset between centres: plates, blades, soups of open parts), the implicit is
  // fitted again by the partition of unity on at most this many centres (0 = fail
  // instead, with the dense fit's error). The nine CGAL animals never need it.
  size_t pu_fallback_vertices = 8000;
};

struct RbfSkeletonStats {
  implicit::RbfFitStats rbf;
  bool pu_fallback = false;    // the implicit is the partition-of-unity fit (see above)
  int welded_vertices = 0;
  int seeds = 0;               // points ascended
  int rejected_seeds = 0;      // kRidge: ascents rejected (inherit from neighbours)
  long ascent_evaluations = 0; // f + gradient evaluations
  int clusters = 0;
  int contracted_distances = 0;  // distances to the surface measured after the contraction
  int links = 0;               // cluster links inherited from mesh edges
  int triangles = 0;           // 2-cells (faces meeting three clusters)
  int collapsed = 0;           // links removed by collapses
  int cycles_cut = 0;          // links cut beyond the genus
  int pruned_spurs = 0;        // spurs removed, including the merged prongs below
  int merged_prongs = 0;       // prongs of unresolved forks removed (one limb's tip)
  int hull_spurs = 0;          // spurs removed inside the convex hull of the rest
  int prongs = 0;              // surface prongs found (when a spur's significance needed them)
  int prong_spurs = 0;         // kept spurs that are limbs by the prong rule only
  int open_edges = 0;          // edges with one face, open ends for the prong rule
  int snake_points = 0;
  int pushed_inside = 0;       // polyline points moved back inside after the snakes
  int genus = 0;
  // Per stage: wall and thread-CPU seconds.
  double fit_seconds = 0, fit_cpu = 0;
  double ascent_seconds = 0, ascent_cpu = 0;
  double graph_seconds = 0, graph_cpu = 0;  // clustering, links, clean-up
  double snake_seconds = 0, snake_cpu = 0;  // snakes, inside check, radii
  double total_seconds = 0, total_cpu = 0;
};

// InvalidArgument: invalid mesh, options out of range; errors of FitRbf; Cancelled when
// `progress` returns false. The skeleton's method is "rbf". An inside-out mesh (negative
// mesh::SignedVolume) is fitted turned around, so it gives the skeleton of its outward twin.
absl::StatusOr<Skeleton> ExtractRbfSkeleton(const mesh::TriangleMesh& mesh,
                                            const RbfSkeletonOptions& options,
                                            const ProgressFn& progress = {},
                                            RbfSkeletonStats* stats = nullptr);

// The same with an implicit already fitted to `mesh` (options.rbf is then unused).
absl::StatusOr<Skeleton> ExtractRbfSkeletonWithImplicit(const mesh::TriangleMesh& mesh,
                                                        const implicit::RbfImplicit& f,
                                                        const RbfSkeletonOptions& options,
                                                        const ProgressFn& progress = {},
                                                        RbfSkeletonStats* stats = nullptr);

// Internal to ExtractRbfSkeleton (here for its test).
namespace internal {

// The points of one contraction step binned into a dense array of cells, for the mean
// shift's radius queries. The cells are PointGrid's (floor(p / cell) per axis), but
// PointGrid looks every cell of a query's box up in a hash map, and the balls of a body's
// deep points span hundreds of cells of the median radius, most of them empty: the
// lookups were most of the contraction's time. The points of a query are visited in
// PointGrid's order (cells by x, then y, then z; within a cell by index), so the sums,
// and the skeleton, are the same to the last bit.
class DenseCellGrid {
 public:
  // False when the points' box would need more than `max_cells` cells (use PointGrid).
  bool Build(const std::vector<Eigen::Vector3d>& pts, double cell, size_t max_cells);

  // Calls fn(index) for every point within `radius` of q (PointGrid::ForEachWithin's order;
  // as there, a box of more cells than twice the points visits every point instead).
  template <typename Fn>
  void ForEachWithin(const Eigen::Vector3d& q, double radius, Fn fn) const {
    const double r2 = radius * radius;
    std::array<int64_t, 3> a = Cell(q - Eigen::Vector3d::Constant(radius));
    std::array<int64_t, 3> b = Cell(q + Eigen::Vector3d::Constant(radius));
    double box = 1;
    for (int k = 0; k < 3; ++k) {
      a[k] = std::max(a[k], lo_[k]);
      b[k] = std::min(b[k], hi_[k]);
      if (a[k] > b[k]) return;
      box *= static_cast<double>(b[k] - a[k] + 1);
    }
    const std::vector<Eigen::Vector3d>& pts = *points_;
    if (box > 2.0 * static_cast<double>(pts.size()) + 64) {
      // More cells than points: every point is measured, visited in the same order.
      std::vector<std::pair<int64_t, int>> hits;
      for (size_t i = 0; i < pts.size(); ++i)
        if ((pts[i] - q).squaredNorm() <= r2) hits.push_back({Index(Cell(pts[i])), static_cast<int>(i)});
      std::sort(hits.begin(), hits.end());
      for (const auto& h : hits) fn(h.second);
      return;
    }
    for (int64_t x = a[0]; x <= b[0]; ++x)
      for (int64_t y = a[1]; y <= b[1]; ++y) {
        const int64_t row = Index({x, y, a[2]});
        for (int64_t c = row; c <= row + (b[2] - a[2]); ++c)
          for (int e = start_[c]; e < start_[c + 1]; ++e) {
            const int i = index_[e];
            if ((pts[i] - q).squaredNorm() <= r2) fn(i);
          }
      }
  }

 private:
  std::array<int64_t, 3> Cell(const Eigen::Vector3d& p) const {
    return {static_cast<int64_t>(std::floor(p.x() / cell_)),
            static_cast<int64_t>(std::floor(p.y() / cell_)),
            static_cast<int64_t>(std::floor(p.z() / cell_))};
  }
  int64_t Index(const std::array<int64_t, 3>& c) const {
    return ((c[0] - lo_[0]) * dim_[1] + (c[1] - lo_[1])) * dim_[2] + (c[2] - lo_[2]);
  }

  const std::vector<Eigen::Vector3d>* points_ = nullptr;
  double cell_ = 1;
  std::array<int64_t, 3> lo_{0, 0, 0}, hi_{0, 0, 0}, dim_{1, 1, 1};
  std::vector<int> start_;  // CSR: the points of cell c are index_[start_[c] .. start_[c + 1])
  std::vector<int> index_;
};

}  // namespace internal

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_RBF_SKELETON_H_
