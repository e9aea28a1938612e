// File: topology.h
//
// The surface topology of a triangle mesh: components, boundary loops and genus, counted
// so that pinched vertices do not distort them. A vertex whose faces form several
// edge-connected fans (two holes or two parts touching at a corner) is counted once per
// fan, as if split: then every open fan has exactly two boundary edges, the boundary
// edges form closed loops, and genus = (2 - chi - b) / 2 per component holds on the split
// surface (chi = V - E + F there). Counting such a vertex once instead merges the loops
// through it and adds half a handle per contact: a mesh with many corner-touching holes
// would report a genus in the hundreds.
#ifndef LIGHTBONE_COMMON_MESH_TOPOLOGY_H_
#define LIGHTBONE_COMMON_MESH_TOPOLOGY_H_

#include <cstdint>
#include <vector>

#include "common/mesh/mesh.h"

namespace lightbone::mesh {

// How vertices are identified: by index, or by exact position (exported meshes often
// repeat a corner per face; welding them recovers the surface's connectivity).
enum class VertexIdentity { kIndex, kPosition };

struct SurfaceTopology {
  int64_t vertices = 0;      // vertex fans of non-degenerate faces (split pinched vertices)
  int64_t edges = 0;
  int64_t faces = 0;         // non-degenerate (three distinct vertices)
  int components = 0;        // edge-connected
  int boundary_loops = 0;
  int genus = 0;             // sum over components of max(0, (2 - chi - b) / 2)
  int pinched_vertices = 0;  // vertices with more than one fan
};

// For each vertex, the smallest index of a vertex at exactly the same position (the
// welding of VertexIdentity::kPosition). O(V log V).
std::vector<uint32_t> PositionVertexIds(const TriangleMesh& mesh);

// Precondition: every index is in range (mesh::Validate). O(F log F) time, O(F) memory.
SurfaceTopology ComputeSurfaceTopology(const TriangleMesh& mesh,
                                       VertexIdentity identity = VertexIdentity::kIndex);

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_TOPOLOGY_H_
