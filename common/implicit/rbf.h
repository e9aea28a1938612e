// File: rbf.h
//
// RBF implicit surfaces of a triangle mesh (Turk & O'Brien's surface + normal constraints,
// as in Ma, Wu & Ouhyoung, "Skeleton Extraction of 3D Objects with Radial Basis Functions",
// sec. 4.1, and the report's sec. 3.2):
//
//   f(x) = sum_j d_j w(|x - c_j|) + p0 + p1 x + p2 y + p3 z
//
// with one surface constraint h = 0 at every vertex v and one normal constraint h = 1 at
// v - k n (n the outward area-weighted vertex normal, k = 0.01 in the 2x2x2 frame).
//
// SIGN CONVENTION: f = 0 on the surface and f grows towards the INSIDE of the object
// (f > 0 inside near the surface, f < 0 outside); the RBF skeleton ascends f.
//
// Coordinates: every public function takes and returns WORLD coordinates (the mesh's own).
// Internally the mesh is mapped into the "frame" (the 2x2x2 cube of the paper): the
// bounding-box centre goes to the origin and the largest half-extent to 1; the control
// radius c, the offset k and the solver's sizes are in frame units. Gradient() is the
// gradient with respect to world coordinates (frame gradient * frame.scale).
//
// Solvers:
//  - kDense: the paper's method; one symmetric (2N + 4) system, Eigen LU. O(N^3): fine to a
//    few thousand constraints (refused above max_dense_constraints).
//  - kPartitionOfUnity: scales to millions of constraints (after Ohtake et al. 2003,
//    multi-level partition of unity implicits). (1) The dense fit above on a
//    voxel-decimated subset of pu_coarse_vertices vertices gives f0 everywhere (interior
//    and far field). (1b) On a closed mesh (every edge in two or more faces; the winding
//    number tells no side for an open one) f0's sign away from the data is checked: on a
//    pu_far_probes^3 lattice over the frame box [-1.2, 1.2]^3, the probes at least
//    pu_far_distance from every vertex take their side from the winding number of the
//    oriented vertices (those between 0.2 and 0.8 are skipped); where f0 has the wrong
//    sign or is within pu_far_margin of zero, a constraint of +-pu_far_value is added there
//    and the coarse level refitted (at most 4 rounds; a fit that passes is kept as it was,
//    and so is one the rounds do not settle). Without it the degree-one polynomial could
//    rise through zero towards the frame box (zero-level sheets 64 % and 35 % of the
//    diagonal off man and turbine). (2) Residual levels, coarse to fine, on voxel-decimated
//    vertex subsets
//    growing by at most pu_level_ratio per level, the last one all vertices (so one level
//    up to 8x pu_coarse_vertices vertices, three for 104k): each level fits the residual
//    h - f of everything below it. A level is an octree over the frame split until no cell
//    holds more than pu_max_points constraints; every leaf fits, in its support ball
//    (centred at its constraints' centroid, pu_overlap x their spread, grown until it holds
//    pu_min_points constraints; a cell of two or more constraints whose ball would hold
//    more than 4 x max(pu_max_points, pu_min_points) is split further, down to
//    pu_max_depth), a small dense RBF of the same
//    basis to the residuals. A level's fits are blended with compactly supported Wendland
//    weights w = (1 - r/R)^4 (4 r/R + 1), normalized by their sum S (an exact partition of
//    unity where S >= 0.02; below, a smooth floor fades the correction to 0 where the balls
//    end). The balls of a level reach a few of its vertex spacings off the surface, which
//    covers the zero-set error of the level below it. f = f0 + the levels' blends: C2,
//    defined everywhere.
//  - kAuto: dense when the constraint count is <= dense_threshold, else partition of unity.
//
// Thread safety: a fitted RbfImplicit is immutable; all const methods may be called from
// any number of threads. Copies share the fitted data (cheap).
#ifndef LIGHTBONE_COMMON_IMPLICIT_RBF_H_
#define LIGHTBONE_COMMON_IMPLICIT_RBF_H_

#include <cstddef>
#include <memory>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"

namespace lightbone::implicit {

// The three bases of the report (sec. 3.2, item 5); r in frame units, c = control radius.
enum class RbfBasis {
  kThinPlate,            // w(r) = r^2 log r (c unused)
  kGaussian,             // w(r) = exp(-(r/c)^2)
  kInverseMultiquadric,  // w(r) = (r^2 + c^2)^(-1/2)   (the paper's choice)
};

enum class RbfSolver { kAuto, kDense, kPartitionOfUnity };

struct RbfOptions {
  RbfBasis basis = RbfBasis::kInverseMultiquadric;
  // Control radius c in frame units; 0 = auto: 0.1 for the dense solver (the paper's
  // value for most models, Table 1), and for partition of unity the same 0.1 capped at
  // half the leaf's support radius.
  double control_radius = 0;
  // Dinh et al. regularization: lambda added to the diagonal of W for the surface
  // constraints (lambda) and the normal constraints (lambda_normal; < 0 = same as lambda).
  // 0 interpolates exactly (the system is then near-singular for dense meshes).
  double lambda = 1e-4;
  double lambda_normal = -1;
  // k: the normal constraint sits at v - k n, in frame units (paper: 0.01 in 2x2x2).
  double normal_offset = 0.01;

  RbfSolver solver = RbfSolver::kAuto;
  size_t dense_threshold = 4000;         // kAuto: dense at or below this many constraints
  size_t max_dense_constraints = 12000;  // kDense refuses more (ResourceExhausted)
  // If > 0 and the mesh has more (deduplicated, referenced) vertices, a uniform subset of
  // this many vertices (voxel-grid decimation, deterministic) becomes the centres.
  size_t max_vertices = 0;

  // Partition-of-unity solver parameters (see the header comment).
  size_t pu_coarse_vertices = 1000;  // vertices of the coarse global (dense) level
  int pu_max_points = 16;    // split an octree cell holding more constraints than this
  int pu_min_points = 30;    // grow a leaf's support ball until it holds this many
  double pu_overlap = 1.5;   // support radius / cell circumradius
  int pu_max_depth = 12;
  // Residual levels between the coarse fit and the full vertex set: their vertex subsets
  // grow by at most this factor per level (1,000 -> 104,000 vertices: three levels).
  double pu_level_ratio = 8;
  // Far-field sign check of the coarse level: a pu_far_probes^3 lattice over the frame;
  // probes at least pu_far_distance (frame units) from every vertex whose winding number
  // says outside (inside) must have f0 <= -pu_far_margin (>= pu_far_margin); where not,
  // a constraint h = -pu_far_value (+pu_far_value) is added and the coarse level refitted.
  // 0 probes = off.
  int pu_far_probes = 16;
  double pu_far_distance = 0.15;
  double pu_far_margin = 0.05;
  double pu_far_value = 1.0;

  // Threads for fitting and batched evaluation; 0 = std::thread::hardware_concurrency().
  int threads = 0;

  // Dense Cholesky solves (the dense fit, the partition of unity's coarse level) on AVX2 +
  // FMA CPUs: factor in float and refine against the double matrix to double accuracy
  // (cholesky_avx2.h; 2-3x as fast at 2,000 constraints; with the IMQ basis the double
  // matrix is recomputed column by column in each refinement step instead of stored),
  // falling back to the double factorization where float does not converge. false =
  // always in double.
  bool mixed_precision = true;
};

// Frame: frame = (world - centre) * scale; world = frame / scale + centre.
struct RbfFrame {
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  double scale = 1;
  Eigen::Vector3d ToFrame(const Eigen::Vector3d& world) const { return (world - centre) * scale; }
  Eigen::Vector3d ToWorld(const Eigen::Vector3d& frame) const { return frame / scale + centre; }
};

// A dense fit whose RMS |f| over its surface constraints exceeds this is numerically broken
// (healthy fits stay below ~0.01): kDense then fails with FAILED_PRECONDITION and kAuto
// falls back to the partition of unity.
inline constexpr double kDenseFitMaxRms = 0.05;

struct RbfFitStats {
  RbfSolver solver = RbfSolver::kDense;  // the solver actually used (never kAuto)
  size_t vertices_used = 0;              // centres (deduplicated, possibly subsampled)
  size_t normal_constraints = 0;         // vertices with a usable normal
  size_t constraints = 0;                // total = vertices_used + normal_constraints
  size_t blocks = 0;                     // partition of unity: leaves with a local fit
  size_t levels = 0;                     // partition of unity: residual levels
  size_t coarse_constraints = 0;         // partition of unity: constraints of the coarse level
  size_t far_constraints = 0;            // partition of unity: far-field sign constraints added
  double mean_block_size = 0;            // partition of unity: mean constraints per leaf
  size_t max_block_size = 0;             // partition of unity: most constraints in a leaf
  double control_radius = 0;             // c actually used (frame units; dense / PU max)
  double max_abs_surface_value = 0;      // max |f| over the surface constraints
  double rms_surface_value = 0;          // RMS of f over the surface constraints
  double mean_normal_value = 0;          // mean f at the normal constraints (target 1)
  // The last dense Cholesky solve: in mixed precision (float factor + refinement steps
  // against the double matrix), or in double (mixed_precision off, no AVX2, or float
  // failed); refinement_steps = 0 then.
  bool mixed_precision_solve = false;
  int refinement_steps = 0;
  double fit_seconds = 0;                // wall time of FitRbf
  double fit_cpu_seconds = 0;            // process CPU time of FitRbf
};

const char* RbfBasisName(RbfBasis basis);    // "tps" | "gaussian" | "imq"
const char* RbfSolverName(RbfSolver solver);  // "auto" | "dense" | "pu"

class RbfImplicit {
 public:
  RbfImplicit();  // empty: f = 0 everywhere (use FitRbf)

  // f at a world point.
  double Value(const Eigen::Vector3d& p) const;
  // Gradient of f with respect to world coordinates.
  Eigen::Vector3d Gradient(const Eigen::Vector3d& p) const;
  // Both at once (cheaper than two calls); `gradient` may be null.
  double ValueAndGradient(const Eigen::Vector3d& p, Eigen::Vector3d* gradient) const;

  // Batched evaluation, split over `threads` threads (0 = options().threads, which 0 means
  // hardware concurrency). `values` and/or `gradients` may be null; they are resized.
  void Evaluate(const std::vector<Eigen::Vector3d>& points, std::vector<double>* values,
                std::vector<Eigen::Vector3d>* gradients, int threads = 0) const;

  const RbfFrame& frame() const;
  const RbfFitStats& stats() const;
  const RbfOptions& options() const;

  struct Impl;

 private:
  friend absl::StatusOr<RbfImplicit> FitRbf(const mesh::TriangleMesh&, const RbfOptions&,
                                            const ProgressFn&);
  // One fit with the solver `options` names (FitRbf checks a dense one and falls back).
  static absl::StatusOr<RbfImplicit> FitOnce(const mesh::TriangleMesh& mesh,
                                             const RbfOptions& options, const ProgressFn& progress);
  std::shared_ptr<const Impl> impl_;
};

// Fits f to `mesh` (its referenced vertices; coincident vertices merged). Vertices whose
// normal is zero (isolated or fully degenerate faces) get no normal constraint. Normals
// are flipped when the mesh's signed volume is negative, so f grows inwards for closed
// meshes of either winding.
// InvalidArgument: invalid mesh (mesh::Validate), no extent, a non-finite or out-of-range
// option, fewer than 4 usable vertices. ResourceExhausted: kDense above
// max_dense_constraints. Cancelled: `progress` returned false. Internal: singular system.
absl::StatusOr<RbfImplicit> FitRbf(const mesh::TriangleMesh& mesh, const RbfOptions& options,
                                   const ProgressFn& progress = {});

// Parses "tps" | "thinplate" | "gaussian" | "imq" | "inverse_multiquadric" (InvalidArgument
// otherwise) and "auto" | "dense" | "pu" | "scalable" | "partition_of_unity".
absl::StatusOr<RbfBasis> ParseRbfBasis(const std::string& name);
absl::StatusOr<RbfSolver> ParseRbfSolver(const std::string& name);

namespace internal {

// The IMQ sum sum_j d_j (|x - c_j|^2 + c2)^-1/2 over n centres (frame units) and its
// gradient (when `grad`), by one of the evaluation paths: 0 scalar, 1 AVX2 + FMA (sqrt and
// division), 2 AVX-512 (8-wide vrsqrt14pd + two Newton steps). A path the CPU lacks runs
// the best one it has; the fits pick the best one. For the tests of the paths' agreement.
double SumImqPath(int path, double c2, const double* cx, const double* cy, const double* cz,
                  const double* d, size_t n, const Eigen::Vector3d& x, Eigen::Vector3d* grad);
// The best path this CPU runs (as above).
int BestImqPath();

}  // namespace internal

}  // namespace lightbone::implicit

#endif  // LIGHTBONE_COMMON_IMPLICIT_RBF_H_
