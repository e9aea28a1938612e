// File: mesh.cc
#include "common/mesh/mesh.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"

namespace lightbone::mesh {
namespace {

// Marks the vertices referenced by at least one face (all, when there are no faces).
// Indices out of range are skipped: callers validate first.
std::vector<bool> ReferencedVertices(const TriangleMesh& mesh) {
  const size_t n = mesh.vertices.size();
  if (mesh.faces.empty()) return std::vector<bool>(n, true);
  std::vector<bool> used(n, false);
  for (const Face& f : mesh.faces) {
    for (uint32_t i : f) {
      if (i < n) used[i] = true;
    }
  }
  return used;
}

}  // namespace

Bounds ComputeBounds(const TriangleMesh& mesh) {
  Bounds b;
  const std::vector<bool> used = ReferencedVertices(mesh);
  constexpr float kInf = std::numeric_limits<float>::infinity();
  Vec3 lo{kInf, kInf, kInf};
  Vec3 hi{-kInf, -kInf, -kInf};
  bool any = false;
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    if (!used[v]) continue;
    any = true;
    for (int k = 0; k < 3; ++k) {
      lo[k] = std::min(lo[k], mesh.vertices[v][k]);
      hi[k] = std::max(hi[k], mesh.vertices[v][k]);
    }
  }
  if (any) {
    b.min = lo;
    b.max = hi;
  }
  return b;
}

absl::Status Validate(const TriangleMesh& mesh, const MeshLimits& limits) {
  if (mesh.vertices.size() > limits.max_vertices) {
    return absl::ResourceExhaustedError(absl::StrCat("mesh has ", mesh.vertices.size(),
                                                     " vertices, limit is ",
                                                     limits.max_vertices));
  }
  if (mesh.faces.size() > limits.max_faces) {
    return absl::ResourceExhaustedError(absl::StrCat("mesh has ", mesh.faces.size(),
                                                     " faces, limit is ", limits.max_faces));
  }
  if (mesh.faces.empty()) return absl::InvalidArgumentError("mesh has no triangles");
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    for (int k = 0; k < 3; ++k) {
      if (!std::isfinite(mesh.vertices[v][k])) {
        return absl::InvalidArgumentError(
            absl::StrCat("vertex ", v, " coordinate ", k, " is not finite (",
                         mesh.vertices[v][k], ")"));
      }
    }
  }
  const size_t n = mesh.vertices.size();
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    for (uint32_t i : mesh.faces[f]) {
      if (i >= n) {
        return absl::InvalidArgumentError(
            absl::StrCat("face ", f, " index ", i, " >= ", n, " vertices"));
      }
    }
  }
  return absl::OkStatus();
}

absl::Status NormalizeToUnitSphere(TriangleMesh* mesh) {
  const Bounds b = ComputeBounds(*mesh);
  const Vec3 c{0.5f * (b.min[0] + b.max[0]), 0.5f * (b.min[1] + b.max[1]),
               0.5f * (b.min[2] + b.max[2])};
  const std::vector<bool> used = ReferencedVertices(*mesh);
  double r2 = 0;
  for (size_t v = 0; v < mesh->vertices.size(); ++v) {
    if (!used[v]) continue;
    double d2 = 0;
    for (int k = 0; k < 3; ++k) {
      const double d = double(mesh->vertices[v][k]) - c[k];
      d2 += d * d;
    }
    r2 = std::max(r2, d2);
  }
  const double r = std::sqrt(r2);
  if (!(r > 0) || !std::isfinite(r)) {
    return absl::InvalidArgumentError("mesh has no extent: all its vertices coincide");
  }
  // Slightly below 1/r so that rounding never pushes a vertex past the unit sphere.
  const double s = (1.0 / r) * (1.0 - 1e-6);
  for (Vec3& p : mesh->vertices) {
    for (int k = 0; k < 3; ++k) p[k] = static_cast<float>((double(p[k]) - c[k]) * s);
  }
  return absl::OkStatus();
}

void Transform(const std::array<float, 9>& linear, const Vec3& translation, TriangleMesh* mesh) {
  for (Vec3& p : mesh->vertices) {
    const Vec3 q = p;
    for (int r = 0; r < 3; ++r) {
      p[r] = linear[3 * r] * q[0] + linear[3 * r + 1] * q[1] + linear[3 * r + 2] * q[2] +
             translation[r];
    }
  }
}

double SignedVolume(const TriangleMesh& mesh) {
  const Bounds b = ComputeBounds(mesh);
  double c[3];
  for (int k = 0; k < 3; ++k) c[k] = 0.5 * (double(b.min[k]) + b.max[k]);
  double six_volume = 0;
  for (const Face& f : mesh.faces) {
    double p[3][3];
    for (int i = 0; i < 3; ++i)
      for (int k = 0; k < 3; ++k) p[i][k] = double(mesh.vertices[f[i]][k]) - c[k];
    six_volume += p[0][0] * (p[1][1] * p[2][2] - p[1][2] * p[2][1]) -
                  p[0][1] * (p[1][0] * p[2][2] - p[1][2] * p[2][0]) +
                  p[0][2] * (p[1][0] * p[2][1] - p[1][1] * p[2][0]);
  }
  return six_volume / 6;
}

bool OrientOutward(TriangleMesh* mesh) {
  if (SignedVolume(*mesh) >= 0) return false;
  for (Face& f : mesh->faces) std::swap(f[1], f[2]);
  return true;
}

}  // namespace lightbone::mesh
