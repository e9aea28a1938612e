#include "common/render/renderer.h"

#include "common/render/silhouette_raster.h"

#include <cmath>
#include <string>
#include <thread>
#include <vector>

#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "opencv2/core.hpp"
#include "opencv2/imgcodecs.hpp"
#include "opencv2/imgproc.hpp"
#include "tests/util/test_data.h"

namespace lightbone::render {
namespace {

using mesh::TriangleMesh;
using mesh::Vec3;

constexpr int kSize = 256;

TriangleMesh LoadNormalized(const std::string& name) {
  const std::string path = testing::CgalMesh(name);
  EXPECT_TRUE(testing::Exists(path)) << testing::MissingDataHint(path);
  absl::StatusOr<TriangleMesh> m = mesh::LoadMeshFile(path);
  EXPECT_TRUE(m.ok()) << m.status();
  if (!m.ok()) return {};
  EXPECT_TRUE(mesh::NormalizeToUnitSphere(&*m).ok());
  return *std::move(m);
}

Renderer* R() {
  absl::StatusOr<Renderer*> r = ThreadRenderer();
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *r : nullptr;
}

std::vector<uint8_t> Render(const TriangleMesh& m, const std::vector<Vec3>& dirs,
                            int size = kSize, bool osmesa = false) {
  std::vector<uint8_t> out;
  absl::Status s = osmesa ? R()->RenderSilhouettesOsMesa(m, dirs, size, &out)
                          : R()->RenderSilhouettes(m, dirs, size, &out);
  EXPECT_TRUE(s.ok()) << s;
  return out;
}

cv::Mat Image(const std::vector<uint8_t>& all, int index, int size = kSize) {
  return cv::Mat(size, size, CV_8UC1,
                 const_cast<uint8_t*>(all.data()) + size_t(index) * size * size)
      .clone();
}

// Pixel (x, y) of an image whose NDC coordinates are (u, v) in [-1,1], v up.
uint8_t At(const cv::Mat& img, double u, double v) {
  const int x = static_cast<int>(std::floor((u + 1) * 0.5 * img.cols));
  const int y = static_cast<int>(std::floor((1 - v) * 0.5 * img.rows));
  return img.at<uint8_t>(std::clamp(y, 0, img.rows - 1), std::clamp(x, 0, img.cols - 1));
}

TEST(RendererTest, OnlyZeroAnd255) {
  const TriangleMesh cube = LoadNormalized("cube.off");
  const std::vector<uint8_t> out = Render(cube, {{0.3f, 0.5f, 0.8f}});
  ASSERT_EQ(out.size(), size_t(kSize) * kSize);
  int inside = 0;
  for (uint8_t p : out) {
    ASSERT_TRUE(p == 0 || p == 255) << int(p);
    inside += p == 255;
  }
  EXPECT_GT(inside, 1000);
}

TEST(RendererTest, CubeAlongAxesIsCenteredSquare) {
  const TriangleMesh cube = LoadNormalized("cube.off");
  // cube.off is [-1,1]^3; normalized, its half side is a = 1/sqrt(3).
  const double a = 1.0 / std::sqrt(3.0);
  const std::vector<Vec3> dirs = {{1, 0, 0}, {0, 1, 0}, {0, 0, 1},
                                  {-1, 0, 0}, {0, -1, 0}, {0, 0, -1}};
  const std::vector<uint8_t> out = Render(cube, dirs);
  const double expected = std::pow(a * kSize, 2);  // (2a / 2 * size)^2
  for (size_t i = 0; i < dirs.size(); ++i) {
    cv::Mat img = Image(out, int(i));
    const double area = cv::countNonZero(img);
    // Edges rasterize to whole pixels: at most one pixel row/column of 148 differs.
    EXPECT_NEAR(area / expected, 1.0, 0.015) << "view " << i;
    for (double su : {-1.0, 1.0}) {
      for (double sv : {-1.0, 1.0}) {
        EXPECT_EQ(At(img, su * (a - 0.02), sv * (a - 0.02)), 255) << "corner, view " << i;
        EXPECT_EQ(At(img, su * (a + 0.02), sv * (a + 0.02)), 0) << "outside, view " << i;
        EXPECT_EQ(At(img, su * (a + 0.02), 0), 0) << "side, view " << i;
      }
    }
    cv::Rect box = cv::boundingRect(img);
    EXPECT_NEAR(box.x + box.width / 2.0, kSize / 2.0, 1.0);
    EXPECT_NEAR(box.y + box.height / 2.0, kSize / 2.0, 1.0);
    EXPECT_NEAR(box.width, 2 * a * kSize / 2, 1.5);
    EXPECT_NEAR(box.height, 2 * a * kSize / 2, 1.5);
  }
}

TEST(RendererTest, CubeAlongBodyDiagonalIsRegularHexagon) {
  const TriangleMesh cube = LoadNormalized("cube.off");
  const float s = 1 / std::sqrt(3.0f);
  const std::vector<uint8_t> out = Render(cube, {{s, s, s}});
  cv::Mat img = Image(out, 0);
  // Cube corners at distance 1 project to radius sqrt(1 - 1/9) = sqrt(8)/3.
  const double r = std::sqrt(8.0) / 3.0;
  const double px_r = r * kSize / 2;
  const double expected_area = 1.5 * std::sqrt(3.0) * px_r * px_r;
  EXPECT_NEAR(cv::countNonZero(img) / expected_area, 1.0, 0.015);

  // Six-fold symmetry: the image rotated by 60 degrees about the center matches itself.
  cv::Mat rot = cv::getRotationMatrix2D(cv::Point2f(kSize / 2.0f - 0.5f, kSize / 2.0f - 0.5f),
                                        60, 1.0);
  cv::Mat turned;
  cv::warpAffine(img, turned, rot, img.size(), cv::INTER_NEAREST);
  cv::Mat diff;
  cv::absdiff(img, turned, diff);
  EXPECT_LT(cv::countNonZero(diff), 0.02 * cv::countNonZero(img));
  // And it is not a disc: rotating by 30 degrees moves corners onto edge midpoints.
  cv::Mat rot30 = cv::getRotationMatrix2D(
      cv::Point2f(kSize / 2.0f - 0.5f, kSize / 2.0f - 0.5f), 30, 1.0);
  cv::warpAffine(img, turned, rot30, img.size(), cv::INTER_NEAREST);
  cv::absdiff(img, turned, diff);
  EXPECT_GT(cv::countNonZero(diff), 0.05 * cv::countNonZero(img));
  // The inscribed circle (radius r*sqrt(3)/2) is all inside, the circumscribed one
  // outside bounds everything.
  for (int k = 0; k < 36; ++k) {
    const double t = k * M_PI / 18;
    EXPECT_EQ(At(img, 0.97 * r * std::sqrt(3.0) / 2 * std::cos(t),
                  0.97 * r * std::sqrt(3.0) / 2 * std::sin(t)), 255);
    EXPECT_EQ(At(img, 1.03 * r * std::cos(t), 1.03 * r * std::sin(t)), 0);
  }
}

TEST(RendererTest, SphereIsDiscOfUnitRadius) {
  const TriangleMesh sphere = LoadNormalized("sphere.off");
  const std::vector<Vec3> dirs = {{0, 0, 1}, {0.6f, 0.8f, 0}, {0.48f, -0.6f, 0.64f}};
  const std::vector<uint8_t> out = Render(sphere, dirs);
  for (size_t i = 0; i < dirs.size(); ++i) {
    cv::Mat img = Image(out, int(i));
    const double radius_px = std::sqrt(cv::countNonZero(img) / M_PI);
    // A polyhedral sphere with its farthest vertex at 1 is slightly smaller than the
    // unit disc; sphere.off's facets keep that within 3 %.
    EXPECT_NEAR(radius_px / (kSize / 2.0), 1.0, 0.03) << "view " << i;
    cv::Moments mo = cv::moments(img, true);
    EXPECT_NEAR(mo.m10 / mo.m00, kSize / 2.0 - 0.5, 1.5);
    EXPECT_NEAR(mo.m01 / mo.m00, kSize / 2.0 - 0.5, 1.5);
  }
}

TEST(RendererTest, OppositeDirectionsGiveMirrorImages) {
  const TriangleMesh elephant = LoadNormalized("elephant.off");
  const std::vector<Vec3> dirs = {{0.36f, 0.48f, 0.8f}, {-0.36f, -0.48f, -0.8f},
                                  {0, 1, 0},            {0, -1, 0}};
  const std::vector<uint8_t> out = Render(elephant, dirs);
  for (int i = 0; i < 4; i += 2) {
    cv::Mat a = Image(out, i);
    cv::Mat b = Image(out, i + 1);
    cv::Mat mirrored;
    cv::flip(b, mirrored, 1);
    cv::Mat diff;
    cv::absdiff(a, mirrored, diff);
    ASSERT_GT(cv::countNonZero(a), 1000);
    // Edge pixels may round the other way; interiors agree.
    EXPECT_LT(cv::countNonZero(diff), 0.01 * cv::countNonZero(a)) << "pair " << i;
    cv::absdiff(a, b, diff);  // and it is a real mirror, not the same picture
    EXPECT_GT(cv::countNonZero(diff), 0.05 * cv::countNonZero(a)) << "pair " << i;
  }
}

std::vector<Vec3> SpiralDirections(int n) {
  std::vector<Vec3> dirs;
  for (int i = 0; i < n; ++i) {
    const double z = 1 - 2 * (i + 0.5) / n;
    const double t = i * 2.399963;
    const double rr = std::sqrt(1 - z * z);
    dirs.push_back({float(rr * std::cos(t)), float(rr * std::sin(t)), float(z)});
  }
  return dirs;
}

// The scan converter and OSMesa draw the same silhouettes: they may disagree only on
// pixels whose centers lie (within rounding) on a triangle edge, i.e. on the outline.
TEST(RendererTest, ScanConverterMatchesOsMesa) {
  const std::vector<Vec3> dirs = SpiralDirections(24);
  for (const char* name : {"cube.off", "pig.off", "elephant.off", "armadillo.off"}) {
    SCOPED_TRACE(name);
    const TriangleMesh m = LoadNormalized(name);
    const std::vector<uint8_t> fast = Render(m, dirs);
    const std::vector<uint8_t> gl = Render(m, dirs, kSize, /*osmesa=*/true);
    ASSERT_EQ(fast.size(), gl.size());
    for (size_t i = 0; i < dirs.size(); ++i) {
      cv::Mat a = Image(fast, int(i));
      cv::Mat b = Image(gl, int(i));
      cv::Mat diff;
      cv::absdiff(a, b, diff);
      const int area = cv::countNonZero(b);
      ASSERT_GT(area, 500);
      EXPECT_LT(cv::countNonZero(diff), 0.01 * area) << "view " << i;
      // Every disagreement touches the outline: the OSMesa image has both values in its
      // 3x3 neighbourhood.
      cv::Mat dil, ero;
      cv::dilate(b, dil, cv::Mat());
      cv::erode(b, ero, cv::Mat());
      cv::Mat outline = dil != ero;
      cv::Mat off_outline = diff & ~outline;
      EXPECT_EQ(cv::countNonZero(off_outline), 0) << "view " << i;
    }
  }
}

TEST(SilhouetteRasterTest, ClosedOrientedDetection) {
  TriangleMesh cube = LoadNormalized("cube.off");
  EXPECT_TRUE(IsClosedOriented(cube));
  EXPECT_TRUE(IsClosedOriented(LoadNormalized("elephant.off")));
  EXPECT_TRUE(IsClosedOriented(LoadNormalized("armadillo.off")));
  TriangleMesh holed = cube;
  holed.faces.pop_back();
  EXPECT_FALSE(IsClosedOriented(holed));
  TriangleMesh flipped = cube;
  std::swap(flipped.faces[0][1], flipped.faces[0][2]);
  EXPECT_FALSE(IsClosedOriented(flipped));
  // Two closed components (one inside out) are still a closed oriented surface.
  TriangleMesh two = cube;
  for (mesh::Face f : cube.faces) {
    two.faces.push_back({f[0] + 8, f[2] + 8, f[1] + 8});
  }
  for (Vec3 p : cube.vertices) two.vertices.push_back({p[0] * 0.5f, p[1] * 0.5f, p[2]});
  EXPECT_TRUE(IsClosedOriented(two));
  // Degenerate faces do not break closedness: (a, a, b) uses a->b and b->a once each.
  TriangleMesh degenerate = cube;
  degenerate.faces.push_back({0, 0, 1});
  EXPECT_TRUE(IsClosedOriented(degenerate));
  EXPECT_FALSE(IsClosedOriented(TriangleMesh{}));
}

// Drawing only one orientation of a closed mesh gives its full silhouette: the same
// pixels as drawing every triangle, except centers lying exactly on an outline edge.
TEST(SilhouetteRasterTest, OneOrientationCoversClosedMeshes) {
  const std::vector<Vec3> dirs = SpiralDirections(30);
  for (const char* name : {"cube.off", "elephant.off", "armadillo.off"}) {
    SCOPED_TRACE(name);
    const TriangleMesh m = LoadNormalized(name);
    ASSERT_TRUE(IsClosedOriented(m));
    std::vector<int32_t> scratch;
    for (size_t i = 0; i < dirs.size(); ++i) {
      cv::Mat all(kSize, kSize, CV_8UC1, cv::Scalar(0));
      cv::Mat half(kSize, kSize, CV_8UC1, cv::Scalar(0));
      RasterizeSilhouette(m, dirs[i], kSize, false, all.data, &scratch);
      RasterizeSilhouette(m, dirs[i], kSize, true, half.data, &scratch);
      cv::Mat diff;
      cv::absdiff(all, half, diff);
      EXPECT_LE(cv::countNonZero(diff), 2) << "view " << i;
      EXPECT_GT(cv::countNonZero(all), 1000);
    }
  }
}

TEST(RendererTest, OsMesaBatchesMatchSingleRenders) {
  const TriangleMesh pig = LoadNormalized("pig.off");
  const std::vector<Vec3> dirs = SpiralDirections(130);  // more than one 10x10 batch
  const std::vector<uint8_t> all = Render(pig, dirs, 128, /*osmesa=*/true);
  for (int i : {0, 7, 99, 100, 129}) {
    const std::vector<uint8_t> one = Render(pig, {dirs[i]}, 128, /*osmesa=*/true);
    ASSERT_EQ(one.size(), 128u * 128u);
    EXPECT_TRUE(std::equal(one.begin(), one.end(), all.begin() + size_t(i) * 128 * 128))
        << "view " << i;
    EXPECT_GT(std::count(one.begin(), one.end(), 255), 200);
  }

}

TEST(RendererTest, WritesContactSheetForPeople) {
  // The pig seen from 20 directions as a 5x4 sheet with grey cell borders, to look at.
  const TriangleMesh pig = LoadNormalized("pig.off");
  const std::vector<Vec3> dirs = SpiralDirections(20);
  const std::vector<uint8_t> all = Render(pig, dirs, 128);
  cv::Mat sheet(4 * 128, 5 * 128, CV_8UC1, cv::Scalar(0));
  for (int i = 0; i < 20; ++i) {
    Image(all, i, 128).copyTo(sheet(cv::Rect((i % 5) * 128, (i / 5) * 128, 128, 128)));
    cv::rectangle(sheet, cv::Rect((i % 5) * 128, (i / 5) * 128, 128, 128), 128);
  }
  const std::string path = ::testing::TempDir() + "/lightbone_render_test_pig.png";
  ASSERT_TRUE(cv::imwrite(path, sheet));
  EXPECT_GT(cv::countNonZero(sheet == 255), 20 * 1000);
}

TEST(RendererTest, DegenerateMeshStillRenders) {
  // Two copies of one triangle with opposite winding plus a zero-area face.
  TriangleMesh m;
  m.vertices = {{-0.5f, -0.5f, 0}, {0.5f, -0.5f, 0}, {0, 0.5f, 0}, {0.1f, 0.1f, 0}};
  m.faces = {{0, 1, 2}, {0, 2, 1}, {3, 3, 3}};
  const std::vector<uint8_t> out = Render(m, {{0, 0, 1}, {0, 0, -1}});
  // Triangle of base 0.5*256 px and height 0.5*256 px (NDC 1 -> 128 px).
  const double expected = 0.5 * 128 * 128;
  for (int i = 0; i < 2; ++i) {
    EXPECT_NEAR(cv::countNonZero(Image(out, i)) / expected, 1.0, 0.02);
  }
}

TEST(RendererTest, RejectsBadArguments) {
  const TriangleMesh cube = LoadNormalized("cube.off");
  std::vector<uint8_t> out;
  EXPECT_EQ(R()->RenderSilhouettes(cube, {{0, 0, 1}}, 4, &out).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(R()->RenderSilhouettes(cube, {{0, 0, 0}}, 64, &out).code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(R()->RenderSilhouettes(cube, {{NAN, 0, 1}}, 64, &out).code(),
            absl::StatusCode::kInvalidArgument);
  TriangleMesh bad = cube;
  bad.faces[3][1] = 1000;
  absl::Status s = R()->RenderSilhouettes(bad, {{0, 0, 1}}, 64, &out);
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("1000"), std::string::npos) << s;
  EXPECT_EQ(R()->RenderThumbnailPng(cube, 8).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(R()->RenderThumbnailPng(TriangleMesh{}, 64).status().code(),
            absl::StatusCode::kInvalidArgument);
  // Output over 1 GiB is refused before allocating.
  EXPECT_EQ(R()->RenderSilhouettes(cube, std::vector<Vec3>(300, {0, 0, 1}), 2048, &out).code(),
            absl::StatusCode::kResourceExhausted);
  // No directions: no images.
  EXPECT_TRUE(R()->RenderSilhouettes(cube, {}, 64, &out).ok());
  EXPECT_TRUE(out.empty());
}

TEST(RendererTest, ThumbnailIsFramedShadedPng) {
  // A mesh far from the origin and large: the thumbnail frames it anyway.
  absl::StatusOr<TriangleMesh> m = mesh::LoadMeshFile(testing::CgalMesh("elephant.off"));
  ASSERT_TRUE(m.ok()) << m.status();
  mesh::Transform({50, 0, 0, 0, 50, 0, 0, 0, 50}, {1000, -200, 30}, &*m);
  absl::StatusOr<std::string> png = R()->RenderThumbnailPng(*m, 200);
  ASSERT_TRUE(png.ok()) << png.status();
  ASSERT_GT(png->size(), 8u);
  EXPECT_EQ(png->substr(1, 3), "PNG");
  std::vector<uint8_t> bytes(png->begin(), png->end());
  cv::Mat img = cv::imdecode(bytes, cv::IMREAD_COLOR);
  ASSERT_FALSE(img.empty());
  EXPECT_EQ(img.cols, 200);
  EXPECT_EQ(img.rows, 200);
  for (cv::Point c : {cv::Point(0, 0), cv::Point(199, 0), cv::Point(0, 199),
                      cv::Point(199, 199)}) {
    EXPECT_EQ(img.at<cv::Vec3b>(c), cv::Vec3b(255, 255, 255));
  }
  cv::Mat grey;
  cv::cvtColor(img, grey, cv::COLOR_BGR2GRAY);
  cv::Mat object = grey < 250;
  const int covered = cv::countNonZero(object);
  EXPECT_GT(covered, 0.1 * 200 * 200);  // framed: the object fills a good part
  // Shaded: many distinct grey levels on the object, and it is grey (not colored).
  std::vector<int> hist(256, 0);
  for (int y = 0; y < 200; ++y) {
    for (int x = 0; x < 200; ++x) {
      if (object.at<uint8_t>(y, x)) ++hist[grey.at<uint8_t>(y, x)];
      const cv::Vec3b p = img.at<cv::Vec3b>(y, x);
      EXPECT_LE(std::abs(p[0] - p[2]), 1);
    }
  }
  EXPECT_GT(std::count_if(hist.begin(), hist.end(), [](int h) { return h > 0; }), 20);
  cv::imwrite(::testing::TempDir() + "/lightbone_render_test_thumbnail.png", img);
}

TEST(RendererTest, ThreadRendererIsPerThread) {
  absl::StatusOr<Renderer*> a = ThreadRenderer();
  absl::StatusOr<Renderer*> b = ThreadRenderer();
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(*a, *b);
  const TriangleMesh cube = LoadNormalized("cube.off");
  const std::vector<uint8_t> here = Render(cube, {{0.2f, 0.3f, 0.9f}}, 64);
  Renderer* other = nullptr;
  std::vector<uint8_t> there;
  std::thread t([&] {
    absl::StatusOr<Renderer*> r = ThreadRenderer();
    ASSERT_TRUE(r.ok());
    other = *r;
    ASSERT_TRUE(other->RenderSilhouettes(cube, {{0.2f, 0.3f, 0.9f}}, 64, &there).ok());
  });
  t.join();
  EXPECT_NE(other, *a);
  EXPECT_EQ(here, there);
  // This thread's context is still usable after the other thread's was created.
  EXPECT_EQ(Render(cube, {{0.2f, 0.3f, 0.9f}}, 64), here);
}

}  // namespace
}  // namespace lightbone::render

namespace lightbone::render {
namespace {

// Worker threads of a service each use their own renderer at the same time.
TEST(RendererTest, ConcurrentThreadsGetTheSameImages) {
  const TriangleMesh elephant = LoadNormalized("elephant.off");
  const std::vector<Vec3> dirs = SpiralDirections(10);
  const std::vector<uint8_t> expected = Render(elephant, dirs, 128);
  absl::StatusOr<std::string> expected_png = R()->RenderThumbnailPng(elephant, 96);
  ASSERT_TRUE(expected_png.ok());
  std::vector<std::thread> threads;
  std::vector<int> mismatches(3, 0);
  for (int t = 0; t < 3; ++t) {
    threads.emplace_back([&, t] {
      absl::StatusOr<Renderer*> r = ThreadRenderer();
      if (!r.ok()) {
        mismatches[t] = 1000;
        return;
      }
      for (int round = 0; round < 4; ++round) {
        std::vector<uint8_t> out;
        if (!(*r)->RenderSilhouettes(elephant, dirs, 128, &out).ok() || out != expected) {
          ++mismatches[t];
        }
        absl::StatusOr<std::string> png = (*r)->RenderThumbnailPng(elephant, 96);
        if (!png.ok() || *png != *expected_png) ++mismatches[t];
      }
    });
  }
  for (std::thread& th : threads) th.join();
  EXPECT_EQ(mismatches, std::vector<int>(3, 0));
}

}  // namespace
}  // namespace lightbone::render
