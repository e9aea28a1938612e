// File: reconstruct_test.cc
//
// Loading, TSDF integration and the whole pipeline: scans.json directories, PLY clouds,
// the mesh PLY writer, the TSDF of a sphere's synthetic scans, Poisson of a sphere's
// points (whole and with a hole), the full armadillo run against its ground truth, and bad
// input.
#include "common/reconstruct/reconstruct.h"

#include <cmath>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/mesh/mesh_io.h"
#include "common/mesh/ply_writer.h"
#include "common/reconstruct/mesh_tools.h"
#include "common/reconstruct/tsdf.h"
#include "tests/unit/reconstruct/test_scans.h"

namespace lightbone::reconstruct {
namespace {

using testing::ArmadilloDir;
using testing::GroundTruthPoses;
using testing::HaveArmadillo;
using testing::LookAtOrigin;
using testing::ReadFile;
using testing::RotationErrorDeg;
using testing::SphereScan;
using testing::TranslationError;

Intrinsics ArmadilloIntrinsics() {
  Intrinsics k;
  k.fx = k.fy = 300;
  k.cx = 159.5;
  k.cy = 119.5;
  k.width = 320;
  k.height = 240;
  k.depth_scale = 10000;
  return k;
}

TEST(ScanIoTest, LoadsTheScanDirectoryWithoutGroundTruth) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  auto scans = LoadScanDirectory(ArmadilloDir());
  ASSERT_TRUE(scans.ok()) << scans.status();
  ASSERT_EQ(scans->size(), 12u);
  const nlohmann::json j = nlohmann::json::parse(ReadFile(ArmadilloDir() + "/scans.json"));
  for (size_t i = 0; i < scans->size(); ++i) {
    const Scan& s = (*scans)[i];
    ASSERT_TRUE(s.depth.has_value()) << s.name;
    EXPECT_EQ(s.points.size(), j["scans"][i]["depth_pixels"].get<size_t>()) << s.name;
    EXPECT_EQ(s.normals.size(), s.points.size());
    EXPECT_FALSE(s.initial_pose.has_value()) << "ground truth must not be read";
    EXPECT_EQ(s.depth->intrinsics.width, 320);
    EXPECT_DOUBLE_EQ(s.depth->intrinsics.depth_scale, 10000);
  }
}

TEST(ScanIoTest, LoadsPlyCloudsWithAndWithoutNormals) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  const nlohmann::json j = nlohmann::json::parse(ReadFile(ArmadilloDir() + "/scans.json"));
  auto s = LoadPointCloud(ReadFile(ArmadilloDir() + "/scan_00.ply"), "scan_00");
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->points.size(), j["scans"][0]["points"].get<size_t>());
  for (const auto& n : s->normals) EXPECT_NEAR(n.norm(), 1.0, 1e-3);
  // The same points as ASCII without normals: normals are computed toward the scanner.
  std::string ascii = "ply\nformat ascii 1.0\nelement vertex " + std::to_string(s->points.size()) +
                      "\nproperty float x\nproperty float y\nproperty float z\nend_header\n";
  for (const auto& p : s->points) {
    char buf[96];
    std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g\n", p.x(), p.y(), p.z());
    ascii += buf;
  }
  auto t = LoadPointCloud(ascii, "ascii");
  ASSERT_TRUE(t.ok()) << t.status();
  ASSERT_EQ(t->points.size(), s->points.size());
  int agree = 0;
  for (size_t i = 0; i < t->points.size(); ++i) {
    EXPECT_EQ(t->points[i], s->points[i]);
    EXPECT_GE(t->normals[i].dot(-t->points[i]), 0);
    agree += t->normals[i].dot(s->normals[i]) > 0.94f;
  }
  EXPECT_GT(agree, 0.9 * t->points.size());
}

TEST(PlyWriterTest, RoundTripsThroughTheMeshReader) {
  mesh::TriangleMesh m;
  m.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1.5f}};
  m.faces = {{0, 2, 1}, {0, 1, 3}, {1, 2, 3}, {0, 3, 2}};
  for (bool ascii : {false, true}) {
    auto back = mesh::LoadMeshFromMemory(mesh::ToPlyString(m, ascii), "t.ply");
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->vertices, m.vertices);
    EXPECT_EQ(back->faces, m.faces);
  }
}

// Six noisy depth views of a sphere of radius 0.3, integrated with their true poses: the
// zero set is a closed manifold whose vertices lie on the sphere within half a voxel.
TEST(TsdfTest, SphereScansGiveASphere) {
  const double radius = 0.3, voxel = 0.01;
  const Eigen::Vector3d centre(0.05, -0.02, 0.03);
  std::vector<Scan> scans;
  const Eigen::Vector3d dirs[6] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0.1}, {0, -1, 0.1}, {0, 0.1, 1}, {0.1, 0, -1}};
  for (int i = 0; i < 6; ++i) {
    const Eigen::Matrix4d pose = LookAtOrigin(dirs[i], 1.2);
    scans.push_back(SphereScan(pose, centre, radius, 0.0005, i, "sphere" + std::to_string(i)));
    scans.back().initial_pose = pose;
  }
  std::vector<TsdfView> views;
  for (const auto& s : scans) views.push_back({&*s.depth, *s.initial_pose});
  TsdfOptions opt;
  opt.voxel = voxel;
  opt.truncation = 2 * voxel;
  auto grid = IntegrateTsdf(views, centre.array() - radius, centre.array() + radius, opt);
  ASSERT_TRUE(grid.ok()) << grid.status();
  auto extracted = ExtractTsdfSurface(*grid);
  ASSERT_TRUE(extracted.ok()) << extracted.status();
  mesh::TriangleMesh m = std::move(*extracted);
  ASSERT_GT(m.faces.size(), 1000u);
  // Specks of space that no view saw (just outside the sphere where every view grazes it)
  // are dropped as the pipeline does; they are a tiny part of the surface.
  const size_t before = m.faces.size();
  KeepLargeComponents(&m, 0.01);
  EXPECT_GT(m.faces.size(), 0.98 * before);
  const MeshCheck c = CheckMesh(m, true);
  EXPECT_TRUE(c.closed);
  EXPECT_TRUE(c.manifold);
  EXPECT_FALSE(c.self_intersects);
  EXPECT_EQ(c.components, 1);
  double max_err = 0, volume = 0;
  for (const auto& v : m.vertices) {
    max_err = std::max(max_err, std::abs((Eigen::Vector3d(v[0], v[1], v[2]) - centre).norm() - radius));
  }
  for (const auto& f : m.faces) {
    const Eigen::Vector3d a(m.vertices[f[0]][0], m.vertices[f[0]][1], m.vertices[f[0]][2]);
    const Eigen::Vector3d b(m.vertices[f[1]][0], m.vertices[f[1]][1], m.vertices[f[1]][2]);
    const Eigen::Vector3d d(m.vertices[f[2]][0], m.vertices[f[2]][1], m.vertices[f[2]][2]);
    volume += a.dot(b.cross(d)) / 6;
  }
  // Linear interpolation of a clamped distance on a 0.01 grid: within half a voxel.
  EXPECT_LT(max_err, 0.5 * voxel);
  // Outward orientation (positive volume) and the sphere's volume within 3 %.
  EXPECT_NEAR(volume, 4.0 / 3 * M_PI * std::pow(radius, 3), 0.03 * 4.0 / 3 * M_PI * std::pow(radius, 3));
}

// Oriented points on a sphere (Fibonacci lattice, ~1 point per spacing^2), optionally
// without the cap above `cap_z` (a hole in the data that Poisson must close).
void SpherePoints(const Eigen::Vector3d& centre, double radius, double spacing, double cap_z,
                  std::vector<Eigen::Vector3f>* points, std::vector<Eigen::Vector3f>* normals) {
  const int n = int(4 * M_PI * radius * radius / (spacing * spacing));
  const double golden = M_PI * (3 - std::sqrt(5.0));
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n, r = std::sqrt(1 - z * z);
    const Eigen::Vector3d d(r * std::cos(golden * i), r * std::sin(golden * i), z);
    if (d.z() > cap_z) continue;
    points->push_back((centre + radius * d).cast<float>());
    normals->push_back(d.cast<float>());
  }
}

TEST(PoissonTest, SpherePointsGiveAClosedSphereOnEveryRun) {
  const double radius = 0.3, spacing = 0.01;
  const Eigen::Vector3d centre(0.05, -0.02, 0.03);
  std::vector<Eigen::Vector3f> points, normals;
  SpherePoints(centre, radius, spacing, 2.0, &points, &normals);
  auto first = PoissonReconstruct(points, normals, 1.25 * spacing);
  ASSERT_TRUE(first.ok()) << first.status();
  mesh::TriangleMesh m = std::move(*first);
  ASSERT_GT(m.faces.size(), 5000u);
  const MeshCheck c = CheckMesh(m, true);
  EXPECT_TRUE(c.closed);
  EXPECT_TRUE(c.manifold);
  EXPECT_FALSE(c.self_intersects);
  EXPECT_EQ(c.components, 1);
  double max_err = 0, sum_err = 0;
  for (const auto& v : m.vertices) {
    const double e = std::abs((Eigen::Vector3d(v[0], v[1], v[2]) - centre).norm() - radius);
    max_err = std::max(max_err, e);
    sum_err += e;
  }
  // The zero set passes through the points (median 0 there). Between them it follows the
  // function's linear pieces on the Delaunay cells of the points: within half a spacing,
  // as the TSDF's surface is within half a voxel, and a tenth of it on average.
  EXPECT_LT(max_err, 0.5 * spacing);
  EXPECT_LT(sum_err / m.vertices.size(), 0.1 * spacing);
  const double ball = 4.0 / 3 * M_PI * std::pow(radius, 3);
  EXPECT_NEAR(mesh::SignedVolume(m), ball, 0.01 * ball);  // outward and the right size
  // The same input gives the same mesh.
  auto second = PoissonReconstruct(points, normals, 1.25 * spacing);
  ASSERT_TRUE(second.ok()) << second.status();
  EXPECT_EQ(second->faces, m.faces);
  EXPECT_EQ(second->vertices, m.vertices);
}

// Without the points above z = 0.7 r, the zero set leaves the band seeded around the points
// (it closes the hole well away from any point); the band grows after it, so the output is
// still closed, and it still covers the points.
TEST(PoissonTest, HoleInTheDataIsClosed) {
  const double radius = 0.3, spacing = 0.01;
  const Eigen::Vector3d centre(0.05, -0.02, 0.03);
  std::vector<Eigen::Vector3f> points, normals;
  SpherePoints(centre, radius, spacing, 0.7, &points, &normals);
  auto r = PoissonReconstruct(points, normals, 1.25 * spacing);
  ASSERT_TRUE(r.ok()) << r.status();
  mesh::TriangleMesh m = std::move(*r);
  KeepLargeComponents(&m, 0.01);
  const MeshCheck c = CheckMesh(m, true);
  EXPECT_TRUE(c.closed);
  EXPECT_TRUE(c.manifold);
  EXPECT_FALSE(c.self_intersects);
  EXPECT_EQ(c.components, 1);
  double top = -1e9, max_err_below = 0;
  for (const auto& v : m.vertices) {
    const Eigen::Vector3d p = Eigen::Vector3d(v[0], v[1], v[2]) - centre;
    top = std::max(top, p.z());
    if (p.z() < 0.5 * radius) max_err_below = std::max(max_err_below, std::abs(p.norm() - radius));
  }
  // The cap is closed: the surface rises above the last points (z = 0.7 r) ...
  EXPECT_GT(top, 0.75 * radius);
  // ... and away from the hole it stays on the sphere.
  EXPECT_LT(max_err_below, 0.5 * spacing);
  EXPECT_GT(mesh::SignedVolume(m), 0);
}

// The whole pipeline on all 12 armadillo scans (coarser voxel to keep the test quick):
// every pose near the ground truth, a closed manifold near gt.ply.
void ExpectArmadilloWithinBounds(Method method) {
  auto scans = LoadScanDirectory(ArmadilloDir());
  ASSERT_TRUE(scans.ok()) << scans.status();
  ReconstructOptions opt;
  opt.method = method;
  opt.voxel_size = 0.006;
  // The benchmark checks the TSDF's full-resolution output; Poisson's output is small.
  opt.check_self_intersections = method == Method::kPoisson;
  auto r = Reconstruct(*scans, opt);
  ASSERT_TRUE(r.ok()) << r.status();
  const auto gt = GroundTruthPoses();
  ASSERT_EQ(r->scans.size(), gt.size());
  const Eigen::Matrix4d align = gt[0] * r->scans[0].pose.inverse();
  for (size_t i = 0; i < gt.size(); ++i) {
    const Eigen::Matrix4d est = align * r->scans[i].pose;
    // Targets are 0.05 degrees / 0.001; the test allows twice that.
    EXPECT_LT(RotationErrorDeg(est, gt[i]), 0.1) << r->scans[i].name;
    EXPECT_LT(TranslationError(est, gt[i]), 0.002) << r->scans[i].name;
    EXPECT_GE(r->scans[i].pairs, 2) << r->scans[i].name;
  }
  EXPECT_FALSE(r->low_confidence);
  EXPECT_TRUE(r->check.closed);
  EXPECT_TRUE(r->check.manifold);
  if (method == Method::kPoisson) {
    EXPECT_TRUE(r->check.self_intersection_checked);
    EXPECT_FALSE(r->check.self_intersects);
    EXPECT_EQ(r->check.components, 1);
  }
  int edges = 0;
  for (const auto& p : r->pairs) edges += p.in_graph;
  EXPECT_GE(edges, 12);  // more than a spanning tree: loops close
  mesh::TriangleMesh aligned = r->mesh;
  mesh::Transform({float(align(0, 0)), float(align(0, 1)), float(align(0, 2)), float(align(1, 0)),
                   float(align(1, 1)), float(align(1, 2)), float(align(2, 0)), float(align(2, 1)),
                   float(align(2, 2))},
                  {float(align(0, 3)), float(align(1, 3)), float(align(2, 3))}, &aligned);
  auto gt_mesh = mesh::LoadMeshFile(ArmadilloDir() + "/gt.ply");
  ASSERT_TRUE(gt_mesh.ok()) << gt_mesh.status();
  auto d = MeasureSurfaceDistance(aligned, *gt_mesh, 20000);
  ASSERT_TRUE(d.ok()) << d.status();
  EXPECT_LT(d->chamfer, 0.0012);  // target 0.0006 at full resolution; voxel 0.006 here
}

TEST(ReconstructTest, ArmadilloMeetsPoseAndDistanceBounds) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  ExpectArmadilloWithinBounds(Method::kTsdf);
}

TEST(ReconstructTest, ArmadilloPoissonMeetsPoseAndDistanceBounds) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  ExpectArmadilloWithinBounds(Method::kPoisson);
}

TEST(ReconstructTest, SingleScanIsFlaggedLowConfidence) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  auto s = LoadDepthScan(ReadFile(ArmadilloDir() + "/depth_03.png"), ArmadilloIntrinsics(), "only");
  ASSERT_TRUE(s.ok()) << s.status();
  ReconstructOptions opt;
  opt.voxel_size = 0.008;
  auto r = Reconstruct({*s}, opt);
  ASSERT_TRUE(r.ok()) << r.status();
  EXPECT_TRUE(r->low_confidence);
  ASSERT_FALSE(r->warnings.empty());
  EXPECT_NE(r->warnings[0].find("single scan"), std::string::npos);
  EXPECT_TRUE(r->check.closed);
}

// A sphere's scan among armadillo scans overlaps nothing: refused, naming it.
TEST(ReconstructTest, ScanOfAnotherObjectIsRefusedByName) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  std::vector<Scan> scans;
  for (int i : {0, 1}) {
    char f[32];
    std::snprintf(f, sizeof(f), "/depth_%02d.png", i);
    auto s = LoadDepthScan(ReadFile(ArmadilloDir() + f), ArmadilloIntrinsics(), f + 1);
    ASSERT_TRUE(s.ok()) << s.status();
    scans.push_back(*s);
  }
  scans.push_back(SphereScan(Eigen::Matrix4d::Identity(), {0, 0, 1.2}, 0.25, 0.0005, 1, "ball"));
  scans.back().depth.reset();  // a bare point cloud
  ReconstructOptions opt;
  opt.voxel_size = 0.008;
  auto r = Reconstruct(scans, opt);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), absl::StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("'ball'"), std::string::npos) << r.status();
  EXPECT_EQ(r.status().message().find("depth_00"), std::string::npos) << r.status();
}

TEST(ReconstructTest, NanPointsAreDroppedWithAWarning) {
  if (!HaveArmadillo()) GTEST_SKIP() << "no shared scans";
  std::vector<Scan> scans;
  for (int i : {0, 1}) {
    char f[32];
    std::snprintf(f, sizeof(f), "/scan_%02d.ply", i);
    auto s = LoadPointCloud(ReadFile(ArmadilloDir() + f), f + 1);
    ASSERT_TRUE(s.ok()) << s.status();
    scans.push_back(*s);
  }
  for (size_t i = 0; i < scans[1].points.size(); i += 50) scans[1].points[i].x() = NAN;
  ReconstructOptions opt;
  opt.voxel_size = 0.008;
  opt.check_self_intersections = false;
  auto r = Reconstruct(scans, opt);
  ASSERT_TRUE(r.ok()) << r.status();
  bool warned = false;
  for (const auto& w : r->warnings) warned |= w.find("non-finite") != std::string::npos;
  EXPECT_TRUE(warned);
  const auto gt = GroundTruthPoses();
  const Eigen::Matrix4d rel = r->scans[0].pose.inverse() * r->scans[1].pose;
  EXPECT_LT(RotationErrorDeg(rel, gt[0].inverse() * gt[1]), 0.1);
  EXPECT_TRUE(r->check.closed);
}

TEST(BadInputTest, ClearErrors) {
  EXPECT_EQ(Reconstruct({}, {}).status().code(), absl::StatusCode::kInvalidArgument);
  Scan nan_scan;
  nan_scan.name = "nan";
  nan_scan.points.assign(500, Eigen::Vector3f(NAN, 0, 1));
  auto r = Reconstruct({nan_scan}, {});
  EXPECT_EQ(r.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("'nan'"), std::string::npos);
  Scan mismatched;
  mismatched.name = "mm";
  mismatched.points.assign(500, Eigen::Vector3f(0, 0, 1));
  mismatched.normals.assign(3, Eigen::Vector3f(0, 0, -1));
  EXPECT_EQ(Reconstruct({mismatched}, {}).status().code(), absl::StatusCode::kInvalidArgument);
  Scan bad_depth = SphereScan(Eigen::Matrix4d::Identity(), {0, 0, 1}, 0.2, 0, 1, "bd");
  bad_depth.depth->depth.resize(10);
  EXPECT_EQ(Reconstruct({bad_depth}, {}).status().code(), absl::StatusCode::kInvalidArgument);
  ReconstructOptions bad_opt;
  bad_opt.voxel_size = NAN;
  EXPECT_EQ(Reconstruct({bad_depth}, bad_opt).status().code(), absl::StatusCode::kInvalidArgument);

  // Depth images: zero depth, wrong intrinsics, mismatched size, not a PNG, 8-bit.
  cv::Mat zero(240, 320, CV_16UC1, cv::Scalar(0));
  std::vector<uchar> png;
  cv::imencode(".png", zero, png);
  const std::string zero_png(png.begin(), png.end());
  auto z = LoadDepthScan(zero_png, ArmadilloIntrinsics(), "zero");
  EXPECT_EQ(z.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(z.status().message().find("no pixel"), std::string::npos) << z.status();
  Intrinsics k = ArmadilloIntrinsics();
  k.fx = 0;
  EXPECT_EQ(LoadDepthScan(zero_png, k, "fx").status().code(), absl::StatusCode::kInvalidArgument);
  k = ArmadilloIntrinsics();
  k.width = 640;
  k.height = 480;
  auto sz = LoadDepthScan(zero_png, k, "size");
  EXPECT_EQ(sz.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(sz.status().message().find("320x240"), std::string::npos) << sz.status();
  EXPECT_EQ(LoadDepthScan("not a png", ArmadilloIntrinsics(), "junk").status().code(),
            absl::StatusCode::kInvalidArgument);
  cv::Mat eight(240, 320, CV_8UC1, cv::Scalar(7));
  cv::imencode(".png", eight, png);
  EXPECT_EQ(LoadDepthScan(std::string(png.begin(), png.end()), ArmadilloIntrinsics(), "8bit").status().code(),
            absl::StatusCode::kInvalidArgument);

  // PLY clouds: garbage, truncated binary, all-NaN, a huge declared count.
  EXPECT_EQ(LoadPointCloud("hello", "g").status().code(), absl::StatusCode::kInvalidArgument);
  const std::string head =
      "ply\nformat binary_little_endian 1.0\nelement vertex 1000\nproperty float x\n"
      "property float y\nproperty float z\nend_header\n";
  EXPECT_EQ(LoadPointCloud(head + std::string(100, '\0'), "t").status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadPointCloud("ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                           "property float z\nend_header\nnan 0 0\n0 nan 1\n",
                           "n")
                .status()
                .code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(LoadPointCloud("ply\nformat ascii 1.0\nelement vertex 99999999999\nproperty float x\n"
                           "property float y\nproperty float z\nend_header\n",
                           "huge")
                .status()
                .code(),
            absl::StatusCode::kResourceExhausted);
  EXPECT_EQ(LoadScanDirectory("/nonexistent/lightbone").status().code(), absl::StatusCode::kNotFound);
}

}  // namespace
}  // namespace lightbone::reconstruct
