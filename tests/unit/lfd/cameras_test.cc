// Tests of the camera systems: dodecahedron views, the 60 rotations as view permutations,
// and the frozen light-field orientations.
#include "common/lfd/cameras.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <set>

#include "gtest/gtest.h"

namespace lightbone::lfd {
namespace {

constexpr double kPi = 3.14159265358979323846;

double Dot(const mesh::Vec3& a, const mesh::Vec3& b) {
  return double{a[0]} * b[0] + double{a[1]} * b[1] + double{a[2]} * b[2];
}

TEST(DodecahedronViews, UnitAndOnePerAntipodalPair) {
  const auto& views = DodecahedronViews();
  for (int i = 0; i < kViews; ++i) {
    EXPECT_NEAR(Dot(views[i], views[i]), 1.0, 1e-6);
    for (int j = i + 1; j < kViews; ++j) {
      const double c = std::fabs(Dot(views[i], views[j]));
      // Angles between dodecahedron vertices: 41.81, 70.53, 109.47, 138.19, 180 degrees,
      // so lines through distinct kept vertices have |cos| sqrt(5)/3 or 1/3, never 1.
      const bool known = std::fabs(c - std::sqrt(5.0) / 3) < 1e-5 || std::fabs(c - 1.0 / 3) < 1e-5;
      EXPECT_TRUE(known) << i << " " << j << " |cos| " << c;
    }
  }
}

TEST(RotationPermutations, IdentityFirstAndAllPermutations) {
  const auto& perms = RotationPermutations();
  for (int k = 0; k < kViews; ++k) EXPECT_EQ(perms[0][k], k);
  std::set<std::array<uint8_t, kViews>> distinct;
  for (const auto& p : perms) {
    std::array<uint8_t, kViews> sorted = p;
    std::sort(sorted.begin(), sorted.end());
    for (int k = 0; k < kViews; ++k) EXPECT_EQ(sorted[k], k);
    distinct.insert(p);
  }
  EXPECT_EQ(distinct.size(), size_t{kRotations});
}

TEST(RotationPermutations, GroupClosureAndInverses) {
  const auto& perms = RotationPermutations();
  std::set<std::array<uint8_t, kViews>> all(perms.begin(), perms.end());
  for (const auto& p : perms) {
    std::array<uint8_t, kViews> inv{};
    for (int k = 0; k < kViews; ++k) inv[p[k]] = static_cast<uint8_t>(k);
    EXPECT_TRUE(all.count(inv));
    for (const auto& q : perms) {
      std::array<uint8_t, kViews> pq{};
      for (int k = 0; k < kViews; ++k) pq[k] = p[q[k]];
      EXPECT_TRUE(all.count(pq));
    }
  }
}

// Each permutation comes from a rotation: it preserves the angle between view axes
// (adjacent axes stay adjacent), i.e. it maps antipodal vertex pairs onto pairs
// consistently with the geometry.
TEST(RotationPermutations, PreserveAxisAngles) {
  const auto& views = DodecahedronViews();
  const auto& perms = RotationPermutations();
  for (const auto& p : perms) {
    for (int i = 0; i < kViews; ++i) {
      for (int j = 0; j < kViews; ++j) {
        EXPECT_NEAR(std::fabs(Dot(views[i], views[j])),
                    std::fabs(Dot(views[p[i]], views[p[j]])), 1e-5);
      }
    }
  }
}

// The rotation group of the dodecahedron is A5 and acts faithfully on the 10 axes, so
// the permutations have its element orders (the central inversion acts trivially on
// axes, which is why mirrors add no further alignment).
TEST(RotationPermutations, ElementOrdersOfTheIcosahedralGroup) {
  const auto& perms = RotationPermutations();
  std::array<int, 6> orders{};  // count by order 1..5
  for (const auto& p : perms) {
    std::array<uint8_t, kViews> q = p;
    int order = 1;
    auto is_id = [](const std::array<uint8_t, kViews>& x) {
      for (int k = 0; k < kViews; ++k)
        if (x[k] != k) return false;
      return true;
    };
    while (!is_id(q)) {
      std::array<uint8_t, kViews> n{};
      for (int k = 0; k < kViews; ++k) n[k] = p[q[k]];
      q = n;
      ++order;
      ASSERT_LE(order, 5);
    }
    ++orders[order];
  }
  // A5: 1 identity, 15 of order 2, 20 of order 3, 24 of order 5.
  EXPECT_EQ(orders[1], 1);
  EXPECT_EQ(orders[2], 15);
  EXPECT_EQ(orders[3], 20);
  EXPECT_EQ(orders[4], 0);
  EXPECT_EQ(orders[5], 24);
}

TEST(LightFieldOrientations, RotationsWithIdentityFirst) {
  const auto& rots = LightFieldOrientations();
  for (int i = 0; i < 9; ++i) EXPECT_FLOAT_EQ(rots[0][i], (i % 4 == 0) ? 1.0f : 0.0f);
  for (const auto& m : rots) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        double d = 0;
        for (int k = 0; k < 3; ++k) d += double{m[3 * i + k]} * m[3 * j + k];
        EXPECT_NEAR(d, i == j ? 1.0 : 0.0, 1e-6);
      }
    }
    const double det = double{m[0]} * (m[4] * m[8] - m[5] * m[7]) -
                       double{m[1]} * (m[3] * m[8] - m[5] * m[6]) +
                       double{m[2]} * (m[3] * m[7] - m[4] * m[6]);
    EXPECT_NEAR(det, 1.0, 1e-6);
  }
}

TEST(AllViewDirections, LightFieldMajorAndSpreadEvenly) {
  const std::vector<mesh::Vec3> dirs = AllViewDirections();
  ASSERT_EQ(dirs.size(), size_t{kImages});
  const auto& views = DodecahedronViews();
  for (int k = 0; k < kViews; ++k) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(dirs[k][c], views[k][c], 1e-6);
  }
  const auto& rots = LightFieldOrientations();
  for (int l = 0; l < kLightFields; ++l) {
    for (int k = 0; k < kViews; ++k) {
      const auto& m = rots[l];
      const auto& v = views[k];
      for (int c = 0; c < 3; ++c) {
        EXPECT_NEAR(dirs[l * kViews + k][c],
                    m[3 * c] * v[0] + m[3 * c + 1] * v[1] + m[3 * c + 2] * v[2], 1e-5);
      }
    }
  }
  double min_angle = kPi;
  for (int i = 0; i < kImages; ++i) {
    EXPECT_NEAR(Dot(dirs[i], dirs[i]), 1.0, 1e-5);
    for (int j = i + 1; j < kImages; ++j) {
      min_angle = std::min(min_angle, std::acos(std::min(1.0, std::fabs(Dot(dirs[i], dirs[j])))));
    }
  }
  const double degrees = min_angle * 180 / kPi;
  std::printf("smallest angle between the 100 camera axes: %.3f degrees\n", degrees);
  // The generator reached 9.758 degrees (float rounding of the frozen matrices moves it
  // by far less than 0.01); 10 random orientations typically give 1-3 degrees.
  EXPECT_GT(degrees, 9.75);
}

// The principal-axes frame (descriptor.h ViewFrame::kPrincipalAxes) puts the axes on x, y
// and z and relies on the half-turns about them being among the 60 rotations matched:
// each maps the views onto themselves (up to sign) as one row of the permutations.
TEST(RotationPermutations, HalfTurnsAboutTheCoordinateAxesAreAmongThem) {
  const auto& views = DodecahedronViews();
  const auto& perms = RotationPermutations();
  for (int axis = 0; axis < 3; ++axis) {
    std::array<uint8_t, kViews> perm{};
    for (int k = 0; k < kViews; ++k) {
      mesh::Vec3 turned = views[k];
      for (int i = 0; i < 3; ++i) {
        if (i != axis) turned[i] = -turned[i];
      }
      int found = -1;
      for (int j = 0; j < kViews; ++j) {
        float same = 0, opposite = 0;
        for (int i = 0; i < 3; ++i) {
          same += std::abs(turned[i] - views[j][i]);
          opposite += std::abs(turned[i] + views[j][i]);
        }
        if (std::min(same, opposite) < 1e-5f) found = j;
      }
      ASSERT_GE(found, 0) << "axis " << axis << " view " << k;
      perm[k] = static_cast<uint8_t>(found);
    }
    bool listed = false;
    for (const auto& p : perms) listed = listed || p == perm;
    EXPECT_TRUE(listed) << "axis " << axis;
  }
}

}  // namespace
}  // namespace lightbone::lfd
