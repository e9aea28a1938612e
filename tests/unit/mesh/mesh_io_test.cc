#include "common/mesh/mesh_io.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "absl/strings/escaping.h"
#include "absl/strings/str_cat.h"
#include "common/mesh/mesh.h"
#include "gtest/gtest.h"
#include "tests/util/test_data.h"

namespace lightbone::mesh {
namespace {

std::string ReadAll(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good()) << testing::MissingDataHint(path);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The triangles as corner positions, each rotated to start at its smallest corner
// (orientation kept), sorted: equal for the same geometry in any face or vertex order.
std::vector<std::array<Vec3, 3>> SortedTriangles(const TriangleMesh& m) {
  std::vector<std::array<Vec3, 3>> keys;
  for (const Face& f : m.faces) {
    std::array<Vec3, 3> k = {m.vertices[f[0]], m.vertices[f[1]], m.vertices[f[2]]};
    std::rotate(k.begin(), std::min_element(k.begin(), k.end()), k.end());
    keys.push_back(k);
  }
  std::sort(keys.begin(), keys.end());
  return keys;
}

// Same triangles in the same order, each up to a rotation of its corners, coordinates
// within `tol` (text formats go through assimp's fast float parser, which may differ
// from a correctly rounded one in the last digit).
void ExpectSameTriangles(const TriangleMesh& a, const TriangleMesh& b, float tol = 0) {
  ASSERT_EQ(a.FaceCount(), b.FaceCount());
  auto near = [tol](const Vec3& p, const Vec3& q) {
    for (int k = 0; k < 3; ++k) {
      if (std::fabs(p[k] - q[k]) > tol * std::max(1.0f, std::fabs(p[k]))) return false;
    }
    return true;
  };
  size_t bad = 0;
  size_t first_bad = 0;
  for (size_t f = 0; f < a.FaceCount(); ++f) {
    bool match = false;
    for (int r = 0; r < 3 && !match; ++r) {
      match = true;
      for (int k = 0; k < 3; ++k) {
        match = match && near(a.vertices[a.faces[f][k]], b.vertices[b.faces[f][(k + r) % 3]]);
      }
    }
    if (!match && bad++ == 0) first_bad = f;
  }
  EXPECT_EQ(bad, 0u) << "first differing face " << first_bad;
}

// Independent reader for the plain OFF files of the CGAL samples (triangles and
// polygons fanned), to check what assimp gives.
TriangleMesh ReadOffByHand(const std::string& path) {
  std::ifstream in(path);
  std::string word;
  in >> word;
  size_t nv = 0, nf = 0, ne = 0;
  in >> nv >> nf >> ne;
  TriangleMesh m;
  m.vertices.resize(nv);
  for (Vec3& p : m.vertices) in >> p[0] >> p[1] >> p[2];
  for (size_t f = 0; f < nf; ++f) {
    size_t n = 0;
    in >> n;
    std::vector<uint32_t> idx(n);
    for (uint32_t& i : idx) in >> i;
    std::string rest;
    std::getline(in, rest);  // optional colors
    for (size_t k = 1; k + 1 < n; ++k) m.faces.push_back({idx[0], idx[k], idx[k + 1]});
  }
  return m;
}

std::string AsciiStl(const TriangleMesh& m) {
  std::string s = "solid lightbone\n";
  char buf[200];
  for (const Face& f : m.faces) {
    s += " facet normal 0 0 0\n  outer loop\n";
    for (uint32_t i : f) {
      const Vec3& p = m.vertices[i];
      std::snprintf(buf, sizeof(buf), "   vertex %.9g %.9g %.9g\n", p[0], p[1], p[2]);
      s += buf;
    }
    s += "  endloop\n endfacet\n";
  }
  return s + "endsolid lightbone\n";
}

std::string BinaryStl(const TriangleMesh& m) {
  std::string s(80, ' ');
  const uint32_t n = static_cast<uint32_t>(m.faces.size());
  s.append(reinterpret_cast<const char*>(&n), 4);
  for (const Face& f : m.faces) {
    const float normal[3] = {0, 0, 0};
    s.append(reinterpret_cast<const char*>(normal), 12);
    for (uint32_t i : f) s.append(reinterpret_cast<const char*>(m.vertices[i].data()), 12);
    s.append(2, '\0');
  }
  return s;
}

std::string AsciiPly(const TriangleMesh& m) {
  std::string s = absl::StrCat("ply\nformat ascii 1.0\nelement vertex ", m.vertices.size(),
                               "\nproperty float x\nproperty float y\nproperty float z\n",
                               "element face ", m.faces.size(),
                               "\nproperty list uchar int vertex_indices\nend_header\n");
  char buf[200];
  for (const Vec3& p : m.vertices) {
    std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g\n", p[0], p[1], p[2]);
    s += buf;
  }
  for (const Face& f : m.faces) s += absl::StrCat("3 ", f[0], " ", f[1], " ", f[2], "\n");
  return s;
}

std::string BinaryPly(const TriangleMesh& m) {
  std::string s = absl::StrCat(
      "ply\nformat binary_little_endian 1.0\nelement vertex ", m.vertices.size(),
      "\nproperty float x\nproperty float y\nproperty float z\nelement face ",
      m.faces.size(), "\nproperty list uchar int vertex_indices\nend_header\n");
  for (const Vec3& p : m.vertices) s.append(reinterpret_cast<const char*>(p.data()), 12);
  for (const Face& f : m.faces) {
    s.push_back(3);
    for (uint32_t i : f) {
      const int32_t v = static_cast<int32_t>(i);
      s.append(reinterpret_cast<const char*>(&v), 4);
    }
  }
  return s;
}

// glTF 2.0 with one mesh drawn by two nodes, the second translated by `offset`. The
// buffer is a data URI (gltf) or the BIN chunk (glb).
std::string Gltf(const TriangleMesh& m, const Vec3& offset, bool binary) {
  std::string bin;
  for (const Vec3& p : m.vertices) bin.append(reinterpret_cast<const char*>(p.data()), 12);
  const size_t vbytes = bin.size();
  for (const Face& f : m.faces) bin.append(reinterpret_cast<const char*>(f.data()), 12);
  const size_t ibytes = bin.size() - vbytes;
  const Bounds b = ComputeBounds(m);
  const std::string uri =
      binary ? "" : absl::StrCat(",\"uri\":\"data:application/octet-stream;base64,",
                                 absl::Base64Escape(bin), "\"");
  std::string json = absl::StrCat(
      "{\"asset\":{\"version\":\"2.0\"},\"scene\":0,\"scenes\":[{\"nodes\":[0,1]}],",
      "\"nodes\":[{\"mesh\":0},{\"mesh\":0,\"translation\":[", offset[0], ",", offset[1],
      ",", offset[2], "]}],",
      "\"meshes\":[{\"primitives\":[{\"attributes\":{\"POSITION\":0},\"indices\":1,",
      "\"mode\":4}]}],",
      "\"buffers\":[{\"byteLength\":", bin.size(), uri, "}],",
      "\"bufferViews\":[{\"buffer\":0,\"byteOffset\":0,\"byteLength\":", vbytes,
      ",\"target\":34962},{\"buffer\":0,\"byteOffset\":", vbytes, ",\"byteLength\":",
      ibytes, ",\"target\":34963}],",
      "\"accessors\":[{\"bufferView\":0,\"componentType\":5126,\"count\":",
      m.vertices.size(), ",\"type\":\"VEC3\",\"min\":[", b.min[0], ",", b.min[1], ",",
      b.min[2], "],\"max\":[", b.max[0], ",", b.max[1], ",", b.max[2], "]},",
      "{\"bufferView\":1,\"componentType\":5125,\"count\":", m.faces.size() * 3,
      ",\"type\":\"SCALAR\"}]}");
  if (!binary) return json;
  while (json.size() % 4 != 0) json.push_back(' ');
  while (bin.size() % 4 != 0) bin.push_back('\0');
  auto u32 = [](uint32_t v) { return std::string(reinterpret_cast<const char*>(&v), 4); };
  const uint32_t total = 12 + 8 + json.size() + 8 + bin.size();
  return "glTF" + u32(2) + u32(total) + u32(json.size()) + "JSON" + json +
         u32(bin.size()) + std::string("BIN\0", 4) + bin;
}

TriangleMesh Load(const std::string& path) {
  absl::StatusOr<TriangleMesh> m = LoadMeshFile(path);
  EXPECT_TRUE(m.ok()) << path << ": " << m.status();
  return m.ok() ? *std::move(m) : TriangleMesh{};
}

void ExpectError(const absl::StatusOr<TriangleMesh>& r, const std::string& what,
                 const std::string& needle = "") {
  ASSERT_FALSE(r.ok()) << what << " loaded with " << r->FaceCount() << " faces";
  EXPECT_TRUE(r.status().code() == absl::StatusCode::kInvalidArgument ||
              r.status().code() == absl::StatusCode::kResourceExhausted)
      << what << ": " << r.status();
  EXPECT_FALSE(r.status().message().empty()) << what;
  if (!needle.empty()) {
    EXPECT_NE(std::string(r.status().message()).find(needle), std::string::npos)
        << what << ": " << r.status();
  }
}

TEST(MeshIoTest, CgalOffFilesMatchAnIndependentReader) {
  for (const char* name : {"cube.off", "pig.off", "elephant.off", "armadillo.off",
                           "sphere.off", "cube_quad.off"}) {
    SCOPED_TRACE(name);
    const std::string path = testing::CgalMesh(name);
    const TriangleMesh m = Load(path);
    const TriangleMesh ref = ReadOffByHand(path);
    EXPECT_EQ(m.FaceCount(), ref.FaceCount());
    EXPECT_LE(m.VertexCount(), ref.VertexCount());
    EXPECT_TRUE(Validate(m).ok());
    ExpectSameTriangles(m, ref);
  }
  const TriangleMesh cube = Load(testing::CgalMesh("cube.off"));
  EXPECT_EQ(cube.VertexCount(), 8u);
  EXPECT_EQ(cube.FaceCount(), 12u);
}

TEST(MeshIoTest, MultiPartFurnitureObjFromDiskAndMemory) {
  const std::string path = testing::FurnitureRoot() + "/Scopia/scopia/bed1/bed1.obj";
  const TriangleMesh disk = Load(path);
  ASSERT_GT(disk.FaceCount(), 100u);
  const std::string bytes = ReadAll(path);
  // The OBJ has several groups ('g'/'o' lines): all of them are merged.
  size_t groups = 0;
  for (size_t p = 0; (p = bytes.find("\ng ", p)) != std::string::npos; ++p) ++groups;
  for (size_t p = 0; (p = bytes.find("\no ", p)) != std::string::npos; ++p) ++groups;
  EXPECT_GT(groups, 1u);
  size_t face_lines = 0;
  for (size_t p = 0; (p = bytes.find("\nf ", p)) != std::string::npos; ++p) ++face_lines;
  EXPECT_GE(disk.FaceCount(), face_lines);  // polygons become one or more triangles
  absl::StatusOr<TriangleMesh> mem = LoadMeshFromMemory(bytes, "bed1.obj");
  ASSERT_TRUE(mem.ok()) << mem.status();
  EXPECT_EQ(mem->FaceCount(), disk.FaceCount());
  // Parts come in another order (grouped by material on disk), the geometry is equal.
  EXPECT_TRUE(SortedTriangles(*mem) == SortedTriangles(disk));
  // Without a name the format is guessed from the content.
  absl::StatusOr<TriangleMesh> guessed = LoadMeshFromMemory(bytes, "");
  ASSERT_TRUE(guessed.ok()) << guessed.status();
  EXPECT_EQ(guessed->FaceCount(), disk.FaceCount());
}

TEST(MeshIoTest, ObjFromMemoryNeverReadsOtherFiles) {
  const std::string obj =
      "mtllib /etc/passwd\nmtllib missing.mtl\nusemtl a\n"
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nl 1 4\np 3\n";
  absl::StatusOr<TriangleMesh> m = LoadMeshFromMemory(obj, "t.obj");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->FaceCount(), 2u);  // the line and the point are dropped
  EXPECT_EQ(m->VertexCount(), 4u);
}

// Two-vertex 'f' records (degenerate faces some exporters write for edges) sit in the
// same group as triangles; assimp's OBJ importer does not flag them as lines and its
// validation used to refuse the file. They are dropped, the triangles kept.
TEST(MeshIoTest, ObjWithTwoVertexFacesKeepsItsTriangles) {
  const std::string obj =
      "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 4\nf 1 2 4\nf 2 3\n";
  absl::StatusOr<TriangleMesh> m = LoadMeshFromMemory(obj, "edges.obj");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->FaceCount(), 2u);
  // The catalogue's models of this kind load with their triangles.
  for (const std::string name : {"coffee_table", "tv", "little_lamp2", "vase5"}) {
    const std::string path =
        testing::FurnitureRoot() + "/Scopia/scopia/" + name + "/" + name + ".obj";
    absl::StatusOr<TriangleMesh> f = LoadMeshFile(path);
    ASSERT_TRUE(f.ok()) << name << ": " << f.status();
    EXPECT_GT(f->FaceCount(), 100u) << name;
  }
}

TEST(MeshIoTest, PlyFiles) {
  const TriangleMesh sphere = Load(testing::CgalMesh("sphere.ply"));
  EXPECT_GT(sphere.FaceCount(), 100u);
  // b9.ply is a point cloud (22300 vertices, 0 faces): no triangles, a clear error.
  ExpectError(LoadMeshFile(testing::CgalMesh("b9.ply")), "b9.ply", "no faces");
  const TriangleMesh pig = Load(testing::CgalMesh("pig.off"));
  for (bool binary : {false, true}) {
    const std::string ply = binary ? BinaryPly(pig) : AsciiPly(pig);
    absl::StatusOr<TriangleMesh> back = LoadMeshFromMemory(ply, "pig.ply");
    ASSERT_TRUE(back.ok()) << back.status();
    SCOPED_TRACE(binary ? "binary" : "ascii");
    ExpectSameTriangles(*back, pig, binary ? 0 : 1e-6f);
  }
}

TEST(MeshIoTest, PlyVariants) {
  // Big endian, double coordinates with normals, a ushort-counted uchar index list on
  // quads, an extra element before and after, extra list property on faces.
  std::string be =
      "ply\nformat binary_big_endian 1.0\ncomment hand made\nelement camera 1\n"
      "property float f\nelement vertex 4\nproperty double x\nproperty double y\n"
      "property double z\nproperty float nx\nelement face 1\n"
      "property list ushort uchar vertex_index\nproperty list uchar int flags\n"
      "element material 2\nproperty uchar r\nend_header\n";
  auto put = [&be](const void* p, size_t n) {
    const char* c = static_cast<const char*>(p);
    for (size_t i = n; i-- > 0;) be.push_back(c[i]);  // host little endian -> big
  };
  const float cam = 1.5f;
  put(&cam, 4);
  const double xyz[4][3] = {{0, 0, 0}, {1, 0, 0}, {1, 1, 0}, {0, 1, 0}};
  for (const auto& v : xyz) {
    for (double c : v) put(&c, 8);
    const float nx = 0;
    put(&nx, 4);
  }
  const uint16_t four = 4;
  put(&four, 2);
  for (uint8_t i : {0, 1, 2, 3}) be.push_back(char(i));
  be.push_back(char(2));  // flags list: two ints
  const int32_t flag = 7;
  put(&flag, 4);
  put(&flag, 4);
  be += "ab";  // the two materials
  absl::StatusOr<TriangleMesh> m = LoadMeshFromMemory(be, "q.ply");
  ASSERT_TRUE(m.ok()) << m.status();
  EXPECT_EQ(m->VertexCount(), 4u);
  ASSERT_EQ(m->FaceCount(), 2u);
  EXPECT_EQ(m->vertices[2], (Vec3{1, 1, 0}));
  EXPECT_EQ(m->faces[1], (Face{0, 2, 3}));
  ExpectError(LoadMeshFromMemory(be.substr(0, be.size() - 1), "q.ply"), "material cut",
              "truncated");

  // Headers that made assimp 5.2 crash or hang.
  const std::string tail = "element face 1\nproperty list uchar int vertex_indices\n"
                           "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
  ExpectError(LoadMeshFromMemory("ply\nformat ascii 1.0\nelement vertex 3\n"
                                 "property floOt x\nproperty float y\nproperty float z\n" +
                                     tail, "t.ply"),
              "unknown type", "floOt");
  ExpectError(LoadMeshFromMemory("ply\nformat ascii 1.0\nelement vertex 3\n"
                                 "propertygfloat x\nproperty float y\nproperty float z\n" +
                                     tail, "t.ply"),
              "mangled keyword", "propertygfloat");
  ExpectError(LoadMeshFromMemory("ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\n"
                                 "property float y\nproperty float z\nelement face 1\n"
                                 "proerty list uchar int vertex_indices.end_header\n0 0 0\n",
                                 "t.ply"),
              "no end_header", "proerty");
  // The same file, well formed, loads.
  ASSERT_TRUE(LoadMeshFromMemory("ply\nformat ascii 1.0\nelement vertex 3\n"
                                 "property float x\nproperty float y\nproperty float z\n" +
                                     tail, "t.ply").ok());
  ExpectError(LoadMeshFromMemory("ply\nformat ascii 1.0\nelement vertex 3\n"
                                 "property float x\nproperty float y\nproperty float z\n"
                                 "element face 1\nproperty list uchar int vertex_indices\n"
                                 "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 5\n", "t.ply"),
              "bad index", "index 5");
}

TEST(MeshIoTest, StlRoundTrip) {
  const TriangleMesh pig = Load(testing::CgalMesh("pig.off"));
  for (bool binary : {false, true}) {
    const std::string stl = binary ? BinaryStl(pig) : AsciiStl(pig);
    absl::StatusOr<TriangleMesh> back = LoadMeshFromMemory(stl, "pig.stl");
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->FaceCount(), pig.FaceCount());
    // STL stores every corner separately; welding gives back the shared vertices.
    EXPECT_EQ(back->VertexCount(), pig.VertexCount());
    SCOPED_TRACE(binary ? "binary" : "ascii");
    ExpectSameTriangles(*back, pig, binary ? 0 : 1e-6f);
  }
  const TriangleMesh cgal_stl = Load(testing::CgalMesh("sphere.stl"));
  EXPECT_GT(cgal_stl.FaceCount(), 100u);
}

TEST(MeshIoTest, GltfAndGlbMergeNodesWithTheirTransforms) {
  const TriangleMesh pig = Load(testing::CgalMesh("pig.off"));
  const Vec3 offset{4, 0, -2};
  TriangleMesh expected = pig;
  TriangleMesh moved = pig;
  Transform({1, 0, 0, 0, 1, 0, 0, 0, 1}, offset, &moved);
  const uint32_t base = static_cast<uint32_t>(expected.vertices.size());
  expected.vertices.insert(expected.vertices.end(), moved.vertices.begin(),
                           moved.vertices.end());
  for (Face f : moved.faces) expected.faces.push_back({f[0] + base, f[1] + base, f[2] + base});
  for (bool binary : {false, true}) {
    SCOPED_TRACE(binary ? "glb" : "gltf");
    const std::string file = Gltf(pig, offset, binary);
    absl::StatusOr<TriangleMesh> back =
        LoadMeshFromMemory(file, binary ? "pig.glb" : "pig.gltf");
    ASSERT_TRUE(back.ok()) << back.status();
    EXPECT_EQ(back->FaceCount(), 2 * pig.FaceCount());
    ExpectSameTriangles(*back, expected);
  }
}

TEST(MeshIoTest, OffWriterRoundTripsExactly) {
  TriangleMesh m = Load(testing::CgalMesh("elephant.off"));
  ASSERT_TRUE(NormalizeToUnitSphere(&m).ok());  // non-trivial floats
  const std::string off = ToOffString(m);
  EXPECT_EQ(off.rfind("OFF\n", 0), 0u);
  absl::StatusOr<TriangleMesh> back = LoadMeshFromMemory(off, "e.off");
  ASSERT_TRUE(back.ok()) << back.status();
  ExpectSameTriangles(*back, m);
  const std::string path = ::testing::TempDir() + "/lightbone_mesh_io_test.off";
  ASSERT_TRUE(SaveOff(m, path).ok());
  EXPECT_EQ(ReadAll(path), off);
  ExpectSameTriangles(Load(path), m);
  std::remove(path.c_str());
  EXPECT_FALSE(SaveOff(m, "/nonexistent-dir/x.off").ok());
}

TEST(MeshIoTest, OffVariants) {
  const char* kVariants[] = {
      // counts on the keyword line, CRLF, comments, colors after vertices and faces
      "OFF 4 2 0\r\n0 0 0\r\n1 0 0\r\n0 1 0\r\n1 1 0\r\n3 0 1 2\r\n3 1 3 2\r\n",
      "# made by hand\nCOFF\n# counts\n4 2 5\n0 0 0 255 0 0 255\n1 0 0 0 255 0 255\n"
      "0 1 0 0 0 255 255\n1 1 0 9 9 9 255\n\n3 0 1 2 1 0 0\n3 1 3 2 # last\n",
      // one quad, fanned into two triangles
      "OFF\n4 1 0\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n4 0 1 2 3\n",
  };
  for (const char* text : kVariants) {
    absl::StatusOr<TriangleMesh> m = LoadMeshFromMemory(text, "v.off");
    ASSERT_TRUE(m.ok()) << text << ": " << m.status();
    EXPECT_EQ(m->VertexCount(), 4u);
    EXPECT_EQ(m->FaceCount(), 2u);
  }
  // Guessed from the content without a name.
  EXPECT_TRUE(LoadMeshFromMemory(kVariants[0], "").ok());
  ExpectError(LoadMeshFromMemory("OFF BINARY\n1 1 0\n", "b.off"), "binary OFF", "binary");
  ExpectError(LoadMeshFromMemory("OFF\n3 1 0\n0 0 0\n1 0\n0 1 0\n3 0 1 2\n", "s.off"),
              "short vertex", "vertex 1");
  ExpectError(LoadMeshFromMemory("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1\n", "f.off"),
              "short face", "face 0");
  ExpectError(LoadMeshFromMemory("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 -1 2\n", "n.off"),
              "negative index", "face 0");
  ExpectError(LoadMeshFromMemory("OFF\nx y z\n", "c.off"), "bad counts", "counts");
}

// Formats other than OFF/PLY/OBJ/STL are parsed by assimp in a child process.
TEST(MeshIoTest, ColladaLoadsInTheSandboxWithNodeTransforms) {
  const std::string dae =
      "<?xml version=\"1.0\"?>\n"
      "<COLLADA xmlns=\"http://www.collada.org/2005/11/COLLADASchema\" version=\"1.4.1\">"
      "<asset><up_axis>Y_UP</up_axis></asset>"
      "<library_geometries><geometry id=\"g\"><mesh>"
      "<source id=\"p\"><float_array id=\"pa\" count=\"9\">0 0 0 1 0 0 0 1 0</float_array>"
      "<technique_common><accessor source=\"#pa\" count=\"3\" stride=\"3\">"
      "<param name=\"X\" type=\"float\"/><param name=\"Y\" type=\"float\"/>"
      "<param name=\"Z\" type=\"float\"/></accessor></technique_common></source>"
      "<vertices id=\"v\"><input semantic=\"POSITION\" source=\"#p\"/></vertices>"
      "<triangles count=\"1\"><input semantic=\"VERTEX\" source=\"#v\" offset=\"0\"/>"
      "<p>0 1 2</p></triangles></mesh></geometry></library_geometries>"
      "<library_visual_scenes><visual_scene id=\"s\"><node id=\"n\">"
      "<matrix>1 0 0 5 0 1 0 0 0 0 1 0 0 0 0 1</matrix><instance_geometry url=\"#g\"/>"
      "</node></visual_scene></library_visual_scenes>"
      "<scene><instance_visual_scene url=\"#s\"/></scene></COLLADA>\n";
  absl::StatusOr<TriangleMesh> m = LoadMeshFromMemory(dae, "tri.dae");
  ASSERT_TRUE(m.ok()) << m.status();
  ASSERT_EQ(m->FaceCount(), 1u);
  const Bounds b = ComputeBounds(*m);
  EXPECT_EQ(b.min, (Vec3{5, 0, 0}));
  EXPECT_EQ(b.max, (Vec3{6, 1, 0}));
  // Errors from the child come back with their code and message.
  absl::StatusOr<TriangleMesh> broken = LoadMeshFromMemory(dae.substr(0, 300), "tri.dae");
  ExpectError(broken, "cut COLLADA");
  LoadOptions few;
  few.limits.max_faces = 0;
  EXPECT_EQ(LoadMeshFromMemory(dae, "tri.dae", few).status().code(),
            absl::StatusCode::kResourceExhausted);
}

// A mutated COLLADA file on which assimp 5.2's importer never finishes: the child is
// stopped at the deadline and the caller gets an error, not a hung thread.
TEST(MeshIoTest, HangingImporterIsStopped) {
  const std::string path =
      testing::SourceDir() + "/tests/unit/mesh/testdata/collada_mutated_hang.dae";
  const std::string bytes = ReadAll(path);
  ASSERT_FALSE(bytes.empty());
  LoadOptions quick;
  quick.importer_timeout_seconds = 2;
  absl::StatusOr<TriangleMesh> r = LoadMeshFromMemory(bytes, "hang.dae", quick);
  ExpectError(r, "hanging COLLADA", "2 s");
}

// A mutated glTF 1.0 binary on which assimp 5.2 fails an ai_assert and aborts: only the
// child dies; the caller gets an error naming the input.
TEST(MeshIoTest, AbortingImporterIsContained) {
  const std::string bytes =
      ReadAll(testing::SourceDir() + "/tests/unit/mesh/testdata/gltf1_mutated_assert.glb");
  ASSERT_FALSE(bytes.empty());
  absl::StatusOr<TriangleMesh> r = LoadMeshFromMemory(bytes, "model.glb");
  ExpectError(r, "asserting glTF", "crashed (signal 6) on mesh 'model.glb'");
}

TEST(MeshIoTest, MissingFileIsNotFound) {
  absl::StatusOr<TriangleMesh> r = LoadMeshFile("/nonexistent/nothing.obj");
  EXPECT_EQ(r.status().code(), absl::StatusCode::kNotFound);
}

TEST(MeshIoTest, EmptyInputs) {
  for (const char* name : {"a.obj", "a.off", "a.ply", "a.stl", "a.glb", ""}) {
    ExpectError(LoadMeshFromMemory("", name), absl::StrCat("empty ", name), "empty");
  }
  const std::string path = ::testing::TempDir() + "/lightbone_empty.obj";
  { std::ofstream(path).flush(); }
  ExpectError(LoadMeshFile(path), "empty file", "empty");
  std::remove(path.c_str());
  // Whitespace and comments only.
  ExpectError(LoadMeshFromMemory("# nothing\n\n", "a.obj"), "comment-only obj");
}

TEST(MeshIoTest, HugeDeclaredCountsAreRefusedBeforeAllocation) {
  ExpectError(LoadMeshFromMemory("OFF\n1000000000000 1 0\n0 0 0\n", "bomb.off"),
              "10^12 vertex OFF", "1000000000000");
  ExpectError(LoadMeshFromMemory("OFF\n3 4000000000 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n",
                                 "bomb.off"),
              "4e9 face OFF", "4000000000");
  // Within limits but more than the bytes can hold.
  ExpectError(LoadMeshFromMemory("OFF\n1000000 1 0\n0 0 0\n", "short.off"), "short OFF",
              "truncated");
  ExpectError(LoadMeshFromMemory("ply\nformat binary_little_endian 1.0\n"
                                 "element vertex 4000000000\nproperty float x\n"
                                 "property float y\nproperty float z\nend_header\n",
                                 "bomb.ply"),
              "4e9 vertex PLY", "4000000000");
  // Binary STL claiming more facets than it holds.
  std::string stl(80, ' ');
  const uint32_t n = 3000000000u;
  stl.append(reinterpret_cast<const char*>(&n), 4);
  stl.append(100, '\0');
  ExpectError(LoadMeshFromMemory(stl, "bomb.stl"), "3e9 facet STL");
}

TEST(MeshIoTest, LimitsAreEnforced) {
  const std::string bytes = ReadAll(testing::CgalMesh("pig.off"));
  LoadOptions small_file;
  small_file.max_file_bytes = 1000;
  absl::StatusOr<TriangleMesh> r = LoadMeshFromMemory(bytes, "pig.off", small_file);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted) << r.status();
  r = LoadMeshFile(testing::CgalMesh("pig.off"), small_file);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted) << r.status();
  LoadOptions few_faces;
  few_faces.limits.max_faces = 100;
  r = LoadMeshFromMemory(bytes, "pig.off", few_faces);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted) << r.status();
  // The same limit holds for formats without a declared count (OBJ), after parsing.
  const TriangleMesh pig = Load(testing::CgalMesh("pig.off"));
  r = LoadMeshFromMemory(AsciiStl(pig), "pig.stl", few_faces);
  EXPECT_EQ(r.status().code(), absl::StatusCode::kResourceExhausted) << r.status();
}

TEST(MeshIoTest, BadValuesAreNamed) {
  ExpectError(LoadMeshFromMemory("OFF\n3 1 0\n0 0 0\nnan 0 0\n0 1 0\n3 0 1 2\n", "n.off"),
              "NaN OFF", "finite");
  ExpectError(LoadMeshFromMemory("v 0 0 0\nv 1 nan 0\nv 0 1 0\nf 1 2 3\n", "n.obj"),
              "NaN OBJ", "finite");
  ExpectError(LoadMeshFromMemory("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n", "i.off"),
              "index OFF");
  ExpectError(LoadMeshFromMemory("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "i.obj"),
              "index OBJ");
  ExpectError(LoadMeshFromMemory("v 0 0 0\nv 1 0 0\nl 1 2\np 1\n", "lines.obj"),
              "lines only", "mesh");
  ExpectError(LoadMeshFromMemory(AsciiPly(TriangleMesh{{{0, 0, 0}, {1, 0, 0}}, {}}) +
                                     "", "pts.ply"),
              "points-only PLY");
  ExpectError(LoadMeshFromMemory("solid x\nendsolid x\n", "e.stl"), "empty STL");
  ExpectError(LoadMeshFromMemory("hello world, not a mesh\n", "x.unknownext"),
              "unknown format", "cannot parse");
}

// Cuts a real file at many points: every prefix either fails with a named error or,
// where the format cannot tell a prefix from a whole file (OBJ, ASCII STL), gives a
// valid mesh with no more triangles than the whole.
TEST(MeshIoTest, TruncatedFilesNeverCrash) {
  const TriangleMesh pig = Load(testing::CgalMesh("pig.off"));
  struct Case {
    std::string name;
    std::string bytes;
    bool must_fail;
  };
  std::vector<Case> cases = {
      {"pig.off", ReadAll(testing::CgalMesh("pig.off")), true},
      {"bed1.obj", ReadAll(testing::FurnitureRoot() + "/Scopia/scopia/bed1/bed1.obj"), false},
      {"pig.ply", AsciiPly(pig), true},
      {"pigb.ply", BinaryPly(pig), true},
      {"pig.stl", AsciiStl(pig), false},
      {"pigb.stl", BinaryStl(pig), true},
      {"pig.glb", Gltf(pig, {1, 0, 0}, true), true},
      {"pig.gltf", Gltf(pig, {1, 0, 0}, false), true},
  };
  for (const Case& c : cases) {
    const size_t whole = LoadMeshFromMemory(c.bytes, c.name)->FaceCount();
    for (double frac : {0.001, 0.01, 0.1, 0.33, 0.5, 0.77, 0.95, 0.999}) {
      const size_t len = std::max<size_t>(1, static_cast<size_t>(c.bytes.size() * frac));
      const std::string what = absl::StrCat(c.name, " cut to ", len, " of ", c.bytes.size());
      absl::StatusOr<TriangleMesh> r = LoadMeshFromMemory(c.bytes.substr(0, len), c.name);
      if (c.must_fail) {
        ExpectError(r, what);
      } else if (r.ok()) {
        EXPECT_TRUE(Validate(*r).ok()) << what;
        EXPECT_LE(r->FaceCount(), whole) << what;
      } else {
        ExpectError(r, what);
      }
    }
  }
}

TEST(MeshIoTest, RandomBytesNeverCrash) {
  std::mt19937 rng(20240611);
  const std::vector<std::string> names = {"r.obj", "r.off", "r.ply", "r.stl", "r.gltf",
                                          "r.glb", "r.dae", "r.3ds", "r.fbx", "", "r.bin"};
  for (int trial = 0; trial < 40; ++trial) {
    std::string bytes(1 + rng() % 4096, '\0');
    for (char& ch : bytes) ch = static_cast<char>(rng());
    // Some inputs start like a real header so the parser goes deeper.
    static const char* kHeaders[] = {"", "OFF\n", "ply\n", "solid x\n", "glTF", "v 1 2 3\n"};
    bytes = kHeaders[trial % 6] + bytes;
    for (const std::string& name : names) {
      absl::StatusOr<TriangleMesh> r = LoadMeshFromMemory(bytes, name);
      if (r.ok()) {
        // Random text can happen to be a valid tiny OBJ/STL; it must then be valid.
        EXPECT_TRUE(Validate(*r).ok()) << name;
      } else {
        ExpectError(r, absl::StrCat("random ", trial, " as '", name, "'"));
      }
    }
  }
}

// Real files with a few random bytes changed: the parsers go deep before failing.
TEST(MeshIoTest, MutatedFilesNeverCrash) {
  const TriangleMesh pig = Load(testing::CgalMesh("pig.off"));
  const std::vector<std::pair<std::string, std::string>> files = {
      {"pig.off", ReadAll(testing::CgalMesh("pig.off"))},
      {"pig.ply", BinaryPly(pig)},
      {"pig.stl", BinaryStl(pig)},
      {"pig.glb", Gltf(pig, {1, 0, 0}, true)},
      {"pig.gltf", Gltf(pig, {1, 0, 0}, false)},
      {"bed1.obj", ReadAll(testing::FurnitureRoot() + "/Scopia/scopia/bed1/bed1.obj")},
  };
  std::mt19937 rng(7);
  for (const auto& [name, original] : files) {
    for (int trial = 0; trial < 25; ++trial) {
      std::string bytes = original;
      const int changes = 1 + int(rng() % 8);
      for (int c = 0; c < changes; ++c) {
        // Bias toward the header, where sizes and offsets live.
        const size_t span = (trial % 2 == 0) ? std::min<size_t>(bytes.size(), 400) : bytes.size();
        bytes[rng() % span] = static_cast<char>(rng());
      }
      absl::StatusOr<TriangleMesh> r = LoadMeshFromMemory(bytes, name);
      if (r.ok()) {
        EXPECT_TRUE(Validate(*r).ok()) << name << " trial " << trial;
      } else {
        ExpectError(r, absl::StrCat(name, " mutation ", trial));
      }
    }
  }
}

}  // namespace
}  // namespace lightbone::mesh
