// Silhouette edges and their image (common/meshopt/silhouette.h).
#include "common/meshopt/silhouette.h"

#include <map>
#include <set>

#include <Eigen/Geometry>
#include <opencv2/imgcodecs.hpp>

#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/unit/surface_features/shapes.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::meshopt {
namespace {

mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

TEST(SilhouetteTest, ClosedMeshSilhouettesAreClosedCurves) {
  // On a closed manifold the silhouette edges bound the front-facing region: every vertex
  // touches an even number of them. Seen from the opposite side the set is the same.
  for (const char* name : {"cow.off", "hand.off", "elephant.off"}) {
    const mesh::TriangleMesh m = Load(name);
    for (const Eigen::Vector3d& dir :
         {Eigen::Vector3d(0, 0, 1), Eigen::Vector3d(1, 2, -0.5), Eigen::Vector3d(-1, 0, 0)}) {
      absl::StatusOr<SilhouetteEdges> s = ComputeSilhouetteEdges(m, dir);
      ASSERT_TRUE(s.ok()) << s.status();
      EXPECT_GT(s->edges.size(), 20u) << name;
      EXPECT_EQ(s->boundary_edges, 0u) << name;
      std::map<uint32_t, int> degree;
      for (const auto& e : s->edges) {
        EXPECT_LT(e[0], e[1]);
        ++degree[e[0]];
        ++degree[e[1]];
      }
      for (const auto& [v, d] : degree) EXPECT_EQ(d % 2, 0) << name << " vertex " << v;
      absl::StatusOr<SilhouetteEdges> back = ComputeSilhouetteEdges(m, -3.0 * dir);
      ASSERT_TRUE(back.ok());
      EXPECT_EQ(back->edges, s->edges) << name;
    }
  }
}

TEST(SilhouetteTest, SphereSilhouetteIsAGreatCircle) {
  const mesh::TriangleMesh m = test_shapes::Sphere(1.0, 4);  // edges ~ 0.065
  // A generic direction (no face exactly edge-on).
  const Eigen::Vector3d view = Eigen::Vector3d(0.3, -0.2, 1.0).normalized();
  absl::StatusOr<SilhouetteEdges> s = ComputeSilhouetteEdges(m, view);
  ASSERT_TRUE(s.ok()) << s.status();
  ASSERT_GT(s->edges.size(), 50u);
  double length = 0;
  for (const auto& e : s->edges) {
    const Eigen::Vector3d a(m.vertices[e[0]][0], m.vertices[e[0]][1], m.vertices[e[0]][2]);
    const Eigen::Vector3d b(m.vertices[e[1]][0], m.vertices[e[1]][1], m.vertices[e[1]][2]);
    // Both ends within one edge length of the great circle perpendicular to the view.
    EXPECT_LT(std::abs(a.dot(view)), 0.1);
    EXPECT_LT(std::abs(b.dot(view)), 0.1);
    length += (a - b).norm();
  }
  // A closed zig-zag curve along the circle: at least its circumference.
  EXPECT_GT(length, 2 * M_PI * 0.98);
  EXPECT_LT(length, 2 * M_PI * 1.6);
}

TEST(SilhouetteTest, BoundaryEdgesOfAnOpenMeshAreIncluded) {
  const mesh::TriangleMesh m = Load("pig.off");
  std::map<std::pair<uint32_t, uint32_t>, int> uses;
  for (const mesh::Face& f : m.faces) {
    for (int k = 0; k < 3; ++k) ++uses[std::minmax(f[k], f[(k + 1) % 3])];
  }
  std::set<std::array<uint32_t, 2>> boundary;
  for (const auto& [e, n] : uses) {
    if (n == 1) boundary.insert({e.first, e.second});
  }
  ASSERT_GT(boundary.size(), 0u);
  absl::StatusOr<SilhouetteEdges> s = ComputeSilhouetteEdges(m, Eigen::Vector3d(0, 1, 0));
  ASSERT_TRUE(s.ok()) << s.status();
  EXPECT_EQ(s->boundary_edges, boundary.size());
  const std::set<std::array<uint32_t, 2>> got(s->edges.begin(), s->edges.end());
  for (const auto& e : boundary) EXPECT_TRUE(got.count(e));
}

TEST(SilhouetteTest, RenderedImageShowsTheOutline) {
  const mesh::TriangleMesh m = Load("cow.off");
  absl::StatusOr<std::string> png = RenderSilhouettePng(m, Eigen::Vector3d(0, 0, -1), 256);
  ASSERT_TRUE(png.ok()) << png.status();
  const std::vector<uchar> bytes(png->begin(), png->end());
  const cv::Mat img = cv::imdecode(bytes, cv::IMREAD_GRAYSCALE);
  ASSERT_EQ(img.rows, 256);
  ASSERT_EQ(img.cols, 256);
  EXPECT_EQ(img.at<uchar>(0, 0), 255);  // background
  int dark = 0, grey = 0;
  for (int y = 0; y < img.rows; ++y) {
    for (int x = 0; x < img.cols; ++x) {
      const int v = img.at<uchar>(y, x);
      dark += v < 60;
      grey += v >= 100 && v < 250;
    }
  }
  EXPECT_GT(dark, 200);   // silhouette lines
  EXPECT_GT(grey, 5000);  // the shaded body
}

TEST(SilhouetteTest, BadInput) {
  const mesh::TriangleMesh m = test_shapes::Sphere(1.0, 1);
  EXPECT_EQ(ComputeSilhouetteEdges(m, Eigen::Vector3d::Zero()).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ComputeSilhouetteEdges(m, Eigen::Vector3d(NAN, 0, 1)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ComputeSilhouetteEdges(mesh::TriangleMesh(), Eigen::Vector3d(0, 0, 1)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RenderSilhouettePng(m, Eigen::Vector3d(0, 0, 1), 8).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RenderSilhouettePng(m, Eigen::Vector3d(0, 0, 1), 100000).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lightbone::meshopt
