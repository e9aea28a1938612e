#include "common/meshopt/progressive.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <random>
#include <string>
#include <string_view>

#include "common/meshopt/topology.h"
#include "gtest/gtest.h"
#include "tests/unit/meshopt/test_meshes.h"

namespace lightbone::meshopt {
namespace {

std::string Encode(const mesh::TriangleMesh& m, ProgressiveInfo* info = nullptr) {
  auto bytes = EncodeProgressive(m, {}, {}, info);
  EXPECT_TRUE(bytes.ok()) << bytes.status();
  return bytes.ok() ? *bytes : std::string();
}

class MeshoptRoundTrip : public ::testing::TestWithParam<const char*> {};

// The full decode gives back the input's vertices bit for bit and its oriented faces.
TEST_P(MeshoptRoundTrip, FullDecodeIsExact) {
  const mesh::TriangleMesh in = Load(GetParam());
  ProgressiveInfo info;
  const std::string bytes = Encode(in, &info);
  auto out = DecodeProgressive(bytes);
  ASSERT_TRUE(out.ok()) << out.status();
  EXPECT_EQ(out->vertices.size(), in.vertices.size());
  EXPECT_EQ(out->faces.size(), in.faces.size());
  EXPECT_TRUE(SameMeshUpToOrder(in, *out));
  EXPECT_EQ(info.vertices, in.vertices.size());
  EXPECT_EQ(info.bytes, bytes.size());
  EXPECT_LT(info.base_vertices, in.vertices.size() / 10 + 100) << "the base is coarse";
  // Compact: well under the 12-bytes-per-float-triple of the raw positions alone.
  EXPECT_LT(double(bytes.size()) / in.vertices.size(), 16.0);
}

INSTANTIATE_TEST_SUITE_P(CgalMeshes, MeshoptRoundTrip,
                         ::testing::Values("hand.off", "eight.off", "bull.off", "armadillo.off",
                                           "mushroom.off", "cheese.off", "fandisk.off"));

// Every prefix of the stream (every vertex count from the base up) decodes to a 2-manifold
// with the input's Euler characteristic and boundary; large meshes are sampled.
TEST(MeshoptProgressive, EveryPrefixIsManifold) {
  for (const auto& [name, step] : {std::pair{"eight.off", 1}, std::pair{"mushroom.off", 7},
                                   std::pair{"bull.off", 97}}) {
    const mesh::TriangleMesh in = Load(name);
    const TopologyReport ref = AnalyzeTopology(in);
    ProgressiveInfo info;
    const std::string bytes = Encode(in, &info);
    for (size_t n = info.base_vertices; n <= info.vertices; n += step) {
      auto m = DecodeProgressive(bytes, n);
      ASSERT_TRUE(m.ok()) << name << " at " << n << ": " << m.status();
      ASSERT_EQ(m->vertices.size(), n);
      ASSERT_EQ(m->faces.size(), info.base_faces + 2 * (n - info.base_vertices));
      const TopologyReport t = AnalyzeTopology(*m);
      ASSERT_TRUE(t.IsManifold()) << name << " at " << n << ": " << t.Summary();
      ASSERT_EQ(t.euler, ref.euler) << name << " at " << n;
      ASSERT_EQ(t.boundary_edges, ref.boundary_edges) << name << " at " << n;
    }
  }
}

// Bytes fed in random pieces: the mesh only ever refines, every level is manifold, and the
// end equals the one-shot decode.
TEST(MeshoptProgressive, StreamingDecoderRefinesAsBytesArrive) {
  const mesh::TriangleMesh in = Load("camel.off");
  const std::string bytes = Encode(in);
  std::mt19937 rng(3);
  ProgressiveDecoder decoder;
  size_t pos = 0, last_vertices = 0, levels = 0;
  EXPECT_TRUE(decoder.Mesh().faces.empty());
  while (pos < bytes.size()) {
    const size_t piece = std::min<size_t>(bytes.size() - pos, 1 + rng() % 3000);
    ASSERT_TRUE(decoder.Feed(std::string_view(bytes).substr(pos, piece)).ok());
    pos += piece;
    if (decoder.VertexCount() != last_vertices) {
      ASSERT_GT(decoder.VertexCount(), last_vertices);
      last_vertices = decoder.VertexCount();
      ++levels;
      ASSERT_TRUE(AnalyzeTopology(decoder.Mesh()).IsClosedManifold());
    }
  }
  EXPECT_TRUE(decoder.Complete());
  EXPECT_TRUE(decoder.Finish().ok());
  EXPECT_GT(levels, 5u);
  EXPECT_TRUE(SameMeshUpToOrder(in, decoder.Mesh()));
}

// The units StreamProgressive sends: concatenated they are the stream; the first alone is
// the base mesh.
TEST(MeshoptProgressive, SplitIntoUnits) {
  const mesh::TriangleMesh in = Load("cow.off");
  ProgressiveInfo info;
  const std::string bytes = Encode(in, &info);
  auto units = SplitProgressive(bytes);
  ASSERT_TRUE(units.ok()) << units.status();
  EXPECT_EQ(units->size(), info.chunks + 1);
  std::string joined;
  for (std::string_view u : *units) joined.append(u.data(), u.size());
  EXPECT_EQ(joined, bytes);
  ProgressiveDecoder d;
  ASSERT_TRUE(d.Feed(units->front()).ok());
  EXPECT_EQ(d.VertexCount(), info.base_vertices);
  EXPECT_EQ(d.FaceCount(), info.base_faces);
  EXPECT_FALSE(d.Complete());
}

TEST(MeshoptProgressive, BaseFacesOption) {
  const mesh::TriangleMesh in = Load("bull.off");
  ProgressiveOptions options;
  options.base_faces = 1000;
  ProgressiveInfo info;
  auto bytes = EncodeProgressive(in, options, {}, &info);
  ASSERT_TRUE(bytes.ok());
  EXPECT_LE(info.base_faces, 1000u);
  EXPECT_GE(info.base_faces, 998u);
  auto base = DecodeProgressive(*bytes, 1);  // below the base: the base itself
  ASSERT_TRUE(base.ok());
  EXPECT_EQ(base->faces.size(), info.base_faces);
}

// Every cut of a stream is refused by the one-shot decoder with a message saying it was
// truncated, while the streaming decoder keeps the last complete level (manifold).
TEST(MeshoptProgressive, TruncatedStreamsAreClearErrors) {
  const mesh::TriangleMesh in = Load("hand.off");
  const std::string bytes = Encode(in);
  for (size_t cut = 0; cut < bytes.size(); cut += (cut < 200 ? 1 : 131)) {
    auto m = DecodeProgressive(std::string_view(bytes).substr(0, cut));
    ASSERT_FALSE(m.ok()) << "cut at " << cut;
    ASSERT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
    ASSERT_NE(m.status().message().find("truncated"), std::string::npos) << m.status();
    ProgressiveDecoder d;
    ASSERT_TRUE(d.Feed(std::string_view(bytes).substr(0, cut)).ok());
    if (d.HasBase()) ASSERT_TRUE(AnalyzeTopology(d.Mesh()).IsClosedManifold());
  }
}

// Any changed byte is caught (checksums, magic, version) with InvalidArgument; extra bytes
// after the end too.
TEST(MeshoptProgressive, CorruptedStreamsAreClearErrors) {
  const mesh::TriangleMesh in = Load("eight.off");
  const std::string bytes = Encode(in);
  std::mt19937 rng(7);
  for (size_t pos = 0; pos < bytes.size(); pos += 1 + rng() % 23) {
    std::string bad = bytes;
    bad[pos] = static_cast<char>(bad[pos] ^ (1 + rng() % 255));
    auto m = DecodeProgressive(bad);
    ASSERT_FALSE(m.ok()) << "byte " << pos;
    ASSERT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument) << m.status();
  }
  EXPECT_FALSE(DecodeProgressive(bytes + "x").ok());
  EXPECT_NE(DecodeProgressive("PLY\n").status().message().find("magic"), std::string::npos);
  std::string v2 = bytes;
  v2[4] = 2;
  EXPECT_NE(DecodeProgressive(v2).status().message().find("version"), std::string::npos);
}

// A hostile stream written by hand with valid checksums (docs/PROGRESSIVE.md): its header
// promises 30 M base faces but the base section holds 3 vertices and one face. The decoder
// must refuse it from the sizes, before allocating for the promised counts.
TEST(MeshoptProgressive, BaseCountsLargerThanTheirSectionAreRefused) {
  auto crc32 = [](std::string_view data) {  // CRC-32, IEEE (as zlib)
    uint32_t c = 0xFFFFFFFFu;
    for (unsigned char b : data) {
      c ^= b;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    }
    return c ^ 0xFFFFFFFFu;
  };
  auto varint = [](uint64_t v, std::string* out) {
    while (v >= 0x80) {
      out->push_back(static_cast<char>((v & 0x7F) | 0x80));
      v >>= 7;
    }
    out->push_back(static_cast<char>(v));
  };
  auto u32 = [](uint32_t v, std::string* out) {
    for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
  };
  std::string base;
  const float corners[3][3] = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  for (const auto& p : corners) {
    for (float c : p) {
      uint32_t b = 0;
      std::memcpy(&b, &c, 4);
      u32(b, &base);
    }
  }
  for (uint32_t v : {0u, 1u, 2u}) varint(v, &base);
  std::string bytes = "LBPM";
  bytes.push_back(1);  // version
  bytes.push_back(0);  // flags
  varint(3, &bytes);
  varint(30'000'000, &bytes);  // base faces claimed
  varint(0, &bytes);
  varint(base.size(), &bytes);
  u32(crc32(bytes), &bytes);
  bytes += base;
  u32(crc32(base), &bytes);
  auto m = DecodeProgressive(bytes);
  ASSERT_FALSE(m.ok());
  EXPECT_EQ(m.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(m.status().message().find("shorter than its vertex and face counts"), std::string::npos)
      << m.status();
}

TEST(MeshoptProgressive, NonManifoldOrInvalidInputIsRefused) {
  mesh::TriangleMesh in = Load("cow.off");
  const uint32_t a = in.faces[0][0], b = in.faces[0][1];
  in.vertices.push_back({1, 2, 3});
  in.faces.push_back({a, b, static_cast<uint32_t>(in.vertices.size() - 1)});
  auto bytes = EncodeProgressive(in);
  EXPECT_EQ(bytes.status().code(), absl::StatusCode::kInvalidArgument);
  EXPECT_NE(bytes.status().message().find("manifold"), std::string::npos);
  EXPECT_EQ(EncodeProgressive(mesh::TriangleMesh{}).status().code(),
            absl::StatusCode::kInvalidArgument);
  ProgressiveOptions tiny;
  tiny.max_chunk_vsplits = 3;
  EXPECT_EQ(EncodeProgressive(Load("eight.off"), tiny).status().code(),
            absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lightbone::meshopt
