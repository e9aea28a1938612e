#include "common/meshopt/mesh_write.h"

#include <cstring>

#include "absl/strings/ascii.h"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "common/mesh/mesh_io.h"

namespace lightbone::meshopt {

std::string ToPly(const mesh::TriangleMesh& mesh) {
  std::string out = absl::StrCat(
      "ply\nformat binary_little_endian 1.0\ncomment Lightbone\nelement vertex ",
      mesh.vertices.size(), "\nproperty float x\nproperty float y\nproperty float z\nelement face ",
      mesh.faces.size(), "\nproperty list uchar int vertex_indices\nend_header\n");
  const size_t header = out.size();
  out.resize(header + mesh.vertices.size() * 12 + mesh.faces.size() * 13);
  char* p = out.data() + header;
  // x86-64 and aarch64 are little-endian; the layout is written byte for byte.
  for (const mesh::Vec3& v : mesh.vertices) {
    std::memcpy(p, v.data(), 12);
    p += 12;
  }
  for (const mesh::Face& f : mesh.faces) {
    *p++ = 3;
    for (uint32_t i : f) {
      const int32_t x = static_cast<int32_t>(i);
      std::memcpy(p, &x, 4);
      p += 4;
    }
  }
  return out;
}

absl::StatusOr<std::string> EncodeMesh(const mesh::TriangleMesh& mesh, const std::string& format) {
  const std::string f = absl::AsciiStrToLower(format);
  if (f.empty() || f == "ply") return ToPly(mesh);
  if (f == "off") return mesh::ToOffString(mesh);
  return absl::InvalidArgumentError(
      absl::StrCat("unknown mesh output format '", format, "' (use ply or off)"));
}

std::string FormatForPath(const std::string& path) {
  return absl::EndsWithIgnoreCase(path, ".off") ? "off" : "ply";
}

}  // namespace lightbone::meshopt
