// File: snake.h
//
// Snake (active contour) refinement of one skeleton link, Ma et al. sec. 5.3 and
// Appendix A. The link starts as a polyline between two fixed end points (two local
// maxima / skeleton nodes). Every interior candidate moves only in the plane through its
// start position perpendicular to the link's chord n (end minus start): in Appendix A's
// plane coordinates r = (px, py, 0), world p = M r + T, with M the rotation taking z to n
// (axis z x n, angle acos(z . n)) and T the candidate's start position. The energy
//   E = w1 E_external + w2 E_internal,
//   E_external = - sum_i f(x_i) / G        (f the implicit; G its gradient scale, so the
//                                            external force w1 grad f / G is unit-free)
//   E_internal = sum_i |x_{i+1} - x_i|^2 / (2 h^2)   (Hooke springs, h the rest spacing)
// is minimized by projected gradient steps (step 0.25 h, moves capped at h / 2) until no
// candidate moves more than 1e-3 h or `iterations` are done.
#ifndef LIGHTBONE_COMMON_SKELETON_SNAKE_H_
#define LIGHTBONE_COMMON_SKELETON_SNAKE_H_

#include <functional>
#include <vector>

#include <Eigen/Core>

namespace lightbone::skeleton {

struct SnakeOptions {
  double w1 = 1.0;       // external (implicit gradient) weight
  double w2 = 0.5;       // internal (Hooke spring) weight
  int iterations = 40;   // at most
  double max_offset = 0;  // > 0: no candidate moves farther than this from its start
};

// f and its gradient at a point (gradient may be null).
using ScalarField = std::function<double(const Eigen::Vector3d&, Eigen::Vector3d*)>;

// Appendix A's rotation M (r' = M r) taking the z axis to the unit vector `n`; the
// identity for n = z and a half turn about x for n = -z.
Eigen::Matrix3d PlaneRotation(const Eigen::Vector3d& n);

// Refines `polyline` (>= 2 points; the first and last stay fixed) in place. `gradient_scale`
// is G above (> 0). Returns the iterations done. A polyline of 2 points is left as is.
int RefineSnake(const ScalarField& field, double gradient_scale, const SnakeOptions& options,
                std::vector<Eigen::Vector3d>* polyline);

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_SNAKE_H_
