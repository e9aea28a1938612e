// File: curvature.cc
//
// Rusinkiewicz (2004) per-face curvature tensors; see curvature.h.
#include "common/meshopt/curvature.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Dense>

#include "absl/strings/str_cat.h"

namespace lightbone::meshopt {
namespace {

using Eigen::Matrix2d;
using Eigen::Matrix3d;
using Eigen::Vector2d;
using Eigen::Vector3d;

Vector3d P(const mesh::TriangleMesh& m, uint32_t i) {
  return Vector3d(m.vertices[i][0], m.vertices[i][1], m.vertices[i][2]);
}

// Any unit vector perpendicular to n.
Vector3d Perpendicular(const Vector3d& n) {
  const Vector3d a = std::abs(n.x()) < 0.6 ? Vector3d::UnitX()
                     : std::abs(n.y()) < 0.6 ? Vector3d::UnitY()
                                               : Vector3d::UnitZ();
  return (a - a.dot(n) * n).normalized();
}

// Rotates the orthonormal frame (u, v) (normal u x v) so that its normal becomes `n`,
// by the smallest rotation (about (u x v) x n).
void RotateFrame(const Vector3d& u, const Vector3d& v, const Vector3d& n, Vector3d* ru,
                 Vector3d* rv) {
  const Vector3d old_n = u.cross(v);
  const double ndot = old_n.dot(n);
  if (ndot <= -1.0 + 1e-12) {
    *ru = -u;
    *rv = -v;
    return;
  }
  const Vector3d perp_old = n - ndot * old_n;
  const Vector3d dperp = (old_n + n) / (1 + ndot);
  *ru = u - dperp * u.dot(perp_old);
  *rv = v - dperp * v.dot(perp_old);
}

}  // namespace

absl::StatusOr<std::vector<VertexCurvature>> ComputeCurvature(
    const mesh::TriangleMesh& mesh, const CurvatureOptions& options) {
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  if (options.smoothing_passes < 0 || options.smoothing_passes > 100) {
    return absl::InvalidArgumentError(absl::StrCat(
        "smoothing_passes ", options.smoothing_passes, " is outside [0, 100]"));
  }
  const size_t nv = mesh.vertices.size();
  // Vertex normals: area-weighted face normals (the cross product's length is 2 x area).
  std::vector<Vector3d> normal(nv, Vector3d::Zero());
  for (const mesh::Face& f : mesh.faces) {
    const Vector3d c = (P(mesh, f[1]) - P(mesh, f[0])).cross(P(mesh, f[2]) - P(mesh, f[0]));
    for (int k = 0; k < 3; ++k) normal[f[k]] += c;
  }
  std::vector<Vector3d> fu(nv), fv(nv);
  for (size_t i = 0; i < nv; ++i) {
    const double len = normal[i].norm();
    normal[i] = len > 0 ? Vector3d(normal[i] / len) : Vector3d::UnitZ();
    fu[i] = Perpendicular(normal[i]);
    fv[i] = normal[i].cross(fu[i]);
  }
  // Accumulated tensors (in each vertex's (fu, fv) frame) and weights.
  std::vector<Matrix2d> tensor(nv, Matrix2d::Zero());
  std::vector<double> weight(nv, 0.0);
  for (const mesh::Face& f : mesh.faces) {
    const Vector3d p[3] = {P(mesh, f[0]), P(mesh, f[1]), P(mesh, f[2])};
    // Edge i is opposite corner i.
    const Vector3d e[3] = {p[2] - p[1], p[0] - p[2], p[1] - p[0]};
    const Vector3d cross = e[0].cross(e[1]);
    const double area2 = cross.norm();
    if (!(area2 > 0) || !std::isfinite(area2)) continue;
    const Vector3d n = cross / area2;
    const Vector3d t = e[0].normalized();
    const Vector3d b = n.cross(t);
    // Least squares for II = [[a, b], [b, c]]: II (e.t, e.b) = (dn.t, dn.b) per edge.
    Matrix3d ata = Matrix3d::Zero();
    Vector3d atb = Vector3d::Zero();
    for (int i = 0; i < 3; ++i) {
      const Vector3d dn = normal[f[(i + 2) % 3]] - normal[f[(i + 1) % 3]];
      const double u = e[i].dot(t), v = e[i].dot(b);
      const double du = dn.dot(t), dv = dn.dot(b);
      // Rows (u, v, 0) -> du and (0, u, v) -> dv.
      ata(0, 0) += u * u;
      ata(0, 1) += u * v;
      ata(1, 1) += v * v + u * u;
      ata(1, 2) += u * v;
      ata(2, 2) += v * v;
      atb(0) += u * du;
      atb(1) += v * du + u * dv;
      atb(2) += v * dv;
    }
    ata(1, 0) = ata(0, 1);
    ata(2, 1) = ata(1, 2);
    const Vector3d x = ata.ldlt().solve(atb);
    if (!x.allFinite()) continue;
    Matrix2d ii;
    ii << x(0), x(1), x(1), x(2);
    // Mixed Voronoi areas of the corners (Meyer et al. 2003).
    double l2[3];
    for (int i = 0; i < 3; ++i) l2[i] = e[i].squaredNorm();
    const double area = 0.5 * area2;
    double corner[3];
    const double ew[3] = {l2[0] * (l2[1] + l2[2] - l2[0]), l2[1] * (l2[2] + l2[0] - l2[1]),
                          l2[2] * (l2[0] + l2[1] - l2[2])};
    const int obtuse = ew[0] <= 0 ? 0 : ew[1] <= 0 ? 1 : ew[2] <= 0 ? 2 : -1;
    if (obtuse >= 0) {
      for (int i = 0; i < 3; ++i) corner[i] = i == obtuse ? 0.5 * area : 0.25 * area;
    } else {
      const double s = 0.5 * area / (ew[0] + ew[1] + ew[2]);
      for (int i = 0; i < 3; ++i) corner[i] = s * (ew[(i + 1) % 3] + ew[(i + 2) % 3]);
    }
    for (int k = 0; k < 3; ++k) {
      const uint32_t vi = f[k];
      if (!(corner[k] > 0) || !std::isfinite(corner[k])) continue;
      Vector3d ru, rv;
      RotateFrame(fu[vi], fv[vi], n, &ru, &rv);
      const Vector2d a(ru.dot(t), ru.dot(b)), c(rv.dot(t), rv.dot(b));
      Matrix2d local;
      local(0, 0) = a.dot(ii * a);
      local(0, 1) = local(1, 0) = a.dot(ii * c);
      local(1, 1) = c.dot(ii * c);
      tensor[vi] += corner[k] * local;
      weight[vi] += corner[k];
    }
  }
  // 3x3 tangent tensors, so that smoothing can average across frames.
  std::vector<Matrix3d> t3(nv, Matrix3d::Zero());
  for (size_t i = 0; i < nv; ++i) {
    if (weight[i] <= 0) continue;
    const Matrix2d m = tensor[i] / weight[i];
    Eigen::Matrix<double, 3, 2> frame;
    frame.col(0) = fu[i];
    frame.col(1) = fv[i];
    t3[i] = frame * m * frame.transpose();
  }
  if (options.smoothing_passes > 0) {
    std::vector<std::vector<uint32_t>> ring(nv);
    for (const mesh::Face& f : mesh.faces) {
      for (int k = 0; k < 3; ++k) {
        ring[f[k]].push_back(f[(k + 1) % 3]);
        ring[f[k]].push_back(f[(k + 2) % 3]);
      }
    }
    for (auto& r : ring) {
      std::sort(r.begin(), r.end());
      r.erase(std::unique(r.begin(), r.end()), r.end());
    }
    for (int pass = 0; pass < options.smoothing_passes; ++pass) {
      std::vector<Matrix3d> next(nv);
      for (size_t i = 0; i < nv; ++i) {
        Matrix3d sum = t3[i];
        for (uint32_t j : ring[i]) sum += t3[j];
        const Matrix3d proj = Matrix3d::Identity() - normal[i] * normal[i].transpose();
        next[i] = proj * (sum / double(ring[i].size() + 1)) * proj;
      }
      t3.swap(next);
    }
  }
  std::vector<VertexCurvature> out(nv);
  for (size_t i = 0; i < nv; ++i) {
    VertexCurvature& c = out[i];
    c.normal = normal[i];
    Eigen::Matrix<double, 3, 2> frame;
    frame.col(0) = fu[i];
    frame.col(1) = fv[i];
    Matrix2d m = frame.transpose() * t3[i] * frame;
    m(0, 1) = m(1, 0) = 0.5 * (m(0, 1) + m(1, 0));
    Eigen::SelfAdjointEigenSolver<Matrix2d> es(m);
    const Vector2d ev = es.eigenvalues();  // ascending
    const Eigen::Matrix2d vec = es.eigenvectors();
    c.k1 = ev(1);
    c.k2 = ev(0);
    c.dir1 = (frame * vec.col(1)).normalized();
    c.dir2 = normal[i].cross(c.dir1);
    c.mean = 0.5 * (c.k1 + c.k2);
    c.gaussian = c.k1 * c.k2;
  }
  return out;
}

}  // namespace lightbone::meshopt
