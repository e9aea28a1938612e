// Tests of the depth-view statistics of the offline studies (tests/bench/lfd/depth_views.h)
// on CGAL meshes: known values on the cube, the frames of the stored descriptor, the
// antipode-symmetric variant, and the experiment record.
#include "tests/bench/lfd/depth_views.h"

#include <cmath>
#include <string>
#include <vector>

#include "common/lfd/cameras.h"
#include "common/lfd/features.h"
#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::lfd::bench {
namespace {

mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

// CGAL's cube is axis-aligned; normalized into the unit sphere its corners are at distance
// 1. Seen along an axis: one face at constant depth (1 + 1/sqrt 3) / 2. Along a diagonal:
// three faces spanning depths 1 (the nearest corner), 2/3 and 1/3, mean 2/3. No pixel:
// both 0.
TEST(DepthStats, CubeFacesAndDiagonal) {
  mesh::TriangleMesh cube = Load("cube.off");
  ASSERT_TRUE(mesh::NormalizeToUnitSphere(&cube).ok());
  const float d = 1.f / std::sqrt(3.f);
  const std::vector<mesh::Vec3> dirs = {{0, 0, 1}, {0, 0, -1}, {1, 0, 0}, {d, d, d}};
  std::vector<float> mean(dirs.size()), sd(dirs.size());
  DepthStats(cube, dirs, kImageSize, mean.data(), sd.data(), 1);
  const float face = (1 + d) / 2;
  for (int v = 0; v < 3; ++v) {
    EXPECT_NEAR(mean[v], face, 1e-3) << v;
    EXPECT_NEAR(sd[v], 0, 1e-3) << v;
  }
  EXPECT_NEAR(mean[3], 2.f / 3, 0.01);
  EXPECT_GT(sd[3], 0.05);
  float m0 = -1, s0 = -1;
  DepthStats(mesh::TriangleMesh{}, {{0, 0, 1}}, kImageSize, &m0, &s0, 1);
  EXPECT_EQ(m0, 0);
  EXPECT_EQ(s0, 0);
}

// The statistics follow the frames ExtractDescriptor renders in: under kPrincipalFirst
// light field 0 is the principal-axes one and light fields 1-9 the model frame's; the
// symmetric variant equals the one-sided one for a centrally symmetric cube but not for
// the pig, whose front and back differ.
TEST(DepthViewStats, FramesAndSymmetry) {
  const mesh::TriangleMesh pig = Load("pig.off");
  auto first = DepthViewStats(pig, ViewFrame::kPrincipalFirst, 0);
  auto pca = DepthViewStats(pig, ViewFrame::kPrincipalAxes, 0);
  auto own = DepthViewStats(pig, ViewFrame::kModel, 0);
  ASSERT_TRUE(first.ok() && pca.ok() && own.ok());
  ASSERT_EQ(first->size(), 2u * kImages);
  for (int i = 0; i < 2 * kImages; ++i) {
    EXPECT_EQ((*first)[i], i < 2 * kViews ? (*pca)[i] : (*own)[i]) << i;
    if (i % 2 == 0) {
      EXPECT_GT((*first)[i], 0.f) << i;  // every view sees the pig
    }
  }
  auto turned = DepthViewStats(pig, ViewFrame::kPrincipalFirst, 3);
  ASSERT_TRUE(turned.ok());
  EXPECT_NE(*turned, *first);
  EXPECT_FALSE(DepthViewStats(pig, ViewFrame::kPrincipalFirst, -1).ok());
  EXPECT_FALSE(DepthViewStats(mesh::TriangleMesh{}, ViewFrame::kModel, 0).ok());

  auto sym = DepthViewStats(pig, ViewFrame::kModel, 0, /*symmetric=*/true);
  ASSERT_TRUE(sym.ok());
  int differ = 0;
  for (int i = 0; i < 2 * kImages; ++i) differ += std::fabs((*sym)[i] - (*own)[i]) > 1e-3;
  EXPECT_GT(differ, kImages / 2);
  const mesh::TriangleMesh cube = Load("cube.off");
  auto cube_one = DepthViewStats(cube, ViewFrame::kModel, 0);
  auto cube_sym = DepthViewStats(cube, ViewFrame::kModel, 0, true);
  ASSERT_TRUE(cube_one.ok() && cube_sym.ok());
  for (int i = 0; i < 2 * kImages; ++i) EXPECT_NEAR((*cube_sym)[i], (*cube_one)[i], 2e-3) << i;
}

// The experiment record: coefficients scaled and rounded, depth quantized into bytes 45
// and 46 on the given scales, byte 47 zero.
TEST(WithDepth, RecordBytes) {
  DescriptorBytes record(kDescriptorBytes, 0);
  for (int im = 0; im < kImages; ++im)
    for (int c = 0; c < kCoefficients; ++c) record[im * kImageStride + c] = 10;
  std::vector<float> stats(2 * kImages, 0.f);
  stats[0] = 0.5f;   // image 0 mean: the scale -> 255
  stats[1] = 0.05f;  // image 0 sd: half the scale -> 128
  stats[2] = 2.0f;   // image 1 mean above the scale: saturates
  const DescriptorBytes out = WithDepth(record, stats, {0.5f, 0.1f}, 0.25f);
  ASSERT_EQ(out.size(), kDescriptorBytes);
  EXPECT_EQ(out[0], 3);  // lround(10 * 0.25) = 3 (2.5 rounds away from zero)
  EXPECT_EQ(out[kCoefficients], 255);
  EXPECT_EQ(out[kCoefficients + 1], 128);
  EXPECT_EQ(out[kCoefficients + 2], 0);
  EXPECT_EQ(out[kImageStride + kCoefficients], 255);
  EXPECT_EQ(out[kImageStride + kCoefficients + 1], 0);
}

}  // namespace
}  // namespace lightbone::lfd::bench
