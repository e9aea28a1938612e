// File: dcg.h
//
// The Domain Connected Graph (DCG) skeleton of Wu, Ma, Liang, Chen and Ouhyoung ("Domain
// Connected Graph: the Essential Skeleton of a 3D Shape"), as Lightbone implements it.
//
// Stages (paper section in brackets; each reports progress under the stage name):
//  1. "voronoi" (4.1): the surface is sampled (every vertex plus area-uniform face samples
//     up to `surface_samples`), a 3D Delaunay triangulation of the samples is built and
//     the inner pole of every sample (the farthest Voronoi vertex of its cell on the inner
//     side) becomes a domain-ball candidate if it lies inside the mesh. Its radius is the
//     true distance to the mesh (AABB tree), so coarse sampling cannot inflate a ball.
//  2. "essential_balls" (4.2): candidates whose maximal separation angle (angle at the
//     centre between the Delaunay cell's sample points) is below
//     `min_separation_angle_deg` are noise of the surface and dropped; the rest are sorted
//     by the priority (radius, domain distance, separation angle), lexicographically, and
//     inserted greedily while they stay disjoint from every inserted ball (centres at
//     least `ball_spacing` x (r_i + r_j) apart). Domain distance = the geodesic scale
//     function of the ball's touching sample (Definition 1).
//  3. "prongs" (4.3): geodesic scale function G(v) = sum of geodesic distances to
//     `geodesic_sources` farthest-point sources (Dijkstra on the edge graph; the paper's
//     sum over all vertices is the limit), watershed prong detection with
//     `smoothness_ratio` (common/meshopt/prongs.h). The essential ball nearest to each
//     prong tip is an end point; its position is moved towards the tip along the limb
//     while it stays at least `end_radius_fraction` of its radius away from the surface.
//     On an open mesh, so is the ball holding a boundary loop about as wide as the limb
//     there (a limb cut open: the loop's mean distance from its centroid is at least
//     half the radius of the largest ball holding a face along it).
//  4. "connection_points" (5): every other essential ball centre descends the level
//     iso-surface function |F| of the repulsive force field F(p) = -sum_u u / r_u(p)^n
//     (n = 1, r_u the ray distance to the surface along `force_rays` unit directions),
//     p <- p + step F(p), stopping at the first increase of |F| or after
//     `force_iterations` steps; it never leaves its own ball. Points closer than
//     `merge_fraction` x the smaller radius are merged. After stage 6, every point left
//     with two links is centred: it climbs the distance to the surface in the plane
//     normal to the line between its neighbours (steps of at most half its distance, so it
//     stays inside; `centring_iterations` steps), off the surface where a small ball
//     filling a gap between large ones, or a prong's ball moved tipwards, had left it.
//  5. "joints" (6): every face gets a domain point (domain surfaces, Definitions 3-4) by
//     competitive region growing over face adjacency from each point's primitive visible
//     face (the face nearest its centre), a face going to the region whose point is
//     nearest to it (distance to the ball's sphere); points whose domain surfaces share an
//     edge are connected (Definition 5). A point with more than two links is a joint.
//  6. "cycles" (6, Fig. 10): each link's cost is the mean |F| along it. A minimum spanning
//     forest by cost is kept; of the other links, those whose cycle is not contractible
//     inside the shape (the fan from the cycle's centroid leaves the mesh: a genus cycle)
//     are added back in order of cost, at most `genus` of them (genus from Euler's
//     formula). Every other cycle is pruned.
//  7. "refinement" (7): each link starts as the polyline through the centroid of the
//     boundary between its two domain surfaces (the paper's cutting-plane skeletal point)
//     when that centroid lies well inside, else as the straight segment, sampled at
//     2 x polyline_spacing (finer on thin links); a snake moves its interior points on
//     planes perpendicular to the link, with internal (w1, tension) and external (w2,
//     the force field, `snake_rays` rays) energy. Each interior point then climbs the
//     distance in its normal plane like a connection point, but at most its own distance
//     away (within its empty ball, so it cannot leave its limb), and one pass of the
//     snake's tension evens the moves out. Finally the polyline is resampled at
//     polyline_spacing / 4 and made provably inside: every point is moved inside if
//     needed (inwards along the closest face normal, else towards an end node) and
//     segments are bisected until each lies in the union of its end points' empty balls
//     (|p_i p_i+1| <= d_i + d_i+1, d = distance to the surface, and on an open mesh to
//     the holes' discs too: a planar hole's winding number is 1/2 on its disc). A segment that cannot be
//     covered within 10 bisections makes the link fall back to the snake's polyline
//     before centring, then to its unrefined start, then to the straight segment; what
//     still fails is counted in
//     DcgStats::uncovered_segments (not 0 everywhere: femur.off and bones.off have thin
//     links, a few samples of which lie outside, with or without centring).
//  Leaves that are not end points are pruned after stage 6 (their domain surfaces join
//  the neighbour's), so the end points are exactly the prong (and open-loop) end points.
//
// Input: a closed triangle mesh is expected; an inside-out one (every face wound inwards,
// negative mesh::SignedVolume) is turned around first. An open one (holes, like CGAL's pig.off
// with its open soles) is accepted: the inside test is then CGAL's ray parity, right away
// from the holes; near them, each boundary loop spans a disc (its centroid, the normal of
// the fan that would close it, its farthest vertex) that bounds the solid: a domain
// ball's centre past a disc is dropped, and an end point stays end_radius_fraction x its
// radius away from it (the discs near a point are found through a sphere tree over them,
// dcg_bvh.h DiscTree: O(log loops) per pole, not O(loops)). The genus counts boundary
// loops ((2C - chi - b) / 2, pinched vertices split: common/mesh/topology.h). A surface without
// interior (a single sheet) fails with InvalidArgument (no Voronoi pole inside). Several
// components are allowed (each gets its own skeleton component).
// Speed: O(N log N) for the Delaunay triangulation of the samples, K Dijkstras (K =
// geodesic_sources), and force_rays rays per descent step / link cost sample and
// snake_rays per snake sample. Rays, distances and inside tests run on a 4-wide BVH of
// the triangles (dcg_bvh.h; on an open mesh |winding number| >= 1/2 from a ray through
// the mesh closed by fans over its holes, winding_number.h; CGAL's Side_of_triangle_mesh
// only for points of a closed mesh within rounding of an edge). The Delaunay cells live in huge pages, and the
// essential balls are chosen lazily (a pole inside a larger ball needs no distance).
// Measured (one core, lightly loaded machine): 0.05 s CPU for eight.off (CGAL's Delaunay
// of the 6,000 samples is ~0.03 s of it), 0.27 s for camel.off (9,770 vertices), 0.7 s
// for armadillo (26,002); see the DCG figures in BENCHMARKS.md.
#ifndef LIGHTBONE_COMMON_SKELETON_DCG_H_
#define LIGHTBONE_COMMON_SKELETON_DCG_H_

#include <string>
#include <utility>
#include <vector>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"
#include "common/skeleton/skeleton.h"

namespace lightbone::skeleton {

struct DcgOptions {
  // Prong detection (watershed on the geodesic scale function), in (0, 1].
  double smoothness_ratio = 0.85;
  // Prongs whose normalized scale-function peak is below this are ignored, in [0, 1].
  double prong_min_peak = 0.2;
  // Delaunay input: every vertex plus area-uniform face samples up to this total,
  // in [100, 2'000'000]. More samples: poles closer to the medial axis, slower.
  int surface_samples = 6000;
  // Farthest-point sources for the geodesic scale function, in [1, 4096].
  int geodesic_sources = 48;
  // Candidates whose maximal separation angle is below this are dropped, in [0, 180).
  double min_separation_angle_deg = 100;
  // Essential balls keep their centres at least ball_spacing x (r_i + r_j) apart, > 0.
  double ball_spacing = 1.0;
  // Repulsive force field: ray directions (in [6, 1000]), exponent n (> 0), descent.
  int force_rays = 24;
  double force_exponent = 1.0;
  int force_iterations = 8;
  // Connection points closer than merge_fraction x (smaller radius) are merged, >= 0.
  double merge_fraction = 0.5;
  // End points stay at least this fraction of their ball radius from the surface.
  double end_radius_fraction = 0.5;
  // Keep up to genus cycles whose loop is not contractible inside the shape.
  bool keep_genus_cycles = true;
  // Snake refinement: iterations (0 = none), rays of its force evaluations ([6, 1000]),
  // w1 internal (tension), w2 external (force). The snake runs on samples
  // 2 x polyline_spacing apart; the output polylines are resampled at 0.25 x spacing.
  int snake_iterations = 10;
  int snake_rays = 24;
  double snake_w1 = 0.5;
  double snake_w2 = 0.5;
  // Centring (0 = none, in [0, 1000]): steps of the distance climb that moves every
  // connection point and, after the snake, every polyline point to the most central point
  // of its cross-section (see "refinement" above).
  int centring_iterations = 8;
  // Polyline sample spacing, x bounding-box diagonal, in (0, 1].
  double polyline_spacing = 0.01;
  // Deterministic sampling seed.
  uint64_t seed = 1;
};

// Per-run figures (for benchmarks and the CLI).
struct DcgStats {
  std::vector<std::pair<std::string, double>> stage_ms;      // wall ms per stage
  std::vector<std::pair<std::string, double>> stage_cpu_ms;  // thread CPU ms per stage
  int boundary_edges = 0;      // > 0: open mesh (inside = |winding number| >= 1/2, see above)
  int surface_samples = 0;
  int candidates = 0;          // inside poles tested (not swallowed by a larger ball)
  int essential_balls = 0;
  int prongs = 0;
  int open_ends = 0;           // boundary loops across a limb taken as end points
  int end_points = 0;
  int connection_points = 0;   // after merging
  int links_before_pruning = 0;
  int links = 0;
  int genus = 0;
  int cycles = 0;
  int moved_inside = 0;        // polyline samples moved back inside in the final check
  int nodes_moved_inside = 0;  // nodes left outside, moved back to their ball's centre
  int uncovered_segments = 0;  // output segments not proven inside (0 expected)
};

// InvalidArgument: invalid mesh (mesh::Validate), degenerate (no extent / no interior)
// or options out of range.
// CancelledError when `progress` returns false.
absl::StatusOr<Skeleton> ExtractDcgSkeleton(const mesh::TriangleMesh& mesh,
                                            const DcgOptions& options = {},
                                            const ProgressFn& progress = {},
                                            DcgStats* stats = nullptr);

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_DCG_H_
