// File: silhouette.cc
#include "common/meshopt/silhouette.h"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <tuple>

#include <Eigen/Geometry>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"

namespace lightbone::meshopt {
namespace {

using Eigen::Vector3d;

Vector3d P(const mesh::TriangleMesh& m, uint32_t i) {
  return Vector3d(m.vertices[i][0], m.vertices[i][1], m.vertices[i][2]);
}

absl::StatusOr<Vector3d> CheckView(const Eigen::Vector3d& view_dir) {
  const double len = view_dir.norm();
  if (!view_dir.allFinite() || !(len > 0)) {
    return absl::InvalidArgumentError("view direction must be finite and non-zero");
  }
  return Vector3d(view_dir / len);
}

}  // namespace

absl::StatusOr<SilhouetteEdges> ComputeSilhouetteEdges(const mesh::TriangleMesh& mesh,
                                                       const Eigen::Vector3d& view_dir) {
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  absl::StatusOr<Vector3d> w = CheckView(view_dir);
  if (!w.ok()) return w.status();
  // facing: -1 front, +1 back, 0 degenerate or exactly edge-on.
  std::vector<int8_t> facing(mesh.faces.size(), 0);
  for (size_t i = 0; i < mesh.faces.size(); ++i) {
    const mesh::Face& f = mesh.faces[i];
    const Vector3d n = (P(mesh, f[1]) - P(mesh, f[0])).cross(P(mesh, f[2]) - P(mesh, f[0]));
    const double d = n.dot(*w);
    facing[i] = d < 0 ? -1 : d > 0 ? 1 : 0;
  }
  std::vector<std::tuple<uint32_t, uint32_t, uint32_t>> edges;
  edges.reserve(mesh.faces.size() * 3);
  for (uint32_t i = 0; i < mesh.faces.size(); ++i) {
    const mesh::Face& f = mesh.faces[i];
    for (int k = 0; k < 3; ++k) {
      uint32_t a = f[k], b = f[(k + 1) % 3];
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      edges.emplace_back(a, b, i);
    }
  }
  std::sort(edges.begin(), edges.end());
  SilhouetteEdges out;
  for (size_t i = 0; i < edges.size();) {
    size_t j = i;
    bool front = false, back = false;
    while (j < edges.size() && std::get<0>(edges[j]) == std::get<0>(edges[i]) &&
           std::get<1>(edges[j]) == std::get<1>(edges[i])) {
      const int8_t s = facing[std::get<2>(edges[j])];
      front |= s < 0;
      back |= s > 0;
      ++j;
    }
    const bool boundary = j - i == 1;
    if (boundary || (front && back)) {
      out.edges.push_back({std::get<0>(edges[i]), std::get<1>(edges[i])});
      if (boundary) ++out.boundary_edges;
    }
    i = j;
  }
  return out;
}

absl::StatusOr<std::string> RenderSilhouettePng(const mesh::TriangleMesh& mesh,
                                                const Eigen::Vector3d& view_dir,
                                                int size) {
  if (size < 16 || size > 4096) {
    return absl::InvalidArgumentError(absl::StrCat("image size ", size, " is outside [16, 4096]"));
  }
  absl::StatusOr<SilhouetteEdges> sil = ComputeSilhouetteEdges(mesh, view_dir);
  if (!sil.ok()) return sil.status();
  const Vector3d w = view_dir.normalized();
  // Camera frame: looking along w, image up close to +Y (or +Z when w is nearly Y).
  Vector3d up = std::abs(w.y()) < 0.9 ? Vector3d::UnitY() : Vector3d::UnitZ();
  up = (up - up.dot(w) * w).normalized();
  const Vector3d right = w.cross(up);
  const size_t nv = mesh.vertices.size();
  std::vector<Eigen::Vector2d> q(nv);
  std::vector<double> depth(nv);
  double min_x = 1e300, max_x = -1e300, min_y = 1e300, max_y = -1e300;
  std::vector<char> used(nv, 0);
  for (const mesh::Face& f : mesh.faces) used[f[0]] = used[f[1]] = used[f[2]] = 1;
  for (size_t i = 0; i < nv; ++i) {
    const Vector3d p = P(mesh, static_cast<uint32_t>(i));
    q[i] = {p.dot(right), p.dot(up)};
    depth[i] = p.dot(w);
    if (!used[i]) continue;
    min_x = std::min(min_x, q[i].x());
    max_x = std::max(max_x, q[i].x());
    min_y = std::min(min_y, q[i].y());
    max_y = std::max(max_y, q[i].y());
  }
  const double extent = std::max({max_x - min_x, max_y - min_y, 1e-30});
  const double scale = 0.9 * size / extent;
  const double cx = 0.5 * (min_x + max_x), cy = 0.5 * (min_y + max_y);
  // Fixed-point (4 fractional bits) pixel coordinates, y down.
  constexpr int kShift = 4;
  auto pixel = [&](uint32_t i) {
    const double x = 0.5 * size + (q[i].x() - cx) * scale;
    const double y = 0.5 * size - (q[i].y() - cy) * scale;
    return cv::Point(static_cast<int>(std::lround(x * (1 << kShift))),
                     static_cast<int>(std::lround(y * (1 << kShift))));
  };
  cv::Mat image(size, size, CV_8UC3, cv::Scalar(255, 255, 255));
  // Painter's algorithm: farthest faces first (larger depth along w is farther).
  std::vector<uint32_t> order(mesh.faces.size());
  std::iota(order.begin(), order.end(), 0u);
  std::vector<double> fdepth(mesh.faces.size());
  for (size_t i = 0; i < mesh.faces.size(); ++i) {
    const mesh::Face& f = mesh.faces[i];
    fdepth[i] = depth[f[0]] + depth[f[1]] + depth[f[2]];
  }
  std::sort(order.begin(), order.end(),
            [&](uint32_t a, uint32_t b) { return fdepth[a] > fdepth[b]; });
  for (uint32_t i : order) {
    const mesh::Face& f = mesh.faces[i];
    const Vector3d n = (P(mesh, f[1]) - P(mesh, f[0])).cross(P(mesh, f[2]) - P(mesh, f[0]));
    const double len = n.norm();
    if (!(len > 0)) continue;
    const double shade = std::abs(n.dot(w)) / len;
    const int g = static_cast<int>(120 + 110 * shade);
    const cv::Point pts[3] = {pixel(f[0]), pixel(f[1]), pixel(f[2])};
    cv::fillConvexPoly(image, pts, 3, cv::Scalar(g, g, g), cv::LINE_AA, kShift);
  }
  const int thickness = std::max(1, size / 256);
  for (const auto& e : sil->edges) {
    cv::line(image, pixel(e[0]), pixel(e[1]), cv::Scalar(0, 0, 0), thickness, cv::LINE_AA,
             kShift);
  }
  std::vector<uchar> png;
  if (!cv::imencode(".png", image, png)) return absl::InternalError("PNG encoding failed");
  return std::string(png.begin(), png.end());
}

}  // namespace lightbone::meshopt
