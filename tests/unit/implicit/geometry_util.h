// File: geometry_util.h
//
// Exact reference geometry for the implicit tests: generalized winding number (inside /
// outside of a closed mesh, robust to small defects) and brute-force point-to-mesh
// distance (Ericson's closest point on a triangle).
#ifndef LIGHTBONE_TESTS_UNIT_IMPLICIT_GEOMETRY_UTIL_H_
#define LIGHTBONE_TESTS_UNIT_IMPLICIT_GEOMETRY_UTIL_H_

#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Geometry>

#include "common/mesh/mesh.h"

namespace lightbone::implicit::testing_util {

inline Eigen::Vector3d V(const mesh::TriangleMesh& m, uint32_t i) {
  return Eigen::Vector3d(m.vertices[i][0], m.vertices[i][1], m.vertices[i][2]);
}

// Sum of signed solid angles / 4 pi (van Oosterom & Strackee); ~1 inside, ~0 outside.
inline double WindingNumber(const mesh::TriangleMesh& m, const Eigen::Vector3d& p) {
  double total = 0;
  for (const auto& f : m.faces) {
    const Eigen::Vector3d a = V(m, f[0]) - p, b = V(m, f[1]) - p, c = V(m, f[2]) - p;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    total += 2 * std::atan2(num, den);
  }
  return total / (4 * M_PI);
}

inline Eigen::Vector3d ClosestOnTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                         const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Eigen::Vector3d bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return b;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return a + ab * (d1 / (d1 - d3));
  const Eigen::Vector3d cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return c;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return a + ac * (d2 / (d2 - d6));
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0)
    return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
  const double denom = 1.0 / (va + vb + vc);
  return a + ab * (vb * denom) + ac * (vc * denom);
}

inline double DistanceToMesh(const mesh::TriangleMesh& m, const Eigen::Vector3d& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& f : m.faces) {
    best = std::min(best, (ClosestOnTriangle(p, V(m, f[0]), V(m, f[1]), V(m, f[2])) - p).squaredNorm());
  }
  return std::sqrt(best);
}

inline double Diagonal(const mesh::TriangleMesh& m) {
  const mesh::Bounds b = mesh::ComputeBounds(m);
  return std::sqrt(std::pow(b.max[0] - b.min[0], 2) + std::pow(b.max[1] - b.min[1], 2) +
                   std::pow(b.max[2] - b.min[2], 2));
}

// Signed volume (positive for outward-oriented closed meshes).
inline double SignedVolume(const mesh::TriangleMesh& m) {
  double v = 0;
  for (const auto& f : m.faces) v += V(m, f[0]).dot(V(m, f[1]).cross(V(m, f[2])));
  return v / 6;
}

}  // namespace lightbone::implicit::testing_util

#endif  // LIGHTBONE_TESTS_UNIT_IMPLICIT_GEOMETRY_UTIL_H_
