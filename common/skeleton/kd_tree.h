// File: kd_tree.h
//
// A static 3D kd-tree (median splits on the widest axis, implicit layout) for nearest-
// neighbour queries of the skeleton measures: any point distribution, O(log n) per query.
// Internal to common/skeleton.
#ifndef LIGHTBONE_COMMON_SKELETON_KD_TREE_H_
#define LIGHTBONE_COMMON_SKELETON_KD_TREE_H_

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include <Eigen/Core>

namespace lightbone::skeleton {

class KdTree {
 public:
  // `points` must outlive the tree.
  explicit KdTree(const std::vector<Eigen::Vector3d>* points)
      : pts_(points), idx_(points->size()), axis_(points->size(), 0) {
    std::iota(idx_.begin(), idx_.end(), 0);
    Build(0, static_cast<int>(idx_.size()));
  }

  // Index of the nearest point, -1 when empty; `dist` gets the distance.
  int Nearest(const Eigen::Vector3d& q, double* dist = nullptr) const {
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    Search(0, static_cast<int>(idx_.size()), q, &best, &best_d2);
    if (dist != nullptr) *dist = std::sqrt(best_d2);
    return best;
  }

 private:
  static constexpr int kLeaf = 8;

  void Build(int lo, int hi) {
    if (hi - lo <= kLeaf) return;
    Eigen::Vector3d mn = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
    Eigen::Vector3d mx = -mn;
    for (int i = lo; i < hi; ++i) {
      mn = mn.cwiseMin((*pts_)[idx_[i]]);
      mx = mx.cwiseMax((*pts_)[idx_[i]]);
    }
    int axis = 0;
    (mx - mn).maxCoeff(&axis);
    const int mid = (lo + hi) / 2;
    std::nth_element(idx_.begin() + lo, idx_.begin() + mid, idx_.begin() + hi,
                     [&](int a, int b) { return (*pts_)[a][axis] < (*pts_)[b][axis]; });
    axis_[mid] = axis;
    Build(lo, mid);
    Build(mid + 1, hi);
  }

  void Search(int lo, int hi, const Eigen::Vector3d& q, int* best, double* best_d2) const {
    if (hi - lo <= kLeaf) {
      for (int i = lo; i < hi; ++i) {
        const double d2 = ((*pts_)[idx_[i]] - q).squaredNorm();
        if (d2 < *best_d2) {
          *best_d2 = d2;
          *best = idx_[i];
        }
      }
      return;
    }
    const int mid = (lo + hi) / 2;
    const Eigen::Vector3d& p = (*pts_)[idx_[mid]];
    const double d2 = (p - q).squaredNorm();
    if (d2 < *best_d2) {
      *best_d2 = d2;
      *best = idx_[mid];
    }
    const double diff = q[axis_[mid]] - p[axis_[mid]];
    if (diff < 0) {
      Search(lo, mid, q, best, best_d2);
      if (diff * diff < *best_d2) Search(mid + 1, hi, q, best, best_d2);
    } else {
      Search(mid + 1, hi, q, best, best_d2);
      if (diff * diff < *best_d2) Search(lo, mid, q, best, best_d2);
    }
  }

  const std::vector<Eigen::Vector3d>* pts_;
  std::vector<int> idx_;
  std::vector<int> axis_;
};

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_KD_TREE_H_
