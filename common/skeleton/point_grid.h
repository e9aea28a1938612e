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
#include <utility>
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
    // The cells of rings 0..r number (2r + 1)^3: past twice the points (a query far
    // from every point in cells), every point is measured instead.
    const double budget = 2.0 * static_cast<double>(points_->size()) + 64;
    for (int64_t ring = 0; ring <= max_ring; ++ring) {
      // Every point in ring r is at least (r - 1) * cell away.
      if (best >= 0) {
        const double min_d = (ring - 1) * cell_;
        if (min_d > 0 && min_d * min_d > best_d2) break;
      }
      const double side = 2.0 * static_cast<double>(ring) + 1;
      if (side * side * side > budget) {
        for (size_t i = 0; i < points_->size(); ++i) {
          const double d2 = ((*points_)[i] - q).squaredNorm();
          if (d2 < best_d2) {
            best_d2 = d2;
            best = static_cast<int>(i);
          }
        }
        break;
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

  // Calls fn(index) for every point within `radius` of q, cells by x, then y, then z,
  // within a cell by index. A query box of more cells than twice the points (a radius
  // far above the cell, or a huge one) visits every point instead, in the same order, so
  // a query costs O(min(box cells, points)) lookups and never more.
  template <typename Fn>
  void ForEachWithin(const Eigen::Vector3d& q, double radius, Fn fn) const {
    if (points_->empty()) return;
    const double r2 = radius * radius;
    std::array<int64_t, 3> a = Cell(q - Eigen::Vector3d::Constant(radius));
    std::array<int64_t, 3> b = Cell(q + Eigen::Vector3d::Constant(radius));
    double box = 1;
    for (int k = 0; k < 3; ++k) {
      a[k] = std::max(a[k], lo_[k]);  // no point lies outside [lo_, hi_]
      b[k] = std::min(b[k], hi_[k]);
      if (a[k] > b[k]) return;
      box *= static_cast<double>(b[k] - a[k] + 1);
    }
    if (box > 2.0 * static_cast<double>(points_->size()) + 64) {
      std::vector<std::pair<std::array<int64_t, 4>, int>> hits;
      for (size_t i = 0; i < points_->size(); ++i) {
        if (((*points_)[i] - q).squaredNorm() > r2) continue;
        const std::array<int64_t, 3> c = Cell((*points_)[i]);
        hits.push_back({{c[0], c[1], c[2], static_cast<int64_t>(i)}, static_cast<int>(i)});
      }
      std::sort(hits.begin(), hits.end());
      for (const auto& h : hits) fn(h.second);
      return;
    }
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
