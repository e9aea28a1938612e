// File: point_grid.h
//
// A uniform hash grid over 3D points for nearest-neighbour and radius queries, used by the
// skeleton measures and the RBF skeleton's clustering. Internal to common/skeleton.
#ifndef LIGHTBONE_COMMON_SKELETON_POINT_GRID_H_
#define LIGHTBONE_COMMON_SKELETON_POINT_GRID_H_

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <vector>

#include <Eigen/Core>

namespace lightbone::skeleton {

class PointGrid {
 public:
  // `cell` > 0: the cell edge length. Points are referenced by index into `points`,
  // which must outlive the grid.
  PointGrid(const std::vector<Eigen::Vector3d>* points, double cell)
      : points_(points), cell_(cell) {
    for (size_t i = 0; i < points->size(); ++i) {
      cells_[Key(Cell((*points)[i]))].push_back(static_cast<int>(i));
    }
    if (!points->empty()) {
      lo_ = hi_ = Cell((*points)[0]);
      for (const Eigen::Vector3d& p : *points) {
        const std::array<int64_t, 3> c = Cell(p);
        for (int k = 0; k < 3; ++k) {
          lo_[k] = std::min(lo_[k], c[k]);
          hi_[k] = std::max(hi_[k], c[k]);
        }
      }
    }
  }

  // Index of the nearest point (-1 when empty); `dist` receives the distance.
  int Nearest(const Eigen::Vector3d& q, double* dist = nullptr) const {
    int best = -1;
    double best_d2 = std::numeric_limits<double>::infinity();
    if (points_->empty()) return -1;
    const std::array<int64_t, 3> c = Cell(q);
    int64_t max_ring = 0;
    for (int k = 0; k < 3; ++k) {
      max_ring = std::max({max_ring, std::abs(c[k] - lo_[k]), std::abs(c[k] - hi_[k])});
    }
    for (int64_t ring = 0; ring <= max_ring; ++ring) {
      // Every point in ring r is at least (r - 1) * cell away.
      if (best >= 0) {
        const double min_d = (ring - 1) * cell_;
        if (min_d > 0 && min_d * min_d > best_d2) break;
      }
      VisitShell(c, ring, [&](int i) {
        const double d2 = ((*points_)[i] - q).squaredNorm();
        if (d2 < best_d2) {
          best_d2 = d2;
          best = i;
        }
      });
    }
    if (dist != nullptr) *dist = std::sqrt(best_d2);
    return best;
  }

  // Calls fn(index) for every point within `radius` of q.
  template <typename Fn>
  void ForEachWithin(const Eigen::Vector3d& q, double radius, Fn fn) const {
    const double r2 = radius * radius;
    const std::array<int64_t, 3> a = Cell(q - Eigen::Vector3d::Constant(radius));
    const std::array<int64_t, 3> b = Cell(q + Eigen::Vector3d::Constant(radius));
    for (int64_t x = a[0]; x <= b[0]; ++x)
      for (int64_t y = a[1]; y <= b[1]; ++y)
        for (int64_t z = a[2]; z <= b[2]; ++z) {
          auto it = cells_.find(Key({x, y, z}));
          if (it == cells_.end()) continue;
          for (int i : it->second) {
            if (((*points_)[i] - q).squaredNorm() <= r2) fn(i);
          }
        }
  }

 private:
  std::array<int64_t, 3> Cell(const Eigen::Vector3d& p) const {
    return {static_cast<int64_t>(std::floor(p.x() / cell_)),
            static_cast<int64_t>(std::floor(p.y() / cell_)),
            static_cast<int64_t>(std::floor(p.z() / cell_))};
  }
  static uint64_t Key(const std::array<int64_t, 3>& c) {
    const uint64_t m = (1u << 21) - 1;
    return ((static_cast<uint64_t>(c[0]) & m) << 42) | ((static_cast<uint64_t>(c[1]) & m) << 21) |
           (static_cast<uint64_t>(c[2]) & m);
  }
  template <typename Fn>
  void VisitShell(const std::array<int64_t, 3>& c, int64_t r, Fn fn) const {
    for (int64_t x = c[0] - r; x <= c[0] + r; ++x)
      for (int64_t y = c[1] - r; y <= c[1] + r; ++y)
        for (int64_t z = c[2] - r; z <= c[2] + r; ++z) {
          if (std::max({std::abs(x - c[0]), std::abs(y - c[1]), std::abs(z - c[2])}) != r) {
            if (r > 0 && z == c[2] - r + 1 && std::abs(x - c[0]) != r && std::abs(y - c[1]) != r) {
              z = c[2] + r - 1;  // skip the interior of the cube
            }
            continue;
          }
          auto it = cells_.find(Key({x, y, z}));
          if (it == cells_.end()) continue;
          for (int i : it->second) fn(i);
        }
  }

  const std::vector<Eigen::Vector3d>* points_;
  double cell_;
  std::unordered_map<uint64_t, std::vector<int>> cells_;
  std::array<int64_t, 3> lo_{0, 0, 0}, hi_{0, 0, 0};
};

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_POINT_GRID_H_
