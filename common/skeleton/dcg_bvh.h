// File: dcg_bvh.h
//
// A bounding-volume hierarchy of a triangle soup for the DCG skeleton's hot queries:
// first ray hits (the repulsive force field casts 24 rays per evaluation, tens of
// thousands of evaluations per skeleton) and closest points. Plain doubles, built once
// (binned surface-area heuristic), depth-first near-child-first traversal with pruning
// by the best hit so far. CGAL's AABB tree answers the same queries with filtered exact
// predicates and a heap-ordered traversal, 5-10x slower per ray; the only differences
// are rounding (a hit on a shared edge is found on either triangle: the barycentric
// test is widened by 1e-9 so that no ray slips between two triangles). Internal to the
// DCG skeleton.
#ifndef LIGHTBONE_COMMON_SKELETON_DCG_BVH_H_
#define LIGHTBONE_COMMON_SKELETON_DCG_BVH_H_

#include <cstdint>
#include <vector>

#include <Eigen/Core>

namespace lightbone::skeleton::dcg_internal {

// The rays of the parity (and signed-count) inside tests, tried in turn until one gives a
// trustworthy count: unit directions off the axes and diagonals (axis-aligned meshes have
// edges along them).
inline const Eigen::Vector3d* ParityRayDirections() {
  static const Eigen::Vector3d kDirs[3] = {Eigen::Vector3d(0.2672612, 0.5345225, 0.8017837),
                                           Eigen::Vector3d(-0.7071068, 0.1414214, 0.6928203),
                                           Eigen::Vector3d(0.3015113, -0.9045340, 0.3015113)};
  return kDirs;
}
constexpr int kParityRays = 3;

class TriangleBvh {
 public:
  // Triangle i is (a[i], b[i], c[i]); `id[i]` is what Closest reports for it.
  TriangleBvh(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
              const std::vector<Eigen::Vector3d>& c, const std::vector<uint32_t>& id);

  // Distance along the ray from p in direction d (need not be unit) to the first
  // triangle it meets (t >= 0), +inf if none.
  double FirstHit(const Eigen::Vector3d& p, const Eigen::Vector3d& d) const;

  // Distance from p to the nearest triangle; its closest point and id when not null.
  double Closest(const Eigen::Vector3d& p, Eigen::Vector3d* closest, uint32_t* id) const;

  // Counts the triangles the ray p + t d, t > 0, crosses, for a parity inside test;
  // `winding` (if not null) receives the signed count, +1 for a triangle the ray leaves
  // along its normal (b - a) x (c - a): the winding number at p of a closed 2-cycle.
  // False when the count cannot be trusted: the ray passes within rounding of a
  // triangle's edge or grazes its plane, or p lies on a triangle (then *count is unset).
  bool Crossings(const Eigen::Vector3d& p, const Eigen::Vector3d& d, int* count,
                 int* winding = nullptr) const;

  size_t size() const { return tri_a_.size(); }

 private:
  struct Node {
    double lo[3], hi[3];
    int32_t first;  // leaf: first triangle; inner: right child (left child = this + 1)
    int32_t count;  // leaf: triangle count (> 0); inner: 0
  };
  // A node of the 4-wide tree the queries traverse: the boxes of up to four children
  // in floats (rounded outwards and padded, so a float test never misses what a
  // double one would hit), tested at once with SSE.
  struct Node4 {
    alignas(16) float box[6][4];  // rows lo x, y, z, hi x, y, z; columns = children
    int32_t child[4];             // inner: Node4 index; leaf: first triangle
    int32_t count[4];             // leaf: triangle count; inner: 0; empty slot: -1
  };
  int Build(int begin, int end, int depth, std::vector<int>* order,
            const std::vector<Eigen::Vector3d>& centroid,
            const std::vector<Eigen::Vector3d>& lo, const std::vector<Eigen::Vector3d>& hi);
  // Turns the binary subtree at nodes_[b] into Node4s (the largest children opened
  // first); returns the index of its Node4.
  int Collapse(int b, double pad);

  std::vector<Node> nodes_;  // binary tree, during the build only
  std::vector<Node4> nodes4_;
  // Triangles in leaf order: vertex a, edges b - a and c - a.
  std::vector<Eigen::Vector3d> tri_a_, tri_e1_, tri_e2_;
  std::vector<uint32_t> tri_id_;
  double scale_ = 0;  // largest coordinate magnitude or extent
};

// The discs spanned by the boundary loops of an open mesh (dcg.h: each loop's centroid,
// the outward normal of the fan that would close it, the distance to its farthest
// vertex), for the DCG's "distance to the nearest cut" of every pole and end-point step.
// A disc matters to y when y lies in its half-infinite cylinder: lateral distance
// |r - h n| <= radius and height h = (y - centre).n <= radius; then it gives -1 when
// h >= 0 (y past the disc) and -h otherwise.
struct CutDisc {
  Eigen::Vector3d centre, normal;  // normal of unit length
  double radius = 0;
};

class DiscTree {
 public:
  explicit DiscTree(std::vector<CutDisc> discs);

  // -1 when y lies past a disc it is within a radius of, else the smallest -h over the
  // discs whose cylinder holds y (+inf if none): the linear scan over every disc.
  double LinearDistance(const Eigen::Vector3d& y) const;
  // The same value as LinearDistance(y) whenever that is <= limit; otherwise some value
  // > limit. Only discs whose centre is within sqrt(r^2 + max(r, limit)^2) of y can give
  // a value <= limit, so a sphere tree over the centres prunes the rest: O(log discs)
  // per query for small limits, instead of O(discs).
  double DistanceBelow(const Eigen::Vector3d& y, double limit) const;

  bool empty() const { return discs_.empty(); }
  size_t size() const { return discs_.size(); }

 private:
  struct Node {
    Eigen::Vector3d centre;  // of the disc centres' box
    double spread = 0;       // max distance of a disc centre from `centre`
    double max_radius = 0;
    int32_t first = 0;       // leaf: first disc; inner: right child (left = index + 1)
    int32_t count = 0;       // leaf: disc count; inner: 0
  };
  int Build(int begin, int end);

  std::vector<CutDisc> discs_;  // in leaf order
  std::vector<Node> nodes_;
};

}  // namespace lightbone::skeleton::dcg_internal

#endif  // LIGHTBONE_COMMON_SKELETON_DCG_BVH_H_
