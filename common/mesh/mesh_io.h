// File: mesh_io.h
//
// Reading and writing meshes. Reading goes through assimp (OBJ with or without MTL, OFF,
// PLY, STL, glTF 2.0 / GLB, COLLADA, 3DS, ... whatever assimp 5.2 reads): every part of a
// multi-part file is transformed by its node and merged into one TriangleMesh; polygons
// are triangulated; points and lines are dropped. The result is validated. OFF and PLY
// are read by Lightbone's own strict readers; OBJ and STL by assimp in process (with
// only that format's importer enabled); every other format (glTF, COLLADA, ...) by
// assimp in a child process, so that a hang, crash or abort of an importer on hostile
// input is only an error.
#ifndef LIGHTBONE_COMMON_MESH_MESH_IO_H_
#define LIGHTBONE_COMMON_MESH_MESH_IO_H_

#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::mesh {

struct LoadOptions {
  MeshLimits limits;
  size_t max_file_bytes = 512u << 20;  // larger inputs: ResourceExhausted
  // Formats read through assimp are parsed in a child process (assimp is not hardened
  // against hostile input) with these limits; beyond them: InvalidArgument/
  // ResourceExhausted instead of a hang, crash or memory exhaustion of the caller.
  double importer_timeout_seconds = 60;         // wall clock and CPU
  size_t importer_memory_bytes = size_t(8) << 30;  // address space the child may add
};

// Parses a mesh held in memory. `filename` (or just its extension) picks the parser; when
// it has no known extension the format is guessed from the content. External files an
// OBJ or glTF names (MTL, textures, .bin buffers) are not available from memory: MTLs are
// ignored, glTF must embed its buffers (GLB or data URIs).
// InvalidArgument names the problem (unknown format, parse error, no triangles, NaN,
// index out of range); ResourceExhausted for inputs over the limits.
absl::StatusOr<TriangleMesh> LoadMeshFromMemory(std::string_view bytes,
                                                std::string_view filename,
                                                const LoadOptions& options = {});

// Reads a mesh file from disk (so OBJ materials and glTF buffers beside it are found).
// NotFound when the file does not exist; otherwise as LoadMeshFromMemory.
absl::StatusOr<TriangleMesh> LoadMeshFile(const std::string& path,
                                          const LoadOptions& options = {});

// Writes OFF (format chosen by us: exact, trivial, read by every tool). For tests/tools.
absl::Status SaveOff(const TriangleMesh& mesh, const std::string& path);
std::string ToOffString(const TriangleMesh& mesh);

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_MESH_IO_H_
