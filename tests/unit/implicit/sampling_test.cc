#include "common/implicit/sampling.h"

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/util/test_data.h"

namespace lightbone::implicit {
namespace {

TEST(SamplingTest, GridMatchesPointEvaluationAndCrossSectionShowsTheSurface) {
  auto sphere = mesh::LoadMeshFile(lightbone::testing::CgalMesh("sphere.off"));
  ASSERT_TRUE(sphere.ok()) << sphere.status();
  auto fit = FitRbf(*sphere, {});
  ASSERT_TRUE(fit.ok()) << fit.status();
  GridOptions go;
  go.resolution = 24;
  auto grid = SampleImplicit(*fit, go);
  ASSERT_TRUE(grid.ok());
  EXPECT_EQ(grid->values.size(), 24u * 24 * 24);
  for (int i : {0, 5, 11, 17, 23})
    EXPECT_NEAR(grid->values[grid->Index(i, 12, 7)], fit->Value(grid->Position(i, 12, 7)), 1e-5);
  // Concentric level sets (the paper's Fig. 2a): on a sphere f depends on the radius only.
  const Eigen::Vector3d c = fit->frame().centre;
  const double r = 0.5 / fit->frame().scale;
  const double f0 = fit->Value(c + Eigen::Vector3d(r, 0, 0));
  for (const Eigen::Vector3d& d : std::vector<Eigen::Vector3d>{Eigen::Vector3d(0, r, 0), Eigen::Vector3d(0, 0, -r),
                                   Eigen::Vector3d(r, r, 0).normalized() * r})
    EXPECT_NEAR(fit->Value(c + d), f0, 0.05 * std::abs(f0));

  CrossSectionOptions cs;
  cs.size = 128;
  auto png = RenderCrossSectionPng(*fit, cs);
  ASSERT_TRUE(png.ok()) << png.status();
  const cv::Mat img = cv::imdecode(cv::Mat(1, static_cast<int>(png->size()), CV_8UC1,
                                           const_cast<char*>(png->data())),
                                   cv::IMREAD_COLOR);
  ASSERT_EQ(img.rows, 128);
  ASSERT_EQ(img.cols, 128);
  // Centre (inside): grey, darker than the corner (outside, pale blue); red surface pixels
  // on the row through the centre.
  const cv::Vec3b centre = img.at<cv::Vec3b>(64, 64), corner = img.at<cv::Vec3b>(2, 2);
  EXPECT_EQ(centre[0], centre[2]);
  EXPECT_LT(centre[1], corner[1]);
  int red = 0;
  for (int x = 0; x < 128; ++x) {
    const cv::Vec3b p = img.at<cv::Vec3b>(64, x);
    red += p[2] == 255 && p[1] == 0 && p[0] == 0;
  }
  EXPECT_GE(red, 2);

  cs.axis = 3;
  EXPECT_EQ(RenderCrossSectionPng(*fit, cs).status().code(), absl::StatusCode::kInvalidArgument);
  go.resolution = 2;
  EXPECT_EQ(SampleImplicit(*fit, go).status().code(), absl::StatusCode::kInvalidArgument);
  go.resolution = 16;
  auto cancelled = SampleImplicit(*fit, go, [](double, std::string_view) { return false; });
  EXPECT_EQ(cancelled.status().code(), absl::StatusCode::kCancelled);
}

}  // namespace
}  // namespace lightbone::implicit
