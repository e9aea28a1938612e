// Tests of the per-silhouette features on shapes drawn with OpenCV: invariance of the
// Zernike and Fourier features to rotation, translation and scale, discrimination between
// shapes, values checkable by hand (a disc), joining of disconnected parts, quantization.
#include "common/lfd/features.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "gtest/gtest.h"

namespace lightbone::lfd {
namespace {

constexpr int kN = kImageSize;

// An asymmetric test shape: a body with an arm and a notch, centered at (cx, cy), scaled
// by s, rotated by deg. Drawn directly as polygons (no resampling of a raster).
cv::Mat DrawShape(int kind, double deg, double s, double cx, double cy) {
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  std::vector<cv::Point2d> pts;
  if (kind == 0) {  // an "L" with a slanted arm
    pts = {{-50, -60}, {-10, -60}, {-10, 20}, {60, 35}, {55, 60}, {-50, 60}};
  } else if (kind == 1) {  // a cross-like shape
    pts = {{-15, -70}, {15, -70}, {15, -15}, {65, -15}, {65, 15}, {15, 15},
           {15, 50}, {-15, 50}, {-15, 15}, {-40, 15}, {-40, -15}, {-15, -15}};
  } else {  // a triangle
    pts = {{-60, 50}, {60, 50}, {0, -60}};
  }
  const double a = deg * M_PI / 180;
  std::vector<cv::Point> poly;
  for (const auto& p : pts) {
    const double x = s * (p.x * std::cos(a) - p.y * std::sin(a)) + cx;
    const double y = s * (p.x * std::sin(a) + p.y * std::cos(a)) + cy;
    // Subpixel vertices (4 fractional bits) so the rotated polygons are exact.
    poly.push_back(cv::Point(static_cast<int>(std::lround(x * 16)), static_cast<int>(std::lround(y * 16))));
  }
  std::vector<std::vector<cv::Point>> polys{poly};
  cv::fillPoly(img, polys, cv::Scalar(255), cv::LINE_8, 4);
  return img;
}

template <size_t N>
double MaxAbsDiff(const std::array<float, N>& a, const std::array<float, N>& b) {
  double m = 0;
  for (size_t i = 0; i < N; ++i) m = std::max(m, std::fabs(double{a[i]} - b[i]));
  return m;
}

template <size_t N>
double SumAbsDiff(const std::array<float, N>& a, const std::array<float, N>& b) {
  double m = 0;
  for (size_t i = 0; i < N; ++i) m += std::fabs(double{a[i]} - b[i]);
  return m;
}

TEST(Zernike, DiscHasOnlyTheZerothMoment) {
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  cv::circle(img, {128, 128}, 90, cv::Scalar(255), cv::FILLED);
  const auto z = ZernikeMagnitudes(img.data, kN);
  // A_00 = (pixel count) / (pi R^2) for the disc of radius R covering the unit disc: 1 up
  // to the rasterization of the rim (R = 90 px: relative error ~ 1/90).
  EXPECT_NEAR(z[0], 1.0, 0.03);
  // Every other moment of the full unit disc vanishes (R_nm integrates to 0 for n > 0,
  // and e^{-im theta} integrates to 0 for m > 0); the rim's rasterization leaves ~1%.
  for (int i = 1; i < kZernike; ++i) EXPECT_LT(z[i], 0.03) << i;
}

TEST(Zernike, EmptyImageIsZero) {
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  const auto z = ZernikeMagnitudes(img.data, kN);
  for (float v : z) EXPECT_EQ(v, 0.0f);
  const auto f = FourierCoefficients(img.data, kN);
  for (float v : f) EXPECT_EQ(v, 0.0f);
}

// Invariance: rotations by 30, 45, 90 degrees, half scale, and translation change the
// features by a small fraction of the difference between different shapes.
TEST(Zernike, InvariantToRotationTranslationScaleAndDiscriminative) {
  for (int kind = 0; kind < 3; ++kind) {
    const auto base = ZernikeMagnitudes(DrawShape(kind, 0, 1, 128, 128).data, kN);
    double worst_same = 0;
    for (double deg : {30.0, 45.0, 90.0, 200.0}) {
      for (double s : {1.0, 0.5}) {
        const auto z = ZernikeMagnitudes(DrawShape(kind, deg, s, 100, 150).data, kN);
        worst_same = std::max(worst_same, SumAbsDiff(base, z));
        // Coefficient-wise (values up to ~1): the raster of the rotated polygon differs
        // along its boundary, a relative area of ~1/size: under 0.015 at full size
        // (~130 px across), under 0.03 at half size (order-10 moments weigh the rim).
        EXPECT_LT(MaxAbsDiff(base, z), s == 1.0 ? 0.015 : 0.03) << kind << " " << deg << " " << s;
      }
    }
    for (int other = 0; other < 3; ++other) {
      if (other == kind) continue;
      const auto z = ZernikeMagnitudes(DrawShape(other, 0, 1, 128, 128).data, kN);
      EXPECT_GT(SumAbsDiff(base, z), 4 * worst_same) << kind << " vs " << other;
    }
  }
}

TEST(Fourier, InvariantToRotationTranslationScaleAndDiscriminative) {
  for (int kind = 0; kind < 3; ++kind) {
    const auto base = FourierCoefficients(DrawShape(kind, 0, 1, 128, 128).data, kN);
    double worst_same = 0;
    for (double deg : {30.0, 45.0, 90.0, 200.0}) {
      for (double s : {1.0, 0.5}) {
        const auto f = FourierCoefficients(DrawShape(kind, deg, s, 100, 150).data, kN);
        worst_same = std::max(worst_same, SumAbsDiff(base, f));
        // The traced contour is a pixel staircase whose arc length depends on the edge
        // direction (steps of 1 or sqrt 2), which shifts the resampled signature a
        // little more than the region moments move: under 0.02 / 0.03.
        EXPECT_LT(MaxAbsDiff(base, f), s == 1.0 ? 0.02 : 0.03) << kind << " " << deg << " " << s;
      }
    }
    for (int other = 0; other < 3; ++other) {
      if (other == kind) continue;
      const auto f = FourierCoefficients(DrawShape(other, 0, 1, 128, 128).data, kN);
      EXPECT_GT(SumAbsDiff(base, f), 3 * worst_same) << kind << " vs " << other;
    }
  }
}

TEST(Fourier, DiscIsFlat) {
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  cv::circle(img, {120, 135}, 70, cv::Scalar(255), cv::FILLED);
  const auto f = FourierCoefficients(img.data, kN);
  // Constant centroid distance: no harmonics beyond the rasterization's (< 1%).
  for (float v : f) EXPECT_LT(v, 0.01f);
}

int CountParts(const std::vector<uint8_t>& mask) {
  cv::Mat m(kN, kN, CV_8U, const_cast<uint8_t*>(mask.data()));
  cv::Mat labels;
  return cv::connectedComponents(m, labels, 8, CV_32S) - 1;
}

TEST(JoinParts, NearbyDiscsJoinedByAThinBridge) {
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  cv::circle(img, {80, 128}, 40, cv::Scalar(255), cv::FILLED);
  cv::circle(img, {170, 128}, 40, cv::Scalar(255), cv::FILLED);  // gap of 9 pixels
  std::vector<uint8_t> original(img.data, img.data + kN * kN);
  ASSERT_EQ(CountParts(original), 2);
  const std::vector<uint8_t> joined = internal::JoinParts(img.data, kN);
  EXPECT_EQ(CountParts(joined), 1);
  int added = 0;
  for (int i = 0; i < kN * kN; ++i) {
    if (original[i] != 0) {
      ASSERT_NE(joined[i], 0) << "shape pixel removed at " << i;
    }
    if (original[i] == 0 && joined[i] != 0) ++added;
  }
  // Thinning leaves a bridge about one pixel wide across the 9-pixel gap plus a few
  // pixels in the rim's raster corners, not the dilated band (4-5 px around two
  // perimeters of 250 px: over 2,000 pixels).
  EXPECT_GT(added, 0);
  EXPECT_LT(added, 100);
  // One outer contour: the Fourier signature differs from that of a single disc.
  const auto f = FourierCoefficients(img.data, kN);
  EXPECT_GT(f[1], 0.1f);  // an elongated shape has a strong second harmonic
}

TEST(JoinParts, FarPartsAndSpecksJoinedByBridges) {
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  cv::rectangle(img, cv::Rect(20, 20, 60, 60), cv::Scalar(255), cv::FILLED);
  cv::circle(img, {200, 190}, 30, cv::Scalar(255), cv::FILLED);   // far away
  img.at<uint8_t>(230, 30) = 255;                                  // a lone pixel
  std::vector<uint8_t> original(img.data, img.data + kN * kN);
  ASSERT_EQ(CountParts(original), 3);
  const std::vector<uint8_t> joined = internal::JoinParts(img.data, kN);
  EXPECT_EQ(CountParts(joined), 1);
  for (int i = 0; i < kN * kN; ++i) {
    if (original[i] != 0) {
      ASSERT_NE(joined[i], 0);
    }
  }
}

TEST(JoinParts, ManyScatteredSpecksBecomeOnePart) {
  // 144 single pixels 20 px apart: 8 dilations leave 3 px gaps, so all of them are
  // bridged (the spanning tree's work is bounded by the contour subsampling).
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  for (int y = 10; y < kN - 10; y += 20) {
    for (int x = 10; x < kN - 10; x += 20) img.at<uint8_t>(y, x) = 255;
  }
  std::vector<uint8_t> original(img.data, img.data + kN * kN);
  ASSERT_EQ(CountParts(original), 144);
  const std::vector<uint8_t> joined = internal::JoinParts(img.data, kN);
  EXPECT_EQ(CountParts(joined), 1);
  for (int i = 0; i < kN * kN; ++i) {
    if (original[i] != 0) {
      ASSERT_NE(joined[i], 0);
    }
  }
  const auto f = FourierCoefficients(img.data, kN);
  for (float v : f) EXPECT_TRUE(std::isfinite(v));
}

TEST(JoinParts, DiagonalTouchIsConnected) {
  // Two squares meeting at one corner are one 8-connected part: nothing is added.
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  cv::rectangle(img, cv::Rect(40, 40, 50, 50), cv::Scalar(255), cv::FILLED);    // to (89, 89)
  cv::rectangle(img, cv::Rect(90, 90, 50, 50), cv::Scalar(255), cv::FILLED);    // from (90, 90)
  cv::rectangle(img, cv::Rect(150, 20, 30, 30), cv::Scalar(255), cv::FILLED);   // apart
  const std::vector<uint8_t> joined = internal::JoinParts(img.data, kN);
  EXPECT_EQ(CountParts(joined), 1);
  cv::Mat two = img.clone();
  cv::rectangle(two, cv::Rect(150, 20, 30, 30), cv::Scalar(0), cv::FILLED);
  const std::vector<uint8_t> same = internal::JoinParts(two.data, kN);
  EXPECT_TRUE(std::equal(same.begin(), same.end(), two.data));
}

TEST(JoinParts, ConnectedShapeUnchanged) {
  const cv::Mat img = DrawShape(1, 30, 1, 128, 128);
  const std::vector<uint8_t> joined = internal::JoinParts(img.data, kN);
  EXPECT_TRUE(std::equal(joined.begin(), joined.end(), img.data));
}

TEST(Quantize, RoundsAndSaturates) {
  EXPECT_EQ(internal::Quantize(0.0f, 0.5f), 0);
  EXPECT_EQ(internal::Quantize(-1.0f, 0.5f), 0);
  EXPECT_EQ(internal::Quantize(0.25f, 0.5f), 128);  // 127.5 rounds up
  EXPECT_EQ(internal::Quantize(0.5f, 0.5f), 255);
  EXPECT_EQ(internal::Quantize(7.0f, 0.5f), 255);
  EXPECT_EQ(internal::Quantize(std::nanf(""), 0.5f), 0);
}

TEST(ImageRecord, LayoutAndPadding) {
  const cv::Mat img = DrawShape(0, 10, 1, 128, 128);
  uint8_t record[kImageStride];
  std::fill(record, record + kImageStride, 0xAB);
  ImageRecord(img.data, kN, record);
  const auto z = ZernikeMagnitudes(img.data, kN);
  const auto f = FourierCoefficients(img.data, kN);
  // Coefficient 0 is A_00, the covered fraction of the disc; its scale is ~1.
  EXPECT_NEAR(record[0], z[0] * 255, 2.0);
  EXPECT_GT(record[1], 0);
  bool fourier_nonzero = false;
  for (int i = 0; i < kFourier; ++i) fourier_nonzero |= record[kZernike + i] != 0;
  EXPECT_TRUE(fourier_nonzero);
  EXPECT_GT(f[0] + f[1], 0.0f);
  for (int i = kCoefficients; i < kImageStride; ++i) EXPECT_EQ(record[i], 0);
}

// Study options (FeatureOptions; stored descriptors use the defaults).

// A disc's RMS pixel radius is R / sqrt 2: a Zernike disc of sqrt 2 x RMS is the disc
// itself, and one of 1 x RMS clips it to a smaller disc. Either way the shape fills its
// Zernike disc: A_00 ~ 1 and the other moments vanish, as for the farthest-pixel disc.
TEST(FeatureOptions, RmsRadiusOfADisc) {
  cv::Mat img = cv::Mat::zeros(kN, kN, CV_8U);
  cv::circle(img, {128, 128}, 90, cv::Scalar(255), cv::FILLED);
  const auto farthest = ZernikeMagnitudes(img.data, kN);
  for (double c : {std::sqrt(2.0), 1.0}) {
    FeatureOptions o;
    o.zernike_rms_radius = c;
    const auto z = ZernikeMagnitudes(img.data, kN, o);
    EXPECT_NEAR(z[0], 1.0, 0.04) << c;
    for (int i = 1; i < kZernike; ++i) EXPECT_LT(z[i], 0.04) << c << " " << i;
    if (c > 1.4) {
      EXPECT_LT(MaxAbsDiff(farthest, z), 0.03);
    }
  }
}

// The RMS radius keeps the invariance to rotation, translation and scale.
TEST(FeatureOptions, RmsRadiusInvariant) {
  FeatureOptions o;
  o.zernike_rms_radius = std::sqrt(3.0);
  for (int kind = 0; kind < 3; ++kind) {
    const auto base = ZernikeMagnitudes(DrawShape(kind, 0, 1, 128, 128).data, kN, o);
    for (double deg : {30.0, 90.0, 200.0}) {
      const auto z = ZernikeMagnitudes(DrawShape(kind, deg, 0.5, 100, 150).data, kN, o);
      EXPECT_LT(MaxAbsDiff(base, z), 0.04) << kind << " " << deg;
    }
  }
}

// With holes filled, a ring has the moments of the full disc; without, it differs.
TEST(FeatureOptions, FillHolesMakesARingADisc) {
  cv::Mat disc = cv::Mat::zeros(kN, kN, CV_8U);
  cv::circle(disc, {128, 128}, 90, cv::Scalar(255), cv::FILLED);
  cv::Mat ring = disc.clone();
  cv::circle(ring, {140, 120}, 40, cv::Scalar(0), cv::FILLED);
  FeatureOptions fill;
  fill.zernike_fill_holes = true;
  const auto d = ZernikeMagnitudes(disc.data, kN);
  EXPECT_LT(MaxAbsDiff(d, ZernikeMagnitudes(ring.data, kN, fill)), 1e-6);
  EXPECT_GT(MaxAbsDiff(d, ZernikeMagnitudes(ring.data, kN)), 0.1);
}

// A smoothed contour keeps the invariances, and a sawtooth rim of 2-pixel teeth (the
// centroid distance of a jagged contour) moves the smoothed features less than the raw.
TEST(FeatureOptions, ContourSmoothing) {
  FeatureOptions o;
  o.contour_sigma = 2;
  for (int kind = 0; kind < 3; ++kind) {
    const auto base = FourierCoefficients(DrawShape(kind, 0, 1, 128, 128).data, kN, o);
    for (double deg : {30.0, 90.0, 200.0}) {
      const auto f = FourierCoefficients(DrawShape(kind, deg, 0.5, 100, 150).data, kN, o);
      EXPECT_LT(MaxAbsDiff(base, f), 0.03) << kind << " " << deg;
    }
  }
  cv::Mat square = cv::Mat::zeros(kN, kN, CV_8U);
  cv::rectangle(square, cv::Point(48, 48), cv::Point(207, 207), cv::Scalar(255), cv::FILLED);
  cv::Mat jagged = square.clone();
  for (int t = 50; t < 206; t += 4) {
    cv::rectangle(jagged, cv::Point(t, 46), cv::Point(t + 1, 47), cv::Scalar(255), cv::FILLED);
    cv::rectangle(jagged, cv::Point(208, t), cv::Point(209, t + 1), cv::Scalar(255), cv::FILLED);
  }
  const double raw = SumAbsDiff(FourierCoefficients(square.data, kN), FourierCoefficients(jagged.data, kN));
  const double smooth =
      SumAbsDiff(FourierCoefficients(square.data, kN, o), FourierCoefficients(jagged.data, kN, o));
  EXPECT_LT(smooth, raw);
}

// options.scales replaces the stored quantization scales.
TEST(FeatureOptions, Scales) {
  const cv::Mat img = DrawShape(1, 10, 1, 128, 128);
  uint8_t stored[kImageStride], same[kImageStride], doubled[kImageStride];
  ImageRecord(img.data, kN, stored);
  FeatureOptions o;
  o.scales = internal::StoredScales();
  ImageRecord(img.data, kN, same, o);
  EXPECT_TRUE(std::equal(stored, stored + kImageStride, same));
  std::vector<float> twice(internal::StoredScales(), internal::StoredScales() + kCoefficients);
  for (float& v : twice) v *= 2;
  o.scales = twice.data();
  ImageRecord(img.data, kN, doubled, o);
  for (int i = 0; i < kCoefficients; ++i) {
    if (stored[i] < 255) {
      EXPECT_NEAR(doubled[i], stored[i] / 2.0, 1.0) << i;
    }
  }
}

// options.dilation describes the dilated silhouette: a gap of 3 pixels between two bars
// closes at radius 2, so the record is that of the bars joined into one block (up to the
// few pixels where the gap meets the top and bottom edges: a few units per byte),
// while without dilation the gap separates two parts.
TEST(FeatureOptions, DilationClosesNarrowGaps) {
  cv::Mat bars = cv::Mat::zeros(kN, kN, CV_8U);
  cv::rectangle(bars, cv::Point(60, 60), cv::Point(119, 190), cv::Scalar(255), cv::FILLED);
  cv::rectangle(bars, cv::Point(123, 60), cv::Point(190, 190), cv::Scalar(255), cv::FILLED);
  cv::Mat block = bars.clone();
  cv::rectangle(block, cv::Point(120, 60), cv::Point(122, 190), cv::Scalar(255), cv::FILLED);
  FeatureOptions o;
  o.dilation = 2;
  uint8_t a[kImageStride], b[kImageStride], raw[kImageStride];
  ImageRecord(bars.data, kN, a, o);
  ImageRecord(block.data, kN, b, o);
  ImageRecord(bars.data, kN, raw);
  int joined = 0, apart = 0;
  for (int i = 0; i < kCoefficients; ++i) {
    joined = std::max(joined, std::abs(a[i] - b[i]));
    apart = std::max(apart, std::abs(raw[i] - b[i]));
  }
  EXPECT_LE(joined, 4);
  EXPECT_GT(apart, 4 * std::max(joined, 1)) << apart << " " << joined;
}

}  // namespace
}  // namespace lightbone::lfd
