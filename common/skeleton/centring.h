// File: centring.h
//
// Centring of skeleton points (both extractors' last refinement): a point climbs the
// distance to the surface in the plane through it normal to the skeleton's tangent, by
// steps of at most half its current distance (each step stays inside the empty ball at
// the current point, so the climb cannot cross the surface), each step taken only when
// it increases the distance and lands inside, halved otherwise, `iterations` tries in
// all. It stops at the cross-section's most central point (the medial axis of a limb)
// and moves at most `max_move` from where it started (max_move < 0: the start's own
// distance to the surface, so it stays in its empty ball). Header-only (templates over the
// callers' distance and inside tests); Eigen only.
#ifndef LIGHTBONE_COMMON_SKELETON_CENTRING_H_
#define LIGHTBONE_COMMON_SKELETON_CENTRING_H_

#include <Eigen/Core>

namespace lightbone::skeleton {

// `distance(p, &closest)`: distance from p to the surface and the closest point;
// `inside(p)`: whether p is inside the solid. `reached` (when not null) receives the
// distance at the returned point.
template <class DistanceFn, class InsideFn>
Eigen::Vector3d CentreInPlane(const DistanceFn& distance, const InsideFn& inside,
                              const Eigen::Vector3d& start, const Eigen::Vector3d& tangent,
                              double max_move, int iterations, double* reached = nullptr) {
  const Eigen::Vector3d t =
      tangent.norm() > 0 ? Eigen::Vector3d(tangent.normalized()) : Eigen::Vector3d::Zero();
  Eigen::Vector3d p = start;
  Eigen::Vector3d closest;
  double d = distance(p, &closest);
  if (max_move < 0) max_move = d;
  double step = 0.5 * d;
  for (int it = 0; it < iterations && step > 1e-4 * d; ++it) {
    Eigen::Vector3d g = p - closest;  // the distance's gradient direction
    g -= g.dot(t) * t;
    if (!(g.norm() > 0)) break;
    const Eigen::Vector3d q = p + step * g.normalized();
    if ((q - start).norm() > max_move) {
      step *= 0.5;
      continue;
    }
    Eigen::Vector3d cq;
    const double dq = distance(q, &cq);
    if (dq > d && inside(q)) {
      p = q;
      d = dq;
      closest = cq;
    } else {
      step *= 0.5;
    }
  }
  if (reached != nullptr) *reached = d;
  return p;
}

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_CENTRING_H_
