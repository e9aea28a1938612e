#include "common/skeleton/export.h"

#include <regex>
#include <set>
#include <sstream>
#include <string>

#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "gtest/gtest.h"
#include "tests/unit/skeleton/skeleton_test_util.h"

namespace lightbone::skeleton {
namespace {

// A Y-shaped skeleton with a loop: 0 joint, 1-2 ends, 3-4-5 a triangle through 0.
Skeleton Sample() {
  Skeleton s;
  s.method = "test";
  auto node = [&](double x, double y, double z, double r) {
    SkeletonNode n;
    n.position = {x, y, z};
    n.radius = r;
    s.nodes.push_back(n);
  };
  node(0, 0, 0, 0.3);
  node(1, 0, 0, 0.1);
  node(-1, 0.2, 0, 0.1);
  node(0, 1, 0, 0.2);
  node(0.5, 1.5, 0, 0.2);
  auto edge = [&](int a, int b, int interior) {
    SkeletonEdge e{a, b, {}};
    e.polyline.push_back(s.nodes[a].position);
    for (int k = 1; k <= interior; ++k) {
      const double t = double(k) / (interior + 1);
      e.polyline.push_back((1 - t) * s.nodes[a].position + t * s.nodes[b].position +
                           Eigen::Vector3d(0, 0, 0.05));
    }
    e.polyline.push_back(s.nodes[b].position);
    s.edges.push_back(e);
  };
  edge(0, 1, 3);
  edge(0, 2, 0);
  edge(0, 3, 10);
  edge(3, 4, 2);
  edge(4, 0, 1);  // closes the cycle 0-3-4
  AssignNodeTypes(&s);
  return s;
}

TEST(SkeletonExport, NodeTypesFollowDegrees) {
  const Skeleton s = Sample();
  EXPECT_EQ(s.nodes[0].type, NodeType::kJoint);
  EXPECT_EQ(s.nodes[1].type, NodeType::kEnd);
  EXPECT_EQ(s.nodes[3].type, NodeType::kConnection);
}

TEST(SkeletonExport, JsonParsesBack) {
  const Skeleton s = Sample();
  const nlohmann::json j = nlohmann::json::parse(SkeletonToJson(s));
  EXPECT_EQ(j["method"], "test");
  ASSERT_EQ(j["nodes"].size(), s.nodes.size());
  ASSERT_EQ(j["edges"].size(), s.edges.size());
  for (size_t i = 0; i < s.nodes.size(); ++i) {
    EXPECT_EQ(j["nodes"][i]["type"], NodeTypeName(s.nodes[i].type));
    EXPECT_DOUBLE_EQ(j["nodes"][i]["radius"].get<double>(), s.nodes[i].radius);
    for (int k = 0; k < 3; ++k) {
      EXPECT_DOUBLE_EQ(j["nodes"][i]["position"][k].get<double>(), s.nodes[i].position[k]);
    }
  }
  for (size_t i = 0; i < s.edges.size(); ++i) {
    EXPECT_EQ(j["edges"][i]["a"], s.edges[i].a);
    EXPECT_EQ(j["edges"][i]["b"], s.edges[i].b);
    ASSERT_EQ(j["edges"][i]["polyline"].size(), s.edges[i].polyline.size());
    EXPECT_DOUBLE_EQ(j["edges"][i]["polyline"][1][2].get<double>(), s.edges[i].polyline[1].z());
  }
}

TEST(SkeletonExport, ObjCountsAndLines) {
  const Skeleton s = Sample();
  std::istringstream in(SkeletonToObj(s));
  std::string line;
  std::vector<Eigen::Vector3d> v;
  std::vector<std::vector<int>> l;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string tag;
    ls >> tag;
    if (tag == "v") {
      Eigen::Vector3d p;
      ls >> p.x() >> p.y() >> p.z();
      v.push_back(p);
    } else if (tag == "l") {
      std::vector<int> idx;
      int k;
      while (ls >> k) idx.push_back(k);
      l.push_back(idx);
    }
  }
  size_t interior = 0;
  for (const SkeletonEdge& e : s.edges) interior += e.polyline.size() - 2;
  EXPECT_EQ(v.size(), s.nodes.size() + interior);
  ASSERT_EQ(l.size(), s.edges.size());
  for (size_t i = 0; i < s.edges.size(); ++i) {
    ASSERT_EQ(l[i].size(), s.edges[i].polyline.size());
    EXPECT_EQ(l[i].front(), s.edges[i].a + 1);
    EXPECT_EQ(l[i].back(), s.edges[i].b + 1);
    for (size_t k = 0; k < l[i].size(); ++k) {
      ASSERT_GE(l[i][k], 1);
      ASSERT_LE(l[i][k], static_cast<int>(v.size()));
      EXPECT_LT((v[l[i][k] - 1] - s.edges[i].polyline[k]).norm(), 1e-6);
    }
  }
}

TEST(SkeletonExport, MayaAsciiJointHierarchy) {
  const Skeleton s = Sample();
  const std::string ma = SkeletonToMayaAscii(s);
  EXPECT_EQ(ma.rfind("//Maya ASCII", 0), 0u);
  EXPECT_NE(ma.find("requires maya"), std::string::npos);
  // Every joint is created once; every parent exists before its child; a world position
  // accumulated down the hierarchy gives back each node's position.
  std::regex create(R"re(createNode joint -n "([^"]+)"(?: -p "([^"]+)")?;\n\tsetAttr ".t" -type "double3" (\S+) (\S+) (\S+) ;)re");
  std::map<std::string, Eigen::Vector3d> world;
  int roots = 0;
  for (auto it = std::sregex_iterator(ma.begin(), ma.end(), create); it != std::sregex_iterator(); ++it) {
    const std::string name = (*it)[1], parent = (*it)[2];
    const Eigen::Vector3d t(std::stod((*it)[3]), std::stod((*it)[4]), std::stod((*it)[5]));
    ASSERT_EQ(world.count(name), 0u) << name;
    if (parent.empty()) {
      ++roots;
      world[name] = t;
    } else {
      ASSERT_EQ(world.count(parent), 1u) << parent << " before " << name;
      world[name] = world[parent] + t;
    }
  }
  EXPECT_EQ(roots, 1);  // one connected component
  for (size_t i = 0; i < s.nodes.size(); ++i) {
    const std::string name = std::string(NodeTypeName(s.nodes[i].type)) + "_" + std::to_string(i);
    ASSERT_EQ(world.count(name), 1u) << name;
    EXPECT_LT((world[name] - s.nodes[i].position).norm(), 1e-6) << name;
  }
  // The root is the joint (highest degree); the loop leaves one edge out of the tree.
  EXPECT_NE(ma.find("createNode joint -n \"joint_0\";"), std::string::npos);
  size_t cycles = 0;
  for (size_t p = ma.find("// cycle edge"); p != std::string::npos; p = ma.find("// cycle edge", p + 1)) ++cycles;
  EXPECT_EQ(cycles, 1u);
}

TEST(SkeletonExport, PngShowsMeshAndSkeleton) {
  const mesh::TriangleMesh cyl = testing::Cylinder(0.2f, 2.0f);
  Skeleton s;
  s.method = "axis";
  SkeletonNode a, b;
  a.position = {0, 0, -0.8};
  b.position = {0, 0, 0.8};
  a.radius = b.radius = 0.2;
  s.nodes = {a, b};
  s.edges = {{0, 1, {a.position, b.position}}};
  AssignNodeTypes(&s);
  absl::StatusOr<std::string> png = RenderSkeletonPng(cyl, s, 256);
  ASSERT_TRUE(png.ok()) << png.status();
  const cv::Mat img = cv::imdecode(std::vector<uchar>(png->begin(), png->end()), cv::IMREAD_COLOR);
  ASSERT_EQ(img.cols, 512);
  ASSERT_EQ(img.rows, 256);
  int red = 0, blue = 0, grey = 0;
  for (int y = 0; y < img.rows; ++y)
    for (int x = 0; x < img.cols; ++x) {
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);  // BGR
      if (p[2] > 180 && p[1] < 80 && p[0] < 80) ++red;
      if (p[0] > 160 && p[2] < 60) ++blue;
      if (p[0] < 250 && std::abs(p[0] - p[2]) < 40 && p[1] > 150) ++grey;
    }
  EXPECT_GT(red, 100);   // the axis, in both views
  EXPECT_GT(blue, 20);   // its two end points
  EXPECT_GT(grey, 2000); // the semi-transparent cylinder
}

TEST(SkeletonExport, BadInputIsRejected) {
  Skeleton s = Sample();
  const mesh::TriangleMesh cyl = testing::Cylinder(0.2f, 2.0f);
  EXPECT_TRUE(ValidateSkeleton(s).ok());
  EXPECT_EQ(RenderSkeletonPng(cyl, s, 10).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RenderSkeletonPng(mesh::TriangleMesh{}, s, 256).status().code(),
            absl::StatusCode::kInvalidArgument);
  s.edges[0].b = 99;
  EXPECT_EQ(ValidateSkeleton(s).code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(RenderSkeletonPng(cyl, s, 256).status().code(), absl::StatusCode::kInvalidArgument);
  s = Sample();
  s.nodes[2].position.x() = std::nan("");
  EXPECT_EQ(ValidateSkeleton(s).code(), absl::StatusCode::kInvalidArgument);
  s = Sample();
  s.edges[1].polyline.resize(1);
  EXPECT_EQ(ValidateSkeleton(s).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lightbone::skeleton
