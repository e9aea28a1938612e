// File: ply_writer.cc
#include "common/mesh/ply_writer.h"

#include <cstdio>
#include <cstring>
#include <fstream>

#include "absl/strings/str_cat.h"

namespace lightbone::mesh {

std::string ToPlyString(const TriangleMesh& mesh, bool ascii) {
  std::string out = absl::StrCat(
      "ply\nformat ", ascii ? "ascii" : "binary_little_endian", " 1.0\ncomment Lightbone\n",
      "element vertex ", mesh.vertices.size(),
      "\nproperty float x\nproperty float y\nproperty float z\n", "element face ",
      mesh.faces.size(), "\nproperty list uchar uint vertex_indices\nend_header\n");
  if (ascii) {
    for (const auto& v : mesh.vertices) {
      // %.9g round-trips a float exactly.
      char buf[96];
      std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g\n", v[0], v[1], v[2]);
      out += buf;
    }
    for (const auto& f : mesh.faces) absl::StrAppend(&out, "3 ", f[0], " ", f[1], " ", f[2], "\n");
    return out;
  }
  const size_t header = out.size();
  out.resize(header + mesh.vertices.size() * 12 + mesh.faces.size() * 13);
  char* p = out.data() + header;
  auto put = [&p](const void* src, size_t n) {
    // Little-endian host (x86/ARM as built); bytes copied as they are.
    std::memcpy(p, src, n);
    p += n;
  };
  for (const auto& v : mesh.vertices) put(v.data(), 12);
  for (const auto& f : mesh.faces) {
    const unsigned char three = 3;
    put(&three, 1);
    put(f.data(), 12);
  }
  return out;
}

absl::Status SavePly(const TriangleMesh& mesh, const std::string& path, bool ascii) {
  std::ofstream f(path, std::ios::binary);
  if (!f) return absl::InternalError(absl::StrCat("cannot write ", path));
  const std::string bytes = ToPlyString(mesh, ascii);
  f.write(bytes.data(), std::streamsize(bytes.size()));
  if (!f) return absl::InternalError(absl::StrCat("write to ", path, " failed"));
  return absl::OkStatus();
}

}  // namespace lightbone::mesh
