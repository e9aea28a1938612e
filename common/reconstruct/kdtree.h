// File: kdtree.h
//
// A compact static 3-D k-d tree over float points (internal to common/reconstruct): built
// once in O(n log n) by median splits on the widest axis, leaves of up to 8 points, nodes
// and the permuted points stored contiguously; nearest, k-nearest and radius queries.
#ifndef LIGHTBONE_COMMON_RECONSTRUCT_KDTREE_H_
#define LIGHTBONE_COMMON_RECONSTRUCT_KDTREE_H_

#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

namespace lightbone::reconstruct {

class KdTree {
 public:
  KdTree() = default;
  explicit KdTree(const std::vector<Eigen::Vector3f>& points) { Build(points); }
  void Build(const std::vector<Eigen::Vector3f>& points);

  size_t size() const { return index_.size(); }

  // Index of the nearest point within sqrt(max_dist2) (-1 if none); *dist2 its squared
  // distance.
  int Nearest(const Eigen::Vector3f& q, float max_dist2, float* dist2) const;

  // Up to k nearest (index, squared distance) pairs, nearest first, within sqrt(max_dist2).
  void KNearest(const Eigen::Vector3f& q, int k, float max_dist2,
                std::vector<std::pair<float, int>>* out) const;

  // Every point within `radius` (unordered), as indices.
  void Radius(const Eigen::Vector3f& q, float radius, std::vector<int>* out) const;

 private:
  struct Node {
    float split = 0;
    int8_t axis = -1;  // -1 = leaf
    uint32_t begin = 0, end = 0;  // leaf: range into pts_/index_
    uint32_t left = 0, right = 0;
  };
  uint32_t BuildNode(uint32_t begin, uint32_t end);
  std::vector<Node> nodes_;
  std::vector<Eigen::Vector3f> pts_;  // permuted copy
  std::vector<int> index_;            // original index of pts_[i]
};

}  // namespace lightbone::reconstruct

#endif  // LIGHTBONE_COMMON_RECONSTRUCT_KDTREE_H_
