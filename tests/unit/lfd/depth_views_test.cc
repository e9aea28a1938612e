// Tests of the depth-view statistics of the offline studies (tests/bench/lfd/depth_views.h)
// on CGAL meshes: known values on the cube, the frames of the stored descriptor, the
// antipode-symmetric variant, and the experiment record.
#include "tests/bench/lfd/depth_views.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "common/lfd/cameras.h"
#include "common/lfd/depth.h"
#include "common/lfd/features.h"
#include "common/render/renderer.h"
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

// The descriptor's depth statistics come from the silhouettes' own pass (the scan
// converter keeps a z-buffer of the faces it draws: the front faces of a closed mesh).
// They must equal this separate reference rasterizer's within quantization. The two
// draw on the same pixel grid except in the views with 0.9 < |d.y| <= 0.99, where the
// reference turns its image axes differently (its "up" is world +Z there, the
// silhouettes' is +Y): there the standard deviation can move by a few units. Elsewhere
// they differ only by the fixed-point corners and edge pixels. Measured on all 138 CGAL
// meshes (LIGHTBONE_DEPTH_ALL_MESHES=1 checks every mesh of data/cgal/meshes instead of
// the list; about a minute): on the same grid 25,391 of 25,392 bytes within one unit, the
// other 4 units apart (the sd of one view of quads_to_stitch.off, an open mesh of
// unstitched patches whose seams the two rasterizers cover differently); on the turned
// grid 2,172 of 2,208 within one unit, at most 6 apart (sd).
TEST(DepthViewStats, SamePassEqualsReferenceWithinQuantization) {
  auto renderer = render::ThreadRenderer();
  ASSERT_TRUE(renderer.ok()) << renderer.status();
  std::vector<std::string> names = {"pig.off",      "camel.off",   "elephant.off", "man.off",
                                    "cube.off",     "bunny00.off", "dino.off",     "fandisk.off",
                                    "knot1.off",    "hand.off",    "mushroom.off", "cactus.off",
                                    "open_cube.off", "tripod.off", "anchor.off",   "spool.off"};
  const bool all = std::getenv("LIGHTBONE_DEPTH_ALL_MESHES") != nullptr;
  if (all) {
    names.clear();
    const std::filesystem::path dir =
        std::filesystem::path(lightbone::testing::CgalMesh("pig.off")).parent_path();
    for (const auto& e : std::filesystem::directory_iterator(dir)) {
      if (e.path().extension() == ".off") names.push_back(e.path().filename().string());
    }
    std::sort(names.begin(), names.end());
  }
  const std::vector<mesh::Vec3> dirs = internal::ViewDirections(0, 0, kLightFields);
  const float* scales = internal::StoredDepthScales();
  // [0]: views on the same pixel grid, [1]: views whose grid the reference turns.
  int64_t total[2] = {0, 0}, within1[2] = {0, 0}, worst[2] = {0, 0};
  int meshes = 0;
  for (const std::string& name : names) {
    auto m = mesh::LoadMeshFile(lightbone::testing::CgalMesh(name));
    if (!m.ok()) {
      ASSERT_TRUE(all) << name << ": " << m.status();  // the list must load
      continue;
    }
    std::vector<float> same_pass;
    auto images = internal::RenderModelViews(*m, *renderer, 0, {}, &same_pass);
    auto reference = DepthViewStats(*m, ViewFrame::kPrincipalFirst, 0);
    ASSERT_EQ(images.ok(), reference.ok()) << name;
    if (!images.ok()) continue;
    ASSERT_EQ(same_pass.size(), 2u * kImages) << name;
    for (int i = 0; i < 2 * kImages; ++i) {
      const float y = std::fabs(dirs[i / 2][1]);
      const int turned = (y > 0.9f && y <= 0.99f) ? 1 : 0;
      const int a = internal::Quantize(same_pass[i], scales[i % 2]);
      const int b = internal::Quantize((*reference)[i], scales[i % 2]);
      const int64_t diff = std::abs(a - b);
      if (diff > 1) {
        std::printf("%-28s image %2d %-4s %.4f, reference %.4f (%s grid)\n", name.c_str(), i / 2,
                    i % 2 ? "sd" : "mean", same_pass[i], (*reference)[i],
                    turned ? "turned" : "same");
      }
      ++total[turned];
      within1[turned] += diff <= 1;
      worst[turned] = std::max(worst[turned], diff);
    }
    ++meshes;
  }
  for (int t = 0; t < 2; ++t) {
    std::printf("%d meshes, %s grid: %lld of %lld depth bytes within 1 unit, largest %lld\n",
                meshes, t ? "turned" : "same", static_cast<long long>(within1[t]),
                static_cast<long long>(total[t]), static_cast<long long>(worst[t]));
  }
  EXPECT_GT(total[1], 0);
  EXPECT_LE(worst[0], 4);
  EXPECT_GE(within1[0] * 1000, total[0] * 999);
  EXPECT_LE(worst[1], 8);
  EXPECT_GE(within1[1] * 100, total[1] * 90);
}

}  // namespace
}  // namespace lightbone::lfd::bench
