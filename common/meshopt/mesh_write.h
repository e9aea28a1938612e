// File: mesh_write.h
//
// Writes a TriangleMesh as binary little-endian PLY (float x y z; uchar-counted int
// vertex_indices) or as OFF, the two formats the reconstruction service returns and the
// CLI saves; both are read back by mesh::LoadMeshFromMemory (PLY bit-exactly).
#ifndef LIGHTBONE_COMMON_MESHOPT_MESH_WRITE_H_
#define LIGHTBONE_COMMON_MESHOPT_MESH_WRITE_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::meshopt {

std::string ToPly(const mesh::TriangleMesh& mesh);

// `format`: "ply" (or "" = ply) or "off", case-insensitive; InvalidArgument otherwise.
absl::StatusOr<std::string> EncodeMesh(const mesh::TriangleMesh& mesh, const std::string& format);

// The format implied by a file name's extension (".off" -> "off", anything else "ply").
std::string FormatForPath(const std::string& path);

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_MESH_WRITE_H_
