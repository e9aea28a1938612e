// File: snake.cc
#include "common/skeleton/snake.h"

#include <algorithm>
#include <cmath>

namespace lightbone::skeleton {

Eigen::Matrix3d PlaneRotation(const Eigen::Vector3d& n_in) {
  const Eigen::Vector3d n = n_in.normalized();
  const double c = std::clamp(n.z(), -1.0, 1.0);  // cos(Phi) = z . n
  const double s = std::sqrt(std::max(0.0, 1 - c * c));
  Eigen::Matrix3d m;
  if (s < 1e-12) {
    if (c > 0) return Eigen::Matrix3d::Identity();
    m << 1, 0, 0, 0, -1, 0, 0, 0, -1;
    return m;
  }
  // Rotation about the unit axis z x n = (-n_y, n_x, 0) / sin(Phi) by Phi.
  const double x = -n.y() / s, y = n.x() / s, z = 0;
  m << x * x + c * (1 - x * x), x * y * (1 - c) - z * s, z * x * (1 - c) + y * s,
      x * y * (1 - c) + z * s, y * y + c * (1 - y * y), y * z * (1 - c) - x * s,
      x * z * (1 - c) - y * s, z * y * (1 - c) + x * s, z * z + c * (1 - z * z);
  return m;
}

int RefineSnake(const ScalarField& field, double gradient_scale, const SnakeOptions& options,
                std::vector<Eigen::Vector3d>* polyline) {
  std::vector<Eigen::Vector3d>& x = *polyline;
  const int n = static_cast<int>(x.size());
  if (n <= 2 || !(gradient_scale > 0)) return 0;
  const Eigen::Vector3d chord = x.back() - x.front();
  double length = 0;
  for (int i = 0; i + 1 < n; ++i) length += (x[i + 1] - x[i]).norm();
  if (!(chord.norm() > 0) || !(length > 0)) return 0;
  const double h = length / (n - 1);
  // Plane coordinates (px, py) of every candidate; world = M (px, py, 0) + T_i.
  const Eigen::Matrix3d m = PlaneRotation(chord);
  const Eigen::Vector3d ex = m.col(0), ey = m.col(1);
  const std::vector<Eigen::Vector3d> t(x.begin(), x.end());
  std::vector<Eigen::Vector2d> r(n, Eigen::Vector2d::Zero());
  const double step = 0.25 * h;
  const double cap = 0.5 * h;
  int it = 0;
  for (; it < options.iterations; ++it) {
    double max_move = 0;
    std::vector<Eigen::Vector3d> next = x;
    for (int i = 1; i + 1 < n; ++i) {
      Eigen::Vector3d g;
      field(x[i], &g);
      const Eigen::Vector3d force = options.w1 * g / gradient_scale +
                                    options.w2 * (x[i - 1] + x[i + 1] - 2 * x[i]) / h;
      Eigen::Vector2d d(force.dot(ex), force.dot(ey));
      d *= step;
      const double len = d.norm();
      if (len > cap) d *= cap / len;
      r[i] += d;
      if (options.max_offset > 0 && r[i].norm() > options.max_offset) {
        r[i] *= options.max_offset / r[i].norm();
      }
      next[i] = t[i] + m * Eigen::Vector3d(r[i].x(), r[i].y(), 0);
      max_move = std::max(max_move, len);
    }
    x.swap(next);
    if (max_move < 1e-3 * h) {
      ++it;
      break;
    }
  }
  return it;
}

}  // namespace lightbone::skeleton
