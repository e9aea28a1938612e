// File: principal_frame.cc
//
// Area-weighted principal axes of a triangle surface. For a triangle of area A with
// corners a, b, c (relative to the centroid), the second moment of the uniform
// distribution on it is  integral x x^T dA = A / 12 (a a^T + b b^T + c c^T + s s^T),
// s = a + b + c; its first moment is A s / 3. Both are summed in double, about the
// surface centroid (a second pass), so that a model far from the origin loses no digits.
#include "common/mesh/principal_frame.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

namespace lightbone::mesh {
namespace {

using V3 = Eigen::Vector3d;

V3 Corner(const TriangleMesh& m, uint32_t v) {
  return V3(m.vertices[v][0], m.vertices[v][1], m.vertices[v][2]);
}

// Sign convention: the component of largest magnitude is positive (ties: the first).
void MakeDeterministic(V3* axis) {
  int big = 0;
  for (int i = 1; i < 3; ++i) {
    if (std::abs((*axis)[i]) > std::abs((*axis)[big])) big = i;
  }
  if ((*axis)[big] < 0) *axis = -*axis;
}

}  // namespace

absl::StatusOr<PrincipalFrame> SurfacePrincipalFrame(const TriangleMesh& mesh, AxisSigns signs) {
  double area = 0;
  V3 first = V3::Zero();
  for (const Face& f : mesh.faces) {
    const V3 a = Corner(mesh, f[0]), b = Corner(mesh, f[1]), c = Corner(mesh, f[2]);
    const double t = 0.5 * (b - a).cross(c - a).norm();
    area += t;
    first += t * (a + b + c) / 3.0;
  }
  if (!(area > 0) || !std::isfinite(area)) {
    return absl::InvalidArgumentError("mesh surface has no area: no principal axes");
  }
  const V3 centroid = first / area;
  Eigen::Matrix3d second = Eigen::Matrix3d::Zero();
  for (const Face& f : mesh.faces) {
    const V3 a = Corner(mesh, f[0]) - centroid, b = Corner(mesh, f[1]) - centroid,
             c = Corner(mesh, f[2]) - centroid;
    const double t = 0.5 * (b - a).cross(c - a).norm();
    const V3 s = a + b + c;
    second += (t / 12.0) * (a * a.transpose() + b * b.transpose() + c * c.transpose() +
                            s * s.transpose());
  }
  second /= area;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(second);
  if (eig.info() != Eigen::Success) {
    return absl::InvalidArgumentError("principal axes of the surface did not converge");
  }
  // Eigen sorts eigenvalues increasingly; the frame lists them decreasingly.
  V3 e1 = eig.eigenvectors().col(2), e2 = eig.eigenvectors().col(1);
  MakeDeterministic(&e1);
  MakeDeterministic(&e2);
  if (signs == AxisSigns::kSkewness) {
    // Third moments along e1, e2 (exact for a triangle would need cubic terms; the
    // area-weighted corners and centre are enough to pick a sign): flip an axis whose
    // skewness is clearly negative.
    double m3[2] = {0, 0}, m2[2] = {0, 0};
    for (const Face& f : mesh.faces) {
      const V3 a = Corner(mesh, f[0]) - centroid, b = Corner(mesh, f[1]) - centroid,
               c = Corner(mesh, f[2]) - centroid;
      const double t = 0.5 * (b - a).cross(c - a).norm();
      const V3 s = (a + b + c) / 3.0;
      for (const V3* p : {&a, &b, &c, &s}) {
        const double x[2] = {p->dot(e1), p->dot(e2)};
        for (int k = 0; k < 2; ++k) {
          m3[k] += t * x[k] * x[k] * x[k];
          m2[k] += t * x[k] * x[k];
        }
      }
    }
    V3* axis[2] = {&e1, &e2};
    for (int k = 0; k < 2; ++k) {
      const double scale = m2[k] > 0 ? std::pow(m2[k] / (4 * area), 1.5) * (4 * area) : 0.0;
      if (m3[k] < -1e-3 * scale) *axis[k] = -*axis[k];
    }
  }
  const V3 e3 = e1.cross(e2).normalized();  // right-handed, so a rotation
  PrincipalFrame out;
  for (int j = 0; j < 3; ++j) {
    out.rotation[j] = e1[j];
    out.rotation[3 + j] = e2[j];
    out.rotation[6 + j] = e3[j];
    out.centroid[j] = centroid[j];
  }
  for (int i = 0; i < 3; ++i) out.variances[i] = std::max(0.0, eig.eigenvalues()[2 - i]);
  return out;
}

double SmallestRelativeGap(const PrincipalFrame& frame) {
  double gap = 1;
  for (int i = 0; i < 2; ++i) {
    const double v = frame.variances[i];
    gap = std::min(gap, v > 0 ? (v - frame.variances[i + 1]) / v : 0.0);
  }
  return gap;
}

}  // namespace lightbone::mesh
