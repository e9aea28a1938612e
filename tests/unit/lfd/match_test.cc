// Tests of the descriptor distances: the fast (SSE2 / AVX2 table) paths against the
// scalar reference on random and structured data, and the metric properties.
#include "common/lfd/match.h"

#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "common/lfd/cameras.h"
#include "gtest/gtest.h"

namespace lightbone::lfd {
namespace {

// Random coefficients and depth bytes (byte 47 stays zero, as in stored records).
std::vector<uint8_t> RandomDescriptor(std::mt19937& rng, int max_value, int min_value = 0) {
  std::uniform_int_distribution<int> byte(min_value, max_value);
  std::vector<uint8_t> d(kDescriptorBytes, 0);
  for (int i = 0; i < kImages; ++i) {
    for (int c = 0; c < kDepthOffset + 2; ++c) d[i * kImageStride + c] = static_cast<uint8_t>(byte(rng));
  }
  return d;
}

// Rebuilds descriptor `src` as seen after a relabelling: light field order shuffled and
// the views of each light field permuted by a dodecahedron rotation.
std::vector<uint8_t> Relabel(const std::vector<uint8_t>& src, const std::array<int, kLightFields>& lf,
                             int rotation) {
  const auto& perm = RotationPermutations()[rotation];
  std::vector<uint8_t> out(kDescriptorBytes);
  for (int l = 0; l < kLightFields; ++l) {
    for (int v = 0; v < kViews; ++v) {
      // view perm[v] of the new light field lf[l] is view v of old light field l
      std::memcpy(&out[(lf[l] * kViews + perm[v]) * kImageStride], &src[(l * kViews + v) * kImageStride],
                  kImageStride);
    }
  }
  return out;
}

TEST(ImageDistance, MatchesScalarL1) {
  std::mt19937 rng(3);
  std::uniform_int_distribution<int> byte(0, 255);
  uint8_t a[kImageStride], b[kImageStride];
  for (int trial = 0; trial < 1000; ++trial) {
    for (int i = 0; i < kImageStride; ++i) {
      a[i] = static_cast<uint8_t>(byte(rng));
      b[i] = static_cast<uint8_t>(byte(rng));
    }
    EXPECT_EQ(ImageDistance(a, b), internal::ImageDistanceScalar(a, b));
  }
  std::memset(a, 255, sizeof(a));
  std::memset(b, 0, sizeof(b));
  EXPECT_EQ(ImageDistance(a, b), (45u + kDepthWeight * 3u) * 255u);
  EXPECT_EQ(ImageDistance(a, a), 0u);
  // One unit of depth weighs kDepthWeight units of a coefficient.
  std::memset(a, 0, sizeof(a));
  a[kDepthOffset] = 1;
  EXPECT_EQ(ImageDistance(a, b), kDepthWeight);
  a[kDepthOffset] = 0;
  a[kDepthOffset - 1] = 1;
  EXPECT_EQ(ImageDistance(a, b), 1u);
}

TEST(ModelDistance, SimdEqualsScalarOnRandomData) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 30; ++trial) {
    // Small values, full-range ones, and far apart ones (a low, b high: every sum is
    // above 2^16, which exercises the exact fallback of the saturating 16-bit path).
    const int kind = trial % 3;
    const std::vector<uint8_t> a = RandomDescriptor(rng, kind == 0 ? 40 : (kind == 1 ? 255 : 60));
    const std::vector<uint8_t> b =
        kind == 2 ? RandomDescriptor(rng, 255, 200) : RandomDescriptor(rng, kind == 0 ? 40 : 255);
    const uint32_t ref = internal::ModelDistanceScalar(a.data(), b.data());
    EXPECT_EQ(internal::ModelDistanceSse2(a.data(), b.data()), ref) << trial;
    EXPECT_EQ(internal::ModelDistanceAvx2(a.data(), b.data()), ref) << trial;
    EXPECT_EQ(ModelDistance(a.data(), b.data()), ref) << trial;
    EXPECT_EQ(ModelDistance(b.data(), a.data()), ref) << trial;
    if (kind == 2) {
      EXPECT_GT(ref, 65535u);
    }
  }
}

TEST(ModelDistance, SaturationBoundaryIsExact) {
  // All image distances 6553 or 6554: sums of 10 straddle 65535.
  std::vector<uint8_t> a(kDescriptorBytes, 0), b(kDescriptorBytes, 0);
  for (int i = 0; i < kImages; ++i) {
    // 6553 = 25 * 255 + 178; image i of b gets one more unit for odd i.
    for (int c = 0; c < 25; ++c) b[i * kImageStride + c] = 255;
    b[i * kImageStride + 25] = static_cast<uint8_t>(178 + (i % 2));
  }
  const uint32_t ref = internal::ModelDistanceScalar(a.data(), b.data());
  EXPECT_EQ(ModelDistance(a.data(), b.data()), ref);
  EXPECT_EQ(internal::ModelDistanceSse2(a.data(), b.data()), ref);
}

TEST(ModelDistance, ZeroForIdenticalAndSymmetric) {
  std::mt19937 rng(5);
  for (int trial = 0; trial < 10; ++trial) {
    const std::vector<uint8_t> a = RandomDescriptor(rng, 120);
    const std::vector<uint8_t> b = RandomDescriptor(rng, 120);
    EXPECT_EQ(ModelDistance(a.data(), a.data()), 0u);
    EXPECT_EQ(ModelDistance(a.data(), b.data()), ModelDistance(b.data(), a.data()));
    EXPECT_GT(ModelDistance(a.data(), b.data()), 0u);
  }
}

TEST(ModelDistance, InvariantToLightFieldOrderAndDodecahedronRotation) {
  std::mt19937 rng(9);
  const std::vector<uint8_t> a = RandomDescriptor(rng, 200);
  const std::vector<uint8_t> c = RandomDescriptor(rng, 200);
  std::array<int, kLightFields> order{3, 7, 0, 9, 1, 5, 2, 8, 4, 6};
  for (int r : {0, 1, 17, 42, 59}) {
    const std::vector<uint8_t> b = Relabel(a, order, r);
    EXPECT_EQ(ModelDistance(a.data(), b.data()), 0u) << r;
    // Distances to a third descriptor do not change either.
    EXPECT_EQ(ModelDistance(b.data(), c.data()), ModelDistance(a.data(), c.data())) << r;
  }
}

TEST(ModelDistance, OneMatchingLightFieldSuffices) {
  // b shares only light field 4 of a (as its light field 2, rotated); everything else is
  // noise: the distance is still 0 (eq. 2 is a minimum over light-field pairs).
  std::mt19937 rng(21);
  const std::vector<uint8_t> a = RandomDescriptor(rng, 255);
  std::vector<uint8_t> b = RandomDescriptor(rng, 255);
  const auto& perm = RotationPermutations()[23];
  for (int v = 0; v < kViews; ++v) {
    std::memcpy(&b[(2 * kViews + perm[v]) * kImageStride], &a[(4 * kViews + v) * kImageStride], kImageStride);
  }
  EXPECT_EQ(ModelDistance(a.data(), b.data()), 0u);
  EXPECT_EQ(ModelDistance(b.data(), a.data()), 0u);
  EXPECT_EQ(internal::ModelDistanceScalar(a.data(), b.data()), 0u);
}

TEST(SketchDistance, SumOfNearestImages) {
  std::mt19937 rng(2);
  const std::vector<uint8_t> model = RandomDescriptor(rng, 255);
  std::vector<uint8_t> sketch(3 * kImageStride);
  std::memcpy(&sketch[0], &model[17 * kImageStride], kImageStride);
  std::memcpy(&sketch[kImageStride], &model[63 * kImageStride], kImageStride);
  std::memcpy(&sketch[2 * kImageStride], &model[99 * kImageStride], kImageStride);
  // A drawing has no depth: its depth bytes are zero and the model's are not looked at.
  for (int s = 0; s < 3; ++s) {
    sketch[s * kImageStride + kDepthOffset] = 0;
    sketch[s * kImageStride + kDepthOffset + 1] = 0;
  }
  EXPECT_EQ(SketchDistance(sketch.data(), 3, model.data()), 0u);
  sketch[2 * kImageStride + 5] ^= 1;  // one unit off from image 99
  uint32_t expected = 0;
  for (int s = 0; s < 3; ++s) {
    uint32_t best = ~0u;
    for (int i = 0; i < kImages; ++i) {
      uint32_t d = 0;
      for (int c = 0; c < kCoefficients; ++c) {
        d += static_cast<uint32_t>(std::abs(sketch[s * kImageStride + c] - model[i * kImageStride + c]));
      }
      best = std::min(best, d);
    }
    expected += best;
  }
  EXPECT_EQ(SketchDistance(sketch.data(), 3, model.data()), expected);
  EXPECT_EQ(SketchDistance(sketch.data(), 0, model.data()), 0u);
}

}  // namespace
}  // namespace lightbone::lfd
