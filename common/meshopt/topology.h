// File: topology.h
//
// Combinatorial checks of a triangle mesh: boundary and non-manifold edges, non-manifold
// vertices (several fans meeting at one vertex), orientation consistency, components and
// the Euler characteristic. Used to check what Simplify() and the progressive decoder
// produce, and to refuse inputs the progressive encoder cannot represent.
#ifndef LIGHTBONE_COMMON_MESHOPT_TOPOLOGY_H_
#define LIGHTBONE_COMMON_MESHOPT_TOPOLOGY_H_

#include <cstddef>
#include <string>

#include "common/mesh/mesh.h"

namespace lightbone::meshopt {

struct TopologyReport {
  size_t vertices = 0;              // referenced by a face
  size_t faces = 0;
  size_t edges = 0;
  size_t boundary_edges = 0;        // on one face
  size_t non_manifold_edges = 0;    // on three or more faces
  size_t inconsistent_edges = 0;    // two faces traverse it in the same direction
  size_t non_manifold_vertices = 0; // its faces form more than one edge-connected fan
  size_t degenerate_faces = 0;      // a repeated index
  size_t duplicate_faces = 0;       // same three vertices as an earlier face
  size_t components = 0;            // edge-connected
  long euler = 0;                   // V - E + F

  // An oriented 2-manifold, possibly with boundary.
  bool IsManifold() const {
    return non_manifold_edges == 0 && inconsistent_edges == 0 && non_manifold_vertices == 0 &&
           degenerate_faces == 0 && duplicate_faces == 0;
  }
  bool IsClosedManifold() const { return IsManifold() && boundary_edges == 0; }
  // "closed manifold, 1 component, euler 2" style summary for messages.
  std::string Summary() const;
};

// Precondition: every index is in range (mesh::Validate). O(F log F).
TopologyReport AnalyzeTopology(const mesh::TriangleMesh& mesh);

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_TOPOLOGY_H_
