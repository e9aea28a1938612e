// File: ply_reader.h
//
// Lightbone's PLY reader (internal to common/mesh; use mesh_io.h). assimp 5.2's PLY
// importer crashes or loops forever on some malformed headers (an unknown property type,
// a mangled end_header) and fills a truncated ASCII body with zeros, so PLY, like OFF, is
// read here, strictly: ASCII and binary (little or big endian), any numeric property
// types, vertex x/y/z, face lists named vertex_indices or vertex_index (polygons fanned
// into triangles); other elements and properties are skipped.
#ifndef LIGHTBONE_COMMON_MESH_PLY_READER_H_
#define LIGHTBONE_COMMON_MESH_PLY_READER_H_

#include <string_view>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"

namespace lightbone::mesh {

// InvalidArgument names the problem (bad header, truncated body, bad index, no faces);
// ResourceExhausted when the declared sizes exceed `options.limits` (checked before
// anything is allocated). The result is validated.
absl::StatusOr<TriangleMesh> ParsePly(std::string_view bytes, const LoadOptions& options);

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_PLY_READER_H_
