#include "common/mesh/perturb.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <set>
#include <string>
#include <vector>

#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/topology.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::mesh {
namespace {

using lightbone::testing::CgalMesh;
using lightbone::testing::Exists;
using lightbone::testing::MissingDataHint;

const std::vector<std::string>& TestMeshes() {
  static const std::vector<std::string> names = {"pig.off", "elephant.off", "cube.off",
                                                 "tripod.off"};
  return names;
}

TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

double Distance(const Vec3& a, const Vec3& b) {
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = double(a[k]) - b[k];
    d2 += d * d;
  }
  return std::sqrt(d2);
}

double Diagonal(const TriangleMesh& m) {
  const Bounds b = ComputeBounds(m);
  return Distance(b.min, b.max);
}

// Mesh equality, exact.
bool Same(const TriangleMesh& a, const TriangleMesh& b) {
  return a.vertices == b.vertices && a.faces == b.faces;
}

TEST(PerturbTest, SimilarityKeepsEdgeRatiosAndFaces) {
  for (const std::string& name : TestMeshes()) {
    const TriangleMesh mesh = Load(name);
    ASSERT_FALSE(mesh.faces.empty()) << name;
    const double diagonal = Diagonal(mesh);
    std::set<float> scales;
    bool saw_mirror = false;
    bool saw_proper = false;
    for (uint64_t seed = 0; seed < 8; ++seed) {
      SimilarityParams p;
      auto out = RandomSimilarity(mesh, seed, {}, &p);
      ASSERT_TRUE(out.ok()) << name << ": " << out.status();
      ASSERT_TRUE(Validate(*out).ok()) << name;
      EXPECT_EQ(out->FaceCount(), mesh.FaceCount());
      EXPECT_EQ(out->VertexCount(), mesh.VertexCount());
      const double s = std::abs(double(p.scale));
      EXPECT_GE(s, 0.1 * (1 - 1e-6));
      EXPECT_LE(s, 10 * (1 + 1e-6));
      for (int k = 0; k < 3; ++k) EXPECT_LE(std::abs(p.translation[k]), 10 * diagonal * 1.0001);
      scales.insert(p.scale);
      (p.scale < 0 ? saw_mirror : saw_proper) = true;
      // Every edge is scaled by |s|: edge length ratios are kept. Tolerance covers float
      // rounding of output coordinates, whose size is up to ~|s| * sqrt(3) * |p| + 10 *
      // diagonal.
      const Bounds b = ComputeBounds(mesh);
      double extent = 0;
      for (int k = 0; k < 3; ++k) {
        extent = std::max({extent, std::abs(double(b.min[k])), std::abs(double(b.max[k]))});
      }
      const double tolerance = 2e-6 * (s * 2 * extent + 10 * diagonal);
      size_t checked = 0;
      for (size_t f = 0; f < mesh.faces.size(); f += 7) {
        const Face& a = mesh.faces[f];
        const Face& b2 = out->faces[f];
        // Same triangle, possibly with reversed winding.
        EXPECT_EQ(a[0], b2[0]);
        EXPECT_EQ(std::set<uint32_t>(a.begin(), a.end()),
                  std::set<uint32_t>(b2.begin(), b2.end()));
        const double before = Distance(mesh.vertices[a[0]], mesh.vertices[a[1]]);
        const double after = Distance(out->vertices[a[0]], out->vertices[a[1]]);
        EXPECT_NEAR(after, s * before, tolerance) << name << " seed " << seed << " face " << f;
        ++checked;
      }
      EXPECT_GT(checked, 0u);
      // Orientation kept (normals outwards) even when mirrored: for a closed mesh the
      // signed volume keeps its sign and scales by |s|^3.
      if (name == "cube.off") {  // closed: the volume does not depend on the origin
        const double v0 = SignedVolume(mesh);
        const double v1 = SignedVolume(*out);
        EXPECT_GT(v0 * v1, 0) << name << " seed " << seed;
        EXPECT_NEAR(v1 / v0, s * s * s, 1e-2 * s * s * s) << name << " seed " << seed;
      }
    }
    EXPECT_GT(scales.size(), 4u) << "scales must differ between seeds";
    EXPECT_TRUE(saw_mirror && saw_proper) << name << ": 8 seeds gave one sign only";
  }
}

TEST(PerturbTest, SimilarityRotationIsProperAndOrthonormal) {
  const TriangleMesh mesh = Load("pig.off");
  for (uint64_t seed = 100; seed < 120; ++seed) {
    SimilarityParams p;
    ASSERT_TRUE(RandomSimilarity(mesh, seed, {}, &p).ok());
    const auto& r = p.rotation;
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        double dot = 0;
        for (int k = 0; k < 3; ++k) dot += double(r[3 * i + k]) * r[3 * j + k];
        EXPECT_NEAR(dot, i == j ? 1.0 : 0.0, 1e-6);
      }
    }
    const double det = r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6]) +
                       r[2] * (r[3] * r[7] - r[4] * r[6]);
    EXPECT_NEAR(det, 1.0, 1e-5);
  }
}

TEST(PerturbTest, NoMirrorWhenDisallowed) {
  const TriangleMesh mesh = Load("pig.off");
  SimilarityOptions options;
  options.allow_mirror = false;
  for (uint64_t seed = 0; seed < 16; ++seed) {
    SimilarityParams p;
    auto out = RandomSimilarity(mesh, seed, options, &p);
    ASSERT_TRUE(out.ok());
    EXPECT_GT(p.scale, 0);
    EXPECT_EQ(out->faces, mesh.faces);
  }
}

TEST(PerturbTest, DeterministicBySeed) {
  const TriangleMesh mesh = Load("pig.off");
  for (Perturbation p : {Perturbation::kSimilarity, Perturbation::kNoise, Perturbation::kNoiseAxis,
                         Perturbation::kDecimate}) {
    auto a = ApplyPerturbation(p, mesh, 42);
    auto b = ApplyPerturbation(p, mesh, 42);
    auto c = ApplyPerturbation(p, mesh, 43);
    ASSERT_TRUE(a.ok() && b.ok() && c.ok()) << PerturbationName(p);
    EXPECT_TRUE(Same(*a, *b)) << PerturbationName(p);
    EXPECT_FALSE(Same(*a, *c)) << PerturbationName(p);
    EXPECT_FALSE(Same(*a, mesh)) << PerturbationName(p);
  }
}

TEST(PerturbTest, JitterIsBoundedAndNotTrivial) {
  for (const std::string& name : TestMeshes()) {
    const TriangleMesh mesh = Load(name);
    const double diagonal = Diagonal(mesh);
    const double bound = 0.03 * diagonal;
    auto out = JitterVertices(mesh, 7);
    ASSERT_TRUE(out.ok()) << out.status();
    ASSERT_TRUE(Validate(*out).ok());
    EXPECT_EQ(out->faces, mesh.faces);
    ASSERT_EQ(out->VertexCount(), mesh.VertexCount());
    double max_offset = 0;
    double sum = 0;
    size_t n = 0;
    for (size_t v = 0; v < mesh.vertices.size(); ++v) {
      for (int k = 0; k < 3; ++k) {
        const double d = double(out->vertices[v][k]) - mesh.vertices[v][k];
        max_offset = std::max(max_offset, std::abs(d));
        sum += d;
        ++n;
      }
    }
    EXPECT_LE(max_offset, bound * (1 + 1e-5) + 1e-6 * diagonal) << name;
    if (mesh.vertices.size() >= 100) {
      // Uniform on [-a, a]: the largest of many offsets comes close to a, the mean to 0.
      EXPECT_GT(max_offset, 0.9 * bound) << name;
      EXPECT_LT(std::abs(sum / double(n)), 0.1 * bound) << name;
    }
  }
  // Per-axis extents: a flat model stays flat; each axis moves within its own 3%.
  TriangleMesh flat = Load("pig.off");
  for (Vec3& p : flat.vertices) p[2] = 0.25f * p[2] + 1.0f;  // squash z to a quarter
  const Bounds fb = ComputeBounds(flat);
  NoiseOptions axis;
  axis.per_axis_extent = true;
  auto jittered = JitterVertices(flat, 11, axis);
  ASSERT_TRUE(jittered.ok());
  double max_axis[3] = {0, 0, 0};
  for (size_t v = 0; v < flat.vertices.size(); ++v) {
    for (int k = 0; k < 3; ++k) {
      max_axis[k] = std::max(max_axis[k], std::abs(double(jittered->vertices[v][k]) -
                                                   flat.vertices[v][k]));
    }
  }
  for (int k = 0; k < 3; ++k) {
    const double extent = double(fb.max[k]) - fb.min[k];
    EXPECT_LE(max_axis[k], 0.03 * extent * (1 + 1e-5) + 1e-6) << "axis " << k;
    EXPECT_GT(max_axis[k], 0.9 * 0.03 * extent) << "axis " << k;
  }
  EXPECT_LT(max_axis[2], 0.5 * max_axis[0] + 0.5 * max_axis[1]);  // z is the thin axis

  // Amplitude 0: nothing moves.
  const TriangleMesh pig = Load("pig.off");
  NoiseOptions none;
  none.amplitude = 0;
  auto same = JitterVertices(pig, 1, none);
  ASSERT_TRUE(same.ok());
  EXPECT_TRUE(Same(*same, pig));
}

// A catalogue model stored with its own vertices per face (office_box.obj: 584 "v" lines
// for 586 faces, so the loader keeps a copy of each corner per face): the jitter moves
// the copies of a corner together and the surface stays connected where it was, while
// moving each copy on its own tears every seam open.
TEST(PerturbTest, JitterMovesCoincidentVerticesTogether) {
  const std::string path =
      lightbone::testing::FurnitureRoot() + "/Scopia/scopia/office_box/office_box.obj";
  ASSERT_TRUE(lightbone::testing::Exists(path)) << lightbone::testing::MissingDataHint(path);
  auto loaded = LoadMeshFile(path);
  ASSERT_TRUE(loaded.ok()) << loaded.status();
  const TriangleMesh& mesh = *loaded;
  std::set<std::array<float, 3>> distinct(mesh.vertices.begin(), mesh.vertices.end());
  ASSERT_LT(distinct.size(), mesh.vertices.size() / 2) << "the model should repeat corners";
  const SurfaceTopology before = ComputeSurfaceTopology(mesh, VertexIdentity::kPosition);

  auto together = JitterVertices(mesh, 3);
  ASSERT_TRUE(together.ok()) << together.status();
  for (size_t a = 0; a < mesh.vertices.size(); ++a) {
    for (size_t b = a + 1; b < mesh.vertices.size(); ++b) {
      if (mesh.vertices[a] != mesh.vertices[b]) continue;
      ASSERT_EQ(together->vertices[a], together->vertices[b]) << a << " " << b;
    }
  }
  std::set<std::array<float, 3>> moved(together->vertices.begin(), together->vertices.end());
  EXPECT_EQ(moved.size(), distinct.size());  // every corner moved, none merged
  const SurfaceTopology kept = ComputeSurfaceTopology(*together, VertexIdentity::kPosition);
  EXPECT_EQ(kept.boundary_loops, before.boundary_loops);
  EXPECT_EQ(kept.components, before.components);
  EXPECT_EQ(kept.genus, before.genus);

  NoiseOptions apart;
  apart.move_coincident_together = false;
  auto torn = JitterVertices(mesh, 3, apart);
  ASSERT_TRUE(torn.ok()) << torn.status();
  const SurfaceTopology soup = ComputeSurfaceTopology(*torn, VertexIdentity::kPosition);
  EXPECT_GT(soup.components, 10 * before.components);
  EXPECT_GT(soup.boundary_loops, before.boundary_loops + 100);

  // Without repeated positions both modes draw the same offsets.
  const TriangleMesh pig = Load("pig.off");
  auto a = JitterVertices(pig, 5);
  auto b = JitterVertices(pig, 5, apart);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_TRUE(Same(*a, *b));
}

TEST(PerturbTest, DecimationRemovesRoundedFractionAndUnusedVertices) {
  for (const std::string& name : TestMeshes()) {
    const TriangleMesh mesh = Load(name);
    const size_t faces = mesh.FaceCount();
    const size_t expected = faces - static_cast<size_t>(std::llround(0.2 * double(faces)));
    auto out = DeleteRandomFaces(mesh, 3);
    ASSERT_TRUE(out.ok()) << out.status();
    ASSERT_TRUE(Validate(*out).ok()) << name;
    EXPECT_EQ(out->FaceCount(), expected) << name;
    // Every kept face is an original face (same corner positions), in original order,
    // and every vertex is referenced.
    std::vector<bool> used(out->VertexCount(), false);
    size_t cursor = 0;
    for (const Face& f : out->faces) {
      for (uint32_t i : f) used[i] = true;
      bool found = false;
      while (cursor < faces && !found) {
        const Face& o = mesh.faces[cursor++];
        found = mesh.vertices[o[0]] == out->vertices[f[0]] &&
                mesh.vertices[o[1]] == out->vertices[f[1]] &&
                mesh.vertices[o[2]] == out->vertices[f[2]];
      }
      ASSERT_TRUE(found) << name << ": a kept face is not an original face in order";
    }
    for (size_t v = 0; v < used.size(); ++v) EXPECT_TRUE(used[v]) << name << " vertex " << v;
    EXPECT_LE(out->VertexCount(), mesh.VertexCount());
  }
}

TEST(PerturbTest, DecimationNeverLeavesZeroFaces) {
  TriangleMesh one;
  one.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {5, 5, 5}};
  one.faces = {{0, 1, 2}};
  DecimateOptions all;
  all.fraction = 1;
  auto out = DeleteRandomFaces(one, 9, all);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(out->FaceCount(), 1u);
  EXPECT_EQ(out->VertexCount(), 3u);  // the unreferenced vertex is dropped
  const TriangleMesh cube = Load("cube.off");
  auto most = DeleteRandomFaces(cube, 9, all);
  ASSERT_TRUE(most.ok());
  EXPECT_EQ(most->FaceCount(), 1u);
  EXPECT_EQ(most->VertexCount(), 3u);
  EXPECT_TRUE(Validate(*most).ok());
}

TEST(PerturbTest, DecimationSubsetsDifferBySeed) {
  const TriangleMesh pig = Load("pig.off");
  auto a = DeleteRandomFaces(pig, 1);
  auto b = DeleteRandomFaces(pig, 2);
  ASSERT_TRUE(a.ok() && b.ok());
  EXPECT_EQ(a->FaceCount(), b->FaceCount());
  EXPECT_FALSE(Same(*a, *b));
}

TEST(PerturbTest, BadInputAndOptionsAreClearErrors) {
  TriangleMesh empty;
  EXPECT_EQ(RandomSimilarity(empty, 1).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(JitterVertices(empty, 1).status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_EQ(DeleteRandomFaces(empty, 1).status().code(), absl::StatusCode::kInvalidArgument);
  TriangleMesh bad_index;
  bad_index.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  bad_index.faces = {{0, 1, 7}};
  const absl::Status s = DeleteRandomFaces(bad_index, 1).status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("index 7"), std::string::npos) << s;

  const TriangleMesh pig = Load("pig.off");
  SimilarityOptions zero_scale;
  zero_scale.min_scale = 0;
  EXPECT_EQ(RandomSimilarity(pig, 1, zero_scale).status().code(),
            absl::StatusCode::kInvalidArgument);
  SimilarityOptions inverted;
  inverted.min_scale = 5;
  inverted.max_scale = 2;
  EXPECT_EQ(RandomSimilarity(pig, 1, inverted).status().code(),
            absl::StatusCode::kInvalidArgument);
  NoiseOptions nan_noise;
  nan_noise.amplitude = std::nanf("");
  EXPECT_EQ(JitterVertices(pig, 1, nan_noise).status().code(), absl::StatusCode::kInvalidArgument);
  DecimateOptions over;
  over.fraction = 1.5;
  EXPECT_EQ(DeleteRandomFaces(pig, 1, over).status().code(), absl::StatusCode::kInvalidArgument);
}

TEST(PerturbTest, NamesRoundTrip) {
  for (Perturbation p : {Perturbation::kSimilarity, Perturbation::kNoise, Perturbation::kNoiseAxis,
                         Perturbation::kDecimate}) {
    auto parsed = ParsePerturbation(PerturbationName(p));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, p);
  }
  const absl::Status s = ParsePerturbation("rotate").status();
  EXPECT_EQ(s.code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(std::string(s.message()).find("rotate"), std::string::npos);
}

// The perturbed mesh survives the OFF round trip the CLI sends to the cluster.
TEST(PerturbTest, PerturbedMeshRoundTripsThroughOff) {
  const TriangleMesh pig = Load("pig.off");
  for (Perturbation p : {Perturbation::kSimilarity, Perturbation::kNoise, Perturbation::kNoiseAxis,
                         Perturbation::kDecimate}) {
    auto out = ApplyPerturbation(p, pig, 5);
    ASSERT_TRUE(out.ok());
    auto back = LoadMeshFromMemory(ToOffString(*out), "perturbed.off");
    ASSERT_TRUE(back.ok()) << PerturbationName(p) << ": " << back.status();
    EXPECT_EQ(back->FaceCount(), out->FaceCount());
    EXPECT_EQ(back->VertexCount(), out->VertexCount());
  }
}

}  // namespace
}  // namespace lightbone::mesh
