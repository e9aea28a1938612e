// Tests of descriptor extraction on real meshes (CGAL samples, rendered with OSMesa) and
// of sketch queries: pose invariance, discrimination, determinism, errors.
#include "common/lfd/descriptor.h"

#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/lfd/cameras.h"
#include "common/lfd/depth.h"
#include "common/lfd/features.h"
#include "common/lfd/match.h"
#include "common/mesh/principal_frame.h"
#include "common/lfd/query_orientations.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::lfd {
namespace {

mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

render::Renderer* R() {
  auto r = render::ThreadRenderer();
  EXPECT_TRUE(r.ok()) << r.status();
  return r.ok() ? *r : nullptr;
}

// A random rotation (uniform quaternion), scale in [0.1, 10] and translation.
mesh::TriangleMesh RandomPose(const mesh::TriangleMesh& m, uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> n(0, 1);
  double q[4];
  double len = 0;
  for (double& c : q) {
    c = n(rng);
    len += c * c;
  }
  len = std::sqrt(len);
  for (double& c : q) c /= len;
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double s = std::exp(std::uniform_real_distribution<double>(std::log(0.1), std::log(10.0))(rng));
  std::array<float, 9> lin = {
      float(s * (1 - 2 * (y * y + z * z))), float(s * 2 * (x * y - w * z)), float(s * 2 * (x * z + w * y)),
      float(s * 2 * (x * y + w * z)), float(s * (1 - 2 * (x * x + z * z))), float(s * 2 * (y * z - w * x)),
      float(s * 2 * (x * z - w * y)), float(s * 2 * (y * z + w * x)), float(s * (1 - 2 * (x * x + y * y)))};
  std::uniform_real_distribution<float> t(-50, 50);
  mesh::TriangleMesh out = m;
  mesh::Transform(lin, {t(rng), t(rng), t(rng)}, &out);
  return out;
}

DescriptorBytes Extract(const mesh::TriangleMesh& m) {
  auto d = ExtractDescriptor(m, R());
  EXPECT_TRUE(d.ok()) << d.status();
  return d.ok() ? *d : DescriptorBytes(kDescriptorBytes, 0);
}

TEST(ExtractDescriptor, SizeDeterminismAndPadding) {
  const mesh::TriangleMesh pig = Load("pig.off");
  const DescriptorBytes a = Extract(pig);
  ASSERT_EQ(a.size(), kDescriptorBytes);
  EXPECT_EQ(Extract(pig), a);
  int nonzero = 0, depth_spread = 0;
  for (int i = 0; i < kImages; ++i) {
    for (int c = kDepthOffset + 2; c < kImageStride; ++c) EXPECT_EQ(a[i * kImageStride + c], 0);
    nonzero += a[i * kImageStride] != 0;  // A_00: covered fraction of the disc
    // Every view of the pig sees its surface in front of the far side of the unit
    // sphere, at varying depth.
    EXPECT_GT(a[i * kImageStride + kDepthOffset], 0) << i;
    depth_spread += a[i * kImageStride + kDepthOffset + 1] != 0;
  }
  EXPECT_EQ(nonzero, kImages);
  EXPECT_EQ(depth_spread, kImages);
}

// The depth statistics the scan converter draws in the silhouettes' pass
// (Renderer::RenderSilhouettes), on CGAL's cube (axis-aligned, corners at distance 1 once
// normalized): seen along an axis, one face at constant depth (1 + 1/sqrt 3) / 2; seen
// along a diagonal, three faces at depths spread over [1/3, 1]. The same with the faces
// turned inside out (the other half of the faces is drawn) and with one face missing
// (an open mesh: every face is drawn); the silhouettes are the same with or without depth.
TEST(DepthStatistics, CubeFacesAndCorners) {
  mesh::TriangleMesh cube = Load("cube.off");
  ASSERT_TRUE(mesh::NormalizeToUnitSphere(&cube).ok());
  mesh::TriangleMesh inverted = cube;
  for (mesh::Face& f : inverted.faces) std::swap(f[1], f[2]);
  const float d = 1.f / std::sqrt(3.f);
  const std::vector<mesh::Vec3> dirs = {{0, 0, 1}, {0, 0, -1}, {d, d, d}, {1, 0, 0}};
  const float face = (1 + 1 / std::sqrt(3.f)) / 2;
  for (const mesh::TriangleMesh* m : {&cube, &inverted}) {
    std::vector<uint8_t> images, plain;
    std::vector<float> s;
    ASSERT_TRUE(R()->RenderSilhouettes(*m, dirs, kImageSize, &images, &s).ok());
    ASSERT_TRUE(R()->RenderSilhouettes(*m, dirs, kImageSize, &plain).ok());
    EXPECT_EQ(images, plain);
    ASSERT_EQ(s.size(), 8u);
    for (int v : {0, 1, 3}) {
      EXPECT_NEAR(s[2 * v], face, 1e-3) << v;
      EXPECT_NEAR(s[2 * v + 1], 0, 1e-3) << v;
    }
    // Along the diagonal each of the three faces spans depths 1 (the nearest corner), 2/3
    // (two corners) and 1/3 (one): mean 2/3.
    EXPECT_NEAR(s[4], 2.f / 3, 0.01);
    EXPECT_GT(s[5], 0.05);
  }
  // Without the two triangles of the face at +z the view from +z sees the inside of the
  // face at -z, at depth (1 - 1/sqrt 3) / 2 over the same square.
  mesh::TriangleMesh open = cube;
  std::vector<mesh::Face> kept;
  for (const mesh::Face& f : open.faces) {
    const bool top = open.vertices[f[0]][2] > 0 && open.vertices[f[1]][2] > 0 &&
                     open.vertices[f[2]][2] > 0;
    if (!top) kept.push_back(f);
  }
  ASSERT_EQ(kept.size() + 2, open.faces.size());
  open.faces = kept;
  std::vector<uint8_t> images;
  std::vector<float> s;
  ASSERT_TRUE(R()->RenderSilhouettes(open, {{0, 0, 1}, {0, 0, -1}}, kImageSize, &images, &s).ok());
  EXPECT_NEAR(s[0], (1 - 1 / std::sqrt(3.f)) / 2, 1e-3);
  EXPECT_NEAR(s[2], face, 1e-3);
  // A view that covers no pixel gives {0, 0}.
  mesh::TriangleMesh tiny = cube;
  for (mesh::Vec3& p : tiny.vertices) {
    for (float& c : p) c *= 1e-4f;
  }
  ASSERT_TRUE(R()->RenderSilhouettes(tiny, {{0, 0, 1}}, kImageSize, &images, &s).ok());
  EXPECT_EQ(s[0], 0);
  EXPECT_EQ(s[1], 0);
  // Quantized: bytes 45, 46 of each record, other bytes untouched.
  std::vector<uint8_t> record(kDescriptorBytes, 7);
  std::vector<float> stats(2 * kImages, 0.f);
  stats[0] = internal::StoredDepthScales()[0];
  stats[1] = internal::StoredDepthScales()[1] / 2;
  WriteDepthBytes(stats, record.data());
  EXPECT_EQ(record[kDepthOffset], 255);
  EXPECT_EQ(record[kDepthOffset + 1], 128);
  EXPECT_EQ(record[kDepthOffset + kImageStride], 0);
  EXPECT_EQ(record[kDepthOffset - 1], 7);
  EXPECT_EQ(record[kDepthOffset + 2], 7);
}

// The paper's premise: a model and a rotated, scaled, translated copy are much closer
// than different models. The copy's alignment is up to ~8 degrees away from the nearest
// of the 6,000 camera alignments (the spread of the frozen orientations), so its distance
// is not 0, but it is far below the distance to any other model.
TEST(ExtractDescriptor, PoseInvariantAndDiscriminative) {
  const std::vector<std::string> names = {"pig.off", "cow.off", "camel.off", "elephant.off",
                                          "man.off", "dino.off", "bunny00.off", "bull.off"};
  std::vector<DescriptorBytes> d;
  for (const auto& n : names) d.push_back(Extract(Load(n)));
  uint32_t min_other = ~0u;
  uint64_t sum_other = 0;
  int pairs = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    for (size_t j = i + 1; j < d.size(); ++j) {
      const uint32_t dist = ModelDistance(d[i].data(), d[j].data());
      min_other = std::min(min_other, dist);
      sum_other += dist;
      ++pairs;
    }
  }
  const double mean_other = static_cast<double>(sum_other) / pairs;
  for (size_t i = 0; i < 3; ++i) {
    const mesh::TriangleMesh m = Load(names[i]);
    for (uint32_t seed : {1u, 2u}) {
      const DescriptorBytes posed = Extract(RandomPose(m, seed + 10 * static_cast<uint32_t>(i)));
      const uint32_t self = ModelDistance(d[i].data(), posed.data());
      std::printf("%s: posed copy %u, nearest other model %u, mean between models %.0f\n",
                  names[i].c_str(), self, min_other, mean_other);
      EXPECT_LT(self, min_other / 2) << names[i] << " seed " << seed;
      // Measured: 2,000-5,500 against a mean of ~22,000 between these models.
      EXPECT_LT(self, mean_other / 3) << names[i] << " seed " << seed;
      // And the posed copy's nearest neighbour among the models is the original.
      uint32_t best = ~0u;
      size_t best_j = 0;
      for (size_t j = 0; j < d.size(); ++j) {
        const uint32_t dist = ModelDistance(posed.data(), d[j].data());
        if (dist < best) {
          best = dist;
          best_j = j;
        }
      }
      EXPECT_EQ(best_j, i);
    }
  }
}

// The principal frame (the default): a rotated, scaled and moved copy of a real mesh is
// far closer to its original than in the model's own frame, where it is only as close as
// the nearest of the 6,000 alignments allows; and no worse for a mesh whose variances are
// nearly equal (cube.off: all three), where the frame is arbitrary.
TEST(ExtractDescriptor, PrincipalFrameMatchesPosedCopiesCloser) {
  ExtractOptions own;
  own.frame = ViewFrame::kModel;
  ExtractOptions all_principal;
  all_principal.frame = ViewFrame::kPrincipalAxes;
  EXPECT_NE(ExtractOptions{}.frame, ViewFrame::kModel);
  uint64_t sum_own = 0, sum_default = 0, sum_principal = 0;
  for (const std::string name : {"pig.off", "camel.off", "elephant.off", "man.off", "cube.off"}) {
    const mesh::TriangleMesh m = Load(name);
    auto gap = mesh::SurfacePrincipalFrame(m);
    ASSERT_TRUE(gap.ok()) << gap.status();
    const bool stable = mesh::SmallestRelativeGap(*gap) > 0.01;
    for (uint32_t seed : {21u, 22u}) {
      const mesh::TriangleMesh posed = RandomPose(m, seed);
      const ExtractOptions frames[3] = {own, ExtractOptions{}, all_principal};
      uint32_t d[3];
      for (int k = 0; k < 3; ++k) {
        auto a = ExtractDescriptor(m, R(), frames[k]);
        auto b = ExtractDescriptor(posed, R(), frames[k]);
        ASSERT_TRUE(a.ok() && b.ok());
        d[k] = ModelDistance(a->data(), b->data());
      }
      std::printf("%s seed %u (gap %.3f): posed copy in the model's frame %u, default %u, "
                  "all light fields principal %u\n",
                  name.c_str(), seed, mesh::SmallestRelativeGap(*gap), d[0], d[1], d[2]);
      // Light field 0 sees the same views; only the pixel grid differs.
      if (stable) {
        EXPECT_LT(d[1] * 2, d[0]) << name << " seed " << seed;
        EXPECT_LT(d[2] * 2, d[0]) << name << " seed " << seed;
      } else {
        // The other alignments still search: at most a little worse than the model frame.
        EXPECT_LT(d[1], d[0] * 1.5 + 100) << name << " seed " << seed;
      }
      sum_own += d[0];
      sum_default += d[1];
      sum_principal += d[2];
    }
  }
  std::printf("sum over posed copies: model frame %llu, default %llu, all principal %llu\n",
              static_cast<unsigned long long>(sum_own), static_cast<unsigned long long>(sum_default),
              static_cast<unsigned long long>(sum_principal));
  EXPECT_LT(sum_default * 3, sum_own);
  EXPECT_EQ(*ParseViewFrame("model"), ViewFrame::kModel);
  EXPECT_EQ(*ParseViewFrame("pca"), ViewFrame::kPrincipalAxes);
  EXPECT_EQ(*ParseViewFrame("pca0"), ViewFrame::kPrincipalFirst);
  EXPECT_EQ(ParseViewFrame("up").status().code(), absl::StatusCode::kInvalidArgument);
}

// The OSMesa route (the paper's OpenGL rendering) and Lightbone's scan converter draw the
// same silhouettes up to pixels whose centers lie exactly on an edge, so a model's two
// descriptors are far closer to each other than to a rotated copy of the model.
TEST(ExtractDescriptor, OsMesaAndScanConverterAgree) {
  ExtractOptions osmesa;
  osmesa.silhouettes = SilhouetteRenderer::kOsMesa;
  for (const std::string name : {"pig.off", "elephant.off", "cube.off"}) {
    const mesh::TriangleMesh m = Load(name);
    const DescriptorBytes raster = Extract(m);
    auto gl = ExtractDescriptor(m, R(), osmesa);
    ASSERT_TRUE(gl.ok()) << gl.status();
    const uint32_t between = ModelDistance(raster.data(), gl->data());
    const uint32_t posed = ModelDistance(raster.data(), Extract(RandomPose(m, 7)).data());
    std::printf("%s: raster vs osmesa %u, vs a posed copy %u\n", name.c_str(), between, posed);
    EXPECT_LT(between * 4, posed + 4) << name;
  }
  EXPECT_EQ(*ParseSilhouetteRenderer("osmesa"), SilhouetteRenderer::kOsMesa);
  EXPECT_EQ(*ParseSilhouetteRenderer("raster"), SilhouetteRenderer::kScanConverter);
  EXPECT_EQ(ParseSilhouetteRenderer("vulkan").status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(ExtractDescriptor, RejectsInvalidMeshes) {
  mesh::TriangleMesh empty;
  EXPECT_EQ(ExtractDescriptor(empty, R()).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh bad;
  bad.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  bad.faces = {{0, 1, 7}};
  EXPECT_EQ(ExtractDescriptor(bad, R()).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh point;
  point.vertices = {{1, 1, 1}, {1, 1, 1}, {1, 1, 1}};
  point.faces = {{0, 1, 2}};
  EXPECT_EQ(ExtractDescriptor(point, R()).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh nan = bad;
  nan.faces = {{0, 1, 2}};
  nan.vertices[1][0] = std::nanf("");
  EXPECT_EQ(ExtractDescriptor(nan, R()).status().code(), absl::StatusCode::kInvalidArgument);
  mesh::TriangleMesh ok = nan;
  ok.vertices[1][0] = 1;
  EXPECT_EQ(ExtractDescriptor(ok, nullptr).status().code(), absl::StatusCode::kInvalidArgument);
  // A flat triangle is a valid, if thin, model.
  EXPECT_TRUE(ExtractDescriptor(ok, R()).ok());
}

// Query orientations: proper rotations, orientation 0 the identity, and the nearest
// alignment a match tries gets closer to a random rotation as orientations are added.
TEST(QueryOrientations, RotationsAndAlignmentError) {
  for (int o = 0; o < kMaxQueryOrientations; ++o) {
    const std::array<float, 9> q = QueryOrientation(o);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += double{q[3 * i + k]} * q[3 * j + k];
        EXPECT_NEAR(dot, i == j ? 1.0 : 0.0, 1e-6) << o;
      }
    }
    const double det = q[0] * (q[4] * q[8] - q[5] * q[7]) - q[1] * (q[3] * q[8] - q[5] * q[6]) +
                       q[2] * (q[3] * q[7] - q[4] * q[6]);
    EXPECT_NEAR(det, 1.0, 1e-5) << o;
  }
  const std::array<float, 9> eye = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  const std::array<float, 9> zero{};
  EXPECT_EQ(QueryOrientation(0), eye);
  EXPECT_EQ(QueryOrientation(kMaxQueryOrientations), zero);
  const std::array<double, 9> identity = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  EXPECT_NEAR(AlignmentErrorDegrees(identity, 1), 0.0, 1e-3);
  // Random rotations (uniform quaternions): mean error falls with more orientations, and
  // each set contains the previous one so no rotation gets worse.
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 1);
  double mean[3] = {0, 0, 0};
  const int samples = 60;
  for (int s = 0; s < samples; ++s) {
    double q[4], len = 0;
    for (double& c : q) {
      c = n(rng);
      len += c * c;
    }
    for (double& c : q) c /= std::sqrt(len);
    const double w = q[0], x = q[1], y = q[2], z = q[3];
    const std::array<double, 9> r = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
                                      2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                                      2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)};
    const double e1 = AlignmentErrorDegrees(r, 1), e4 = AlignmentErrorDegrees(r, 4),
                 e16 = AlignmentErrorDegrees(r, 16);
    EXPECT_LE(e4, e1 + 1e-9);
    EXPECT_LE(e16, e4 + 1e-9);
    EXPECT_LT(e1, 18.0);  // the frozen light fields' worst case is ~17 degrees
    mean[0] += e1 / samples;
    mean[1] += e4 / samples;
    mean[2] += e16 / samples;
  }
  std::printf("mean alignment error: 1 orientation %.2f, 4: %.2f, 16: %.2f degrees\n", mean[0],
              mean[1], mean[2]);
  EXPECT_LT(mean[1], 0.8 * mean[0]);
  EXPECT_LT(mean[2], 0.6 * mean[0]);
}

TEST(ExtractQueryDescriptors, FirstIsTheStoredDescriptorOthersAreTurned) {
  const mesh::TriangleMesh pig = Load("pig.off");
  auto all = ExtractQueryDescriptors(pig, R(), 3);
  ASSERT_TRUE(all.ok()) << all.status();
  ASSERT_EQ(all->size(), 3u);
  EXPECT_EQ((*all)[0], Extract(pig));  // byte for byte
  for (const DescriptorBytes& d : *all) EXPECT_EQ(d.size(), kDescriptorBytes);
  EXPECT_NE((*all)[1], (*all)[0]);
  EXPECT_NE((*all)[2], (*all)[1]);
  // Each is the descriptor of the same model: closer to it than to another model.
  const DescriptorBytes cow = Extract(Load("cow.off"));
  for (int o = 1; o < 3; ++o) {
    EXPECT_LT(ModelDistance((*all)[o].data(), (*all)[0].data()),
              ModelDistance((*all)[o].data(), cow.data()) / 2)
        << o;
  }
  // Turning the cameras by Q_o equals turning the model by Q_o^T, in the model's frame
  // (in the principal frame turning the model changes nothing).
  ExtractOptions own;
  own.frame = ViewFrame::kModel;
  auto own_all = ExtractQueryDescriptors(pig, R(), 2, own);
  ASSERT_TRUE(own_all.ok()) << own_all.status();
  const std::array<float, 9> q = QueryOrientation(1);
  const std::array<float, 9> qt = {q[0], q[3], q[6], q[1], q[4], q[7], q[2], q[5], q[8]};
  mesh::TriangleMesh turned = pig;
  mesh::Transform(qt, {0, 0, 0}, &turned);
  auto turned_d = ExtractDescriptor(turned, R(), own);
  ASSERT_TRUE(turned_d.ok()) << turned_d.status();
  const uint32_t same = ModelDistance(turned_d->data(), (*own_all)[1].data());
  auto posed_d = ExtractDescriptor(RandomPose(pig, 5), R(), own);
  ASSERT_TRUE(posed_d.ok()) << posed_d.status();
  const uint32_t posed = ModelDistance((*own_all)[0].data(), posed_d->data());
  std::printf("turned model vs turned cameras %u; a posed copy %u\n", same, posed);
  EXPECT_LT(same * 4, posed);
  EXPECT_EQ(ExtractQueryDescriptors(pig, R(), 0).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ExtractQueryDescriptors(pig, R(), kMaxQueryOrientations + 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ExtractQueryDescriptors(mesh::TriangleMesh{}, R(), 2).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ExtractQueryDescriptors(pig, nullptr, 2).status().code(),
            absl::StatusCode::kInvalidArgument);
}

// The point of query orientations: rotated copies of real meshes are matched closer to
// their originals (the smallest distance over 8 orientations vs the stored one alone).
// In the model's frame: in the principal frame light field 0 already aligns them.
TEST(ExtractQueryDescriptors, RotatedCopiesMatchCloserWithMoreOrientations) {
  uint64_t one = 0, eight = 0;
  ExtractOptions own;
  own.frame = ViewFrame::kModel;
  for (const std::string name : {"pig.off", "camel.off", "elephant.off"}) {
    const mesh::TriangleMesh m = Load(name);
    auto original_d = ExtractDescriptor(m, R(), own);
    ASSERT_TRUE(original_d.ok()) << original_d.status();
    const DescriptorBytes& original = *original_d;
    for (uint32_t seed : {11u, 12u, 13u}) {
      auto all = ExtractQueryDescriptors(RandomPose(m, seed), R(), 8, own);
      ASSERT_TRUE(all.ok()) << all.status();
      uint32_t best = ~0u;
      for (const DescriptorBytes& d : *all) best = std::min(best, ModelDistance(d.data(), original.data()));
      const uint32_t first = ModelDistance((*all)[0].data(), original.data());
      EXPECT_LE(best, first);
      one += first;
      eight += best;
    }
  }
  std::printf("sum of distances to the originals: 1 orientation %llu, 8 orientations %llu\n",
              static_cast<unsigned long long>(one), static_cast<unsigned long long>(eight));
  EXPECT_LT(eight, one * 0.85);
}

// The eroded query descriptor: the last element, orientation 0's silhouettes eroded
// before the features; and the point of it: catalogue chairs and tables with vertex noise
// (3 % of the diagonal, the robustness evaluation's) come out closer to their clean
// originals when the smaller of the two distances is taken.
TEST(ExtractQueryDescriptors, ErodedVariantBringsNoisyQueriesCloser) {
  const std::string root = lightbone::testing::FurnitureRoot() + "/Scopia/scopia/";
  uint64_t plain_sum = 0, min_sum = 0;
  int closer = 0, models = 0;
  for (const std::string name : {"ext_chair", "ext_table", "silla_teca", "black_table", "chair3",
                                 "chair4", "chair", "table3"}) {
    const std::string path = root + name + "/" + name + ".obj";
    ASSERT_TRUE(lightbone::testing::Exists(path)) << lightbone::testing::MissingDataHint(path);
    auto m = mesh::LoadMeshFile(path);
    ASSERT_TRUE(m.ok()) << m.status();
    const DescriptorBytes original = Extract(*m);
    auto noisy = mesh::JitterVertices(*m, 100 + models);
    ASSERT_TRUE(noisy.ok()) << noisy.status();
    auto all = ExtractQueryDescriptors(*noisy, R(), 1, {}, 2);
    ASSERT_TRUE(all.ok()) << all.status();
    ASSERT_EQ(all->size(), 2u);
    EXPECT_EQ((*all)[0], Extract(*noisy));
    std::vector<float> depth;
    auto images = internal::RenderModelViews(*noisy, R(), 0, {}, &depth);
    ASSERT_TRUE(images.ok()) << images.status();
    FeatureOptions eroded;
    eroded.erosion = 2;
    EXPECT_EQ((*all)[1], internal::DescribeViews(*images, eroded, &depth));
    const uint32_t plain = ModelDistance((*all)[0].data(), original.data());
    const uint32_t best = std::min(plain, ModelDistance((*all)[1].data(), original.data()));
    std::printf("%s: noisy query to its original %u, with the eroded descriptor %u\n",
                name.c_str(), plain, best);
    plain_sum += plain;
    min_sum += best;
    closer += best < plain;
    ++models;
  }
  EXPECT_GE(closer, 6);
  EXPECT_LT(min_sum, plain_sum * 0.9);
  const mesh::TriangleMesh pig = Load("pig.off");
  EXPECT_EQ(ExtractQueryDescriptors(pig, R(), 1, {}, -1).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ExtractQueryDescriptors(pig, R(), 1, {}, kMaxQueryErosion + 1).status().code(),
            absl::StatusCode::kInvalidArgument);
  auto three = ExtractQueryDescriptors(pig, R(), 2, {}, 1);  // orientations, then eroded
  ASSERT_TRUE(three.ok()) << three.status();
  ASSERT_EQ(three->size(), 3u);
  auto two = ExtractQueryDescriptors(pig, R(), 2);
  ASSERT_TRUE(two.ok());
  EXPECT_EQ((*three)[0], (*two)[0]);
  EXPECT_EQ((*three)[1], (*two)[1]);
  EXPECT_NE((*three)[2], (*two)[0]);
}

std::string Png(const cv::Mat& img) {
  std::vector<uint8_t> buf;
  EXPECT_TRUE(cv::imencode(".png", img, buf));
  return std::string(buf.begin(), buf.end());
}

// A rendered silhouette as a user would draw it: black on white, larger canvas, offset.
cv::Mat AsDrawing(const std::vector<uint8_t>& silhouette, bool outline_only) {
  cv::Mat s(kImageSize, kImageSize, CV_8U, const_cast<uint8_t*>(silhouette.data()));
  cv::Mat big;
  cv::resize(s, big, cv::Size(600, 600), 0, 0, cv::INTER_NEAREST);
  cv::Mat page(800, 700, CV_8U, cv::Scalar(255));
  if (outline_only) {
    std::vector<std::vector<cv::Point>> contours;
    cv::findContours(big, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
    cv::Mat ink(600, 600, CV_8U, cv::Scalar(255));
    cv::drawContours(ink, contours, -1, cv::Scalar(0), 4);
    ink.copyTo(page(cv::Rect(40, 120, 600, 600)));
  } else {
    cv::Mat ink = 255 - big;
    ink.copyTo(page(cv::Rect(40, 120, 600, 600)));
  }
  return page;
}

// In the model's frame: this side view is 3.7 degrees from a view of light field 0 there
// (in the default frame that light field follows the principal axes, and the cow's side
// view is nearer the elephant's; the random views below cover the default).
TEST(Sketch, RenderedSilhouetteFindsItsModel) {
  const std::vector<std::string> names = {"pig.off", "cow.off", "camel.off", "elephant.off",
                                          "man.off", "dino.off"};
  ExtractOptions own;
  own.frame = ViewFrame::kModel;
  std::vector<DescriptorBytes> d;
  for (const auto& n : names) {
    auto m = ExtractDescriptor(Load(n), R(), own);
    ASSERT_TRUE(m.ok()) << m.status();
    d.push_back(*m);
  }
  // A side view of the cow.
  mesh::TriangleMesh cow = Load("cow.off");
  ASSERT_TRUE(mesh::NormalizeToUnitSphere(&cow).ok());
  std::vector<uint8_t> view;
  const float c = std::cos(0.3f), s = std::sin(0.3f);
  ASSERT_TRUE(R()->RenderSilhouettes(cow, {{c, 0.f, s}}, kImageSize, &view).ok());
  for (bool outline : {false, true}) {
    auto sketch = ExtractSketch({Png(AsDrawing(view, outline))});
    ASSERT_TRUE(sketch.ok()) << sketch.status();
    ASSERT_EQ(sketch->size(), size_t{kImageStride});
    size_t best = 0;
    uint32_t best_d = ~0u;
    for (size_t i = 0; i < d.size(); ++i) {
      const uint32_t dist = SketchDistance(sketch->data(), 1, d[i].data());
      if (dist < best_d) {
        best_d = dist;
        best = i;
      }
    }
    EXPECT_EQ(names[best], "cow.off") << (outline ? "outline" : "filled");
  }
}

// Sketches from random directions (none a camera direction) find their model about as
// often with the default frame as with every light field in the model's own frame.
TEST(Sketch, RandomViewsFindTheirModelAsInTheModelFrame) {
  const std::vector<std::string> names = {"pig.off", "cow.off", "camel.off", "elephant.off",
                                          "man.off", "dino.off"};
  ExtractOptions own;
  own.frame = ViewFrame::kModel;
  std::vector<DescriptorBytes> def, mod;
  std::vector<mesh::TriangleMesh> meshes;
  for (const auto& n : names) {
    meshes.push_back(Load(n));
    def.push_back(Extract(meshes.back()));
    auto m = ExtractDescriptor(meshes.back(), R(), own);
    ASSERT_TRUE(m.ok()) << m.status();
    mod.push_back(*m);
    ASSERT_TRUE(mesh::NormalizeToUnitSphere(&meshes.back()).ok());
  }
  std::mt19937 rng(17);
  std::normal_distribution<float> g(0, 1);
  int found_default = 0, found_model = 0, total = 0;
  for (size_t i = 0; i < names.size(); ++i) {
    for (int k = 0; k < 8; ++k) {
      mesh::Vec3 dir = {g(rng), g(rng), g(rng)};
      const float len = std::sqrt(dir[0] * dir[0] + dir[1] * dir[1] + dir[2] * dir[2]);
      for (float& x : dir) x /= len;
      std::vector<uint8_t> view;
      ASSERT_TRUE(R()->RenderSilhouettes(meshes[i], {dir}, kImageSize, &view).ok());
      auto sketch = ExtractSketch({Png(AsDrawing(view, false))});
      ASSERT_TRUE(sketch.ok()) << sketch.status();
      auto nearest = [&](const std::vector<DescriptorBytes>& set) {
        size_t best = 0;
        uint32_t best_d = ~0u;
        for (size_t j = 0; j < set.size(); ++j) {
          const uint32_t dist = SketchDistance(sketch->data(), 1, set[j].data());
          if (dist < best_d) {
            best_d = dist;
            best = j;
          }
        }
        return best;
      };
      found_default += nearest(def) == i;
      found_model += nearest(mod) == i;
      ++total;
    }
  }
  std::printf("random-view sketches finding their model: default frame %d, model frame %d of %d\n",
              found_default, found_model, total);
  EXPECT_GE(found_default, found_model - total / 10);
  EXPECT_GE(found_default * 2, total);
}

TEST(Sketch, OutlineIsFilledAndCentered) {
  cv::Mat page(300, 500, CV_8U, cv::Scalar(255));
  cv::rectangle(page, cv::Rect(50, 100, 200, 100), cv::Scalar(0), 3);  // 2:1 outline
  auto sil = SketchToSilhouette(Png(page));
  ASSERT_TRUE(sil.ok()) << sil.status();
  cv::Mat m(kImageSize, kImageSize, CV_8U, sil->data());
  const cv::Rect box = cv::boundingRect(m);
  // Scaled to fit with a 5% margin: width ~ 230, height ~ 115, centered, filled.
  EXPECT_NEAR(box.width, 230, 3);
  EXPECT_NEAR(box.height, 116, 3);
  EXPECT_NEAR(box.x + box.width / 2.0, 128, 2);
  EXPECT_NEAR(box.y + box.height / 2.0, 128, 2);
  EXPECT_NEAR(cv::countNonZero(m), box.area(), box.area() * 0.01);
  // White ink on black works the same (the border's tone is the paper).
  auto inverted = SketchToSilhouette(Png(255 - page));
  ASSERT_TRUE(inverted.ok());
  EXPECT_EQ(*inverted, *sil);
}

TEST(Sketch, LargeFilledShapeIsTheDrawing) {
  // The ink covers 80% of the page: still the drawing, because the border is paper.
  cv::Mat page(200, 200, CV_8U, cv::Scalar(255));
  cv::rectangle(page, cv::Rect(10, 10, 180, 180), cv::Scalar(0), cv::FILLED);
  cv::circle(page, {100, 100}, 30, cv::Scalar(255), cv::FILLED);  // a hole: filled too
  auto sil = SketchToSilhouette(Png(page));
  ASSERT_TRUE(sil.ok()) << sil.status();
  cv::Mat m(kImageSize, kImageSize, CV_8U, sil->data());
  const cv::Rect box = cv::boundingRect(m);
  EXPECT_NEAR(box.width, 230, 3);
  EXPECT_NEAR(box.height, 230, 3);
  EXPECT_NEAR(cv::countNonZero(m), box.area(), box.area() * 0.01);
}

TEST(Sketch, BadInputsAreInvalidArgument) {
  EXPECT_EQ(SketchToSilhouette("").status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(SketchToSilhouette("not an image at all").status().code(),
            absl::StatusCode::kInvalidArgument);
  cv::Mat blank(100, 100, CV_8U, cv::Scalar(255));
  EXPECT_EQ(SketchToSilhouette(Png(blank)).status().code(), absl::StatusCode::kInvalidArgument);
  // A PNG whose header claims 100000 x 100000 pixels is refused before decoding.
  cv::Mat small(8, 8, CV_8U, cv::Scalar(0));
  small.at<uint8_t>(3, 3) = 255;
  std::string bomb = Png(small);
  for (int i = 0; i < 2; ++i) {  // width, height at bytes 16..23, big-endian
    const uint32_t v = 100000;
    for (int b = 0; b < 4; ++b) bomb[16 + 4 * i + b] = static_cast<char>((v >> (24 - 8 * b)) & 0xFF);
  }
  auto st = SketchToSilhouette(bomb);
  EXPECT_EQ(st.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(st.status().message()).find("larger than"), std::string::npos);
  // Truncated PNG.
  EXPECT_EQ(SketchToSilhouette(Png(small).substr(0, 40)).status().code(),
            absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(ExtractSketch({}).status().code(), absl::StatusCode::kInvalidArgument);
  auto multi = ExtractSketch({Png(255 - small), "junk"});
  EXPECT_EQ(multi.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(multi.status().message()).find("sketch 1"), std::string::npos);
  // JPEG decodes too.
  std::vector<uint8_t> jpg;
  cv::Mat page(200, 200, CV_8U, cv::Scalar(255));
  cv::circle(page, {100, 100}, 50, cv::Scalar(0), cv::FILLED);
  ASSERT_TRUE(cv::imencode(".jpg", page, jpg));
  EXPECT_TRUE(SketchToSilhouette(std::string(jpg.begin(), jpg.end())).ok());
}

}  // namespace
}  // namespace lightbone::lfd
