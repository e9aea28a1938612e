// File: test_scans.h
//
// Shared helpers of the reconstruction tests: the shared armadillo scans, their
// ground-truth poses (for checking only), and synthetic depth images of a sphere.
#ifndef LIGHTBONE_TESTS_UNIT_RECONSTRUCT_TEST_SCANS_H_
#define LIGHTBONE_TESTS_UNIT_RECONSTRUCT_TEST_SCANS_H_

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "common/reconstruct/reconstruct.h"
#include "tests/util/test_data.h"

namespace lightbone::reconstruct::testing {

inline std::string ArmadilloDir() { return lightbone::testing::SharedDir() + "/data/scans/armadillo"; }
inline bool HaveArmadillo() { return lightbone::testing::Exists(ArmadilloDir() + "/scans.json"); }

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// T_world_from_camera of every scan (ground truth, for checking results only).
inline std::vector<Eigen::Matrix4d> GroundTruthPoses() {
  const nlohmann::json j = nlohmann::json::parse(ReadFile(ArmadilloDir() + "/scans.json"));
  std::vector<Eigen::Matrix4d> out;
  for (const auto& s : j["scans"]) {
    Eigen::Matrix4d t;
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) t(r, c) = s["T_world_from_camera"][r][c].get<double>();
    out.push_back(t);
  }
  return out;
}

inline double RotationErrorDeg(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  const Eigen::Matrix3d d = a.topLeftCorner<3, 3>().transpose() * b.topLeftCorner<3, 3>();
  return std::acos(std::clamp((d.trace() - 1) / 2, -1.0, 1.0)) * 180 / M_PI;
}
inline double TranslationError(const Eigen::Matrix4d& a, const Eigen::Matrix4d& b) {
  return (a.topRightCorner<3, 1>() - b.topRightCorner<3, 1>()).norm();
}

// A camera at `distance` from the origin along `dir`, looking at the origin
// (x right, y down, z forward).
inline Eigen::Matrix4d LookAtOrigin(const Eigen::Vector3d& dir, double distance) {
  const Eigen::Vector3d z = -dir.normalized();
  Eigen::Vector3d up = std::abs(z.y()) < 0.9 ? Eigen::Vector3d::UnitY() : Eigen::Vector3d::UnitX();
  const Eigen::Vector3d x = up.cross(z).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.block<3, 1>(0, 0) = x;
  t.block<3, 1>(0, 1) = y;
  t.block<3, 1>(0, 2) = z;
  t.block<3, 1>(0, 3) = dir.normalized() * distance;
  return t;
}

// A depth scan of the sphere |p - centre| = radius (world frame) seen from `world_from_cam`,
// with Gaussian noise of `sigma` on z.
inline Scan SphereScan(const Eigen::Matrix4d& world_from_cam, const Eigen::Vector3d& centre,
                       double radius, double sigma, uint32_t seed, const std::string& name) {
  Intrinsics k;
  k.width = 160;
  k.height = 120;
  k.fx = k.fy = 150;
  k.cx = 79.5;
  k.cy = 59.5;
  k.depth_scale = 1;
  const Eigen::Matrix3d r = world_from_cam.topLeftCorner<3, 3>();
  const Eigen::Vector3d c = r.transpose() * (centre - world_from_cam.topRightCorner<3, 1>());
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0, sigma);
  Scan s;
  s.name = name;
  DepthImage im;
  im.intrinsics = k;
  im.depth.assign(size_t(k.width) * k.height, 0.f);
  for (int v = 0; v < k.height; ++v) {
    for (int u = 0; u < k.width; ++u) {
      const Eigen::Vector3d d = Eigen::Vector3d((u - k.cx) / k.fx, (v - k.cy) / k.fy, 1).normalized();
      const double b = d.dot(c), disc = b * b - (c.squaredNorm() - radius * radius);
      if (disc <= 0) continue;
      const double t = b - std::sqrt(disc);
      const Eigen::Vector3d p = t * d;
      const Eigen::Vector3d n = (p - c).normalized();
      if (std::abs(n.dot(d)) < std::cos(80 * M_PI / 180)) continue;  // grazing
      const double z = p.z() + noise(rng);
      im.depth[size_t(v) * k.width + u] = float(z);
      s.points.emplace_back(float((u - k.cx) * z / k.fx), float((v - k.cy) * z / k.fy), float(z));
      s.normals.push_back(n.cast<float>());
    }
  }
  s.depth = std::move(im);
  return s;
}

}  // namespace lightbone::reconstruct::testing

#endif  // LIGHTBONE_TESTS_UNIT_RECONSTRUCT_TEST_SCANS_H_
