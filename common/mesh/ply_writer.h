// File: ply_writer.h
//
// Writing triangle meshes as PLY: binary little endian (float32 x y z, uchar count +
// uint32 indices) or ASCII. The output is read back exactly by Lightbone's PLY reader.
#ifndef LIGHTBONE_COMMON_MESH_PLY_WRITER_H_
#define LIGHTBONE_COMMON_MESH_PLY_WRITER_H_

#include <string>

#include "absl/status/status.h"
#include "common/mesh/mesh.h"

namespace lightbone::mesh {

// The PLY bytes of `mesh` (binary little endian unless `ascii`).
std::string ToPlyString(const TriangleMesh& mesh, bool ascii = false);

// Writes ToPlyString(mesh, ascii) to `path`; Internal/PermissionDenied-style errors name it.
absl::Status SavePly(const TriangleMesh& mesh, const std::string& path, bool ascii = false);

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_PLY_WRITER_H_
