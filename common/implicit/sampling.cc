// File: sampling.cc
#include "common/implicit/sampling.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"

namespace lightbone::implicit {
namespace {

// The frame cube grown by `margin`, in world coordinates: lower corner and edge length.
void FrameBox(const RbfImplicit& implicit, double margin, Eigen::Vector3d* lo, double* edge) {
  const RbfFrame& fr = implicit.frame();
  const double half = (1.0 + 2.0 * margin) / fr.scale;
  *lo = fr.centre - Eigen::Vector3d::Constant(half);
  *edge = 2 * half;
}

}  // namespace

absl::StatusOr<ScalarGrid> SampleImplicit(const RbfImplicit& implicit, const GridOptions& options,
                                          const ProgressFn& progress) {
  if (options.resolution < 4 || options.resolution > 1024)
    return absl::InvalidArgumentError(
        absl::StrCat("grid resolution must be in [4, 1024], got ", options.resolution));
  if (!std::isfinite(options.margin) || options.margin < 0 || options.margin > 1)
    return absl::InvalidArgumentError(
        absl::StrCat("grid margin must be in [0, 1], got ", options.margin));
  Eigen::Vector3d lo;
  double edge;
  FrameBox(implicit, options.margin, &lo, &edge);
  ScalarGrid grid;
  const int n = options.resolution;
  grid.dims = {n, n, n};
  grid.origin = lo;
  grid.spacing = edge / (n - 1);
  grid.values.resize(static_cast<size_t>(n) * n * n);
  std::vector<Eigen::Vector3d> pts(static_cast<size_t>(n) * n);
  std::vector<double> vals;
  for (int z = 0; z < n; ++z) {
    if (absl::Status s = ReportProgress(progress, static_cast<double>(z) / n, "grid sampling");
        !s.ok())
      return s;
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x) pts[static_cast<size_t>(y) * n + x] = grid.Position(x, y, z);
    implicit.Evaluate(pts, &vals, nullptr, options.threads);
    for (size_t i = 0; i < pts.size(); ++i)
      grid.values[static_cast<size_t>(z) * n * n + i] = static_cast<float>(vals[i]);
  }
  return grid;
}

absl::StatusOr<std::string> RenderCrossSectionPng(const RbfImplicit& implicit,
                                                  const CrossSectionOptions& options) {
  if (options.axis < 0 || options.axis > 2)
    return absl::InvalidArgumentError(absl::StrCat("cross-section axis must be 0, 1 or 2, got ", options.axis));
  if (!std::isfinite(options.position) || options.position < 0 || options.position > 1)
    return absl::InvalidArgumentError(
        absl::StrCat("cross-section position must be in [0, 1], got ", options.position));
  if (options.size < 16 || options.size > 4096)
    return absl::InvalidArgumentError(
        absl::StrCat("cross-section size must be in [16, 4096], got ", options.size));
  if (!std::isfinite(options.margin) || options.margin < 0 || options.margin > 1)
    return absl::InvalidArgumentError(
        absl::StrCat("cross-section margin must be in [0, 1], got ", options.margin));
  if (!std::isfinite(options.contour_step) || options.contour_step < 0)
    return absl::InvalidArgumentError("contour_step must be >= 0");
  Eigen::Vector3d lo;
  double edge;
  FrameBox(implicit, options.margin, &lo, &edge);
  const int n = options.size;
  const int u_axis = (options.axis + 1) % 3, v_axis = (options.axis + 2) % 3;
  std::vector<Eigen::Vector3d> pts(static_cast<size_t>(n) * n);
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      Eigen::Vector3d p = lo;
      p[options.axis] += options.position * edge;
      p[u_axis] += (c + 0.5) / n * edge;
      p[v_axis] += (n - r - 0.5) / n * edge;  // image rows go down, v goes up
      pts[static_cast<size_t>(r) * n + c] = p;
    }
  }
  std::vector<double> f;
  implicit.Evaluate(pts, &f, nullptr);
  double fmax = 0, fmin = 0;
  for (double v : f) {
    if (!std::isfinite(v)) continue;
    fmax = std::max(fmax, v);
    fmin = std::min(fmin, v);
  }
  const double step = options.contour_step > 0 ? options.contour_step
                                               : (fmax > 0 ? fmax / 10 : 1.0);
  cv::Mat img(n, n, CV_8UC3);
  auto at = [&](int r, int c) { return f[static_cast<size_t>(r) * n + c]; };
  for (int r = 0; r < n; ++r) {
    for (int c = 0; c < n; ++c) {
      const double v = at(r, c);
      cv::Vec3b px;
      if (!std::isfinite(v)) {
        px = cv::Vec3b(255, 0, 255);
      } else if (v >= 0) {
        const double t = fmax > 0 ? std::clamp(v / fmax, 0.0, 1.0) : 0;
        const auto g = static_cast<uint8_t>(235 - 200 * t);
        px = cv::Vec3b(g, g, g);
      } else {
        const double t = fmin < 0 ? std::clamp(v / fmin, 0.0, 1.0) : 0;
        px = cv::Vec3b(255, static_cast<uint8_t>(245 - 90 * t), static_cast<uint8_t>(230 - 150 * t));
      }
      // Level crossings against the right and lower neighbours.
      auto crosses = [&](double a, double b, double level) {
        return (a >= level) != (b >= level);
      };
      const double right = c + 1 < n ? at(r, c + 1) : v;
      const double down = r + 1 < n ? at(r + 1, c) : v;
      if (std::isfinite(right) && std::isfinite(down)) {
        if (crosses(v, right, 0) || crosses(v, down, 0)) {
          px = cv::Vec3b(0, 0, 255);
        } else if (v > 0 && step > 0) {
          const double k = std::floor(std::max(v, std::max(right, down)) / step) * step;
          if (k > 0 && (crosses(v, right, k) || crosses(v, down, k))) px = cv::Vec3b(120, 40, 20);
        }
      }
      img.at<cv::Vec3b>(r, c) = px;
    }
  }
  std::vector<uchar> png;
  if (!cv::imencode(".png", img, png)) return absl::InternalError("PNG encoding failed");
  return std::string(png.begin(), png.end());
}

}  // namespace lightbone::implicit
