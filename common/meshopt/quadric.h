// File: quadric.h
//
// The Garland-Heckbert error quadric (Garland & Heckbert 1997, "Surface Simplification
// Using Quadric Error Metrics", sec. 4-5): the sum over a set of planes of the squared
// distance of a point to each plane, kept as a symmetric 4x4 matrix (10 numbers) so that
// quadrics of merged vertices simply add. Header-only because it sits in the inner loop of
// Simplify(); no allocation, no dependencies.
#ifndef LIGHTBONE_COMMON_MESHOPT_QUADRIC_H_
#define LIGHTBONE_COMMON_MESHOPT_QUADRIC_H_

#include <array>
#include <cmath>

namespace lightbone::meshopt {

using Vec3d = std::array<double, 3>;

// Q(p) = p^T A p + 2 b.p + c, A symmetric (xx xy xz yy yz zz), plus the total weight of
// the planes (so that Q(p) / weight is a weighted mean squared distance).
struct Quadric {
  double xx = 0, xy = 0, xz = 0, yy = 0, yz = 0, zz = 0;
  double bx = 0, by = 0, bz = 0;
  double c = 0;
  double weight = 0;

  // Adds the plane n.p + d = 0 (n a unit vector) with weight w.
  void AddPlane(double nx, double ny, double nz, double d, double w) {
    xx += w * nx * nx; xy += w * nx * ny; xz += w * nx * nz;
    yy += w * ny * ny; yz += w * ny * nz; zz += w * nz * nz;
    bx += w * nx * d;  by += w * ny * d;  bz += w * nz * d;
    c += w * d * d;
    weight += w;
  }

  Quadric& operator+=(const Quadric& o) {
    xx += o.xx; xy += o.xy; xz += o.xz; yy += o.yy; yz += o.yz; zz += o.zz;
    bx += o.bx; by += o.by; bz += o.bz; c += o.c; weight += o.weight;
    return *this;
  }
  friend Quadric operator+(Quadric a, const Quadric& b) { return a += b; }

  // The weighted sum of squared distances of p to the planes (>= 0 up to rounding).
  double Evaluate(const Vec3d& p) const {
    const double x = p[0], y = p[1], z = p[2];
    return x * (xx * x + xy * y + xz * z) + y * (xy * x + yy * y + yz * z) +
           z * (xz * x + yz * y + zz * z) + 2 * (bx * x + by * y + bz * z) + c;
  }

  // The point minimizing Q (solves A p = -b by Cramer's rule). False when A is
  // ill-conditioned (planes nearly parallel: flat or cylindrical neighbourhoods), where the
  // minimizer is not unique and callers fall back to candidate points.
  bool Minimize(Vec3d* p) const {
    const double c00 = yy * zz - yz * yz, c01 = xz * yz - xy * zz, c02 = xy * yz - xz * yy;
    const double det = xx * c00 + xy * c01 + xz * c02;
    const double scale = xx + yy + zz;
    // |det| relative to the cube of the trace: a scale-free conditioning test.
    if (!(std::fabs(det) > 1e-9 * scale * scale * scale)) return false;
    const double c11 = xx * zz - xz * xz, c12 = xy * xz - xx * yz, c22 = xx * yy - xy * xy;
    const double inv = -1.0 / det;
    (*p)[0] = inv * (c00 * bx + c01 * by + c02 * bz);
    (*p)[1] = inv * (c01 * bx + c11 * by + c12 * bz);
    (*p)[2] = inv * (c02 * bx + c12 * by + c22 * bz);
    return std::isfinite((*p)[0]) && std::isfinite((*p)[1]) && std::isfinite((*p)[2]);
  }
};

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_QUADRIC_H_
