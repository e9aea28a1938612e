// File: export.h
//
// A skeleton written for people and tools (issue 4 item 5): JSON, Maya ASCII joints (as
// the report exported them to Maya), OBJ polylines, and a PNG of the skeleton inside the
// semi-transparent mesh in the style of the report's Fig. 8.
#ifndef LIGHTBONE_COMMON_SKELETON_EXPORT_H_
#define LIGHTBONE_COMMON_SKELETON_EXPORT_H_

#include <string>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/skeleton/skeleton.h"

namespace lightbone::skeleton {

// {"method": "...", "nodes": [{"id": 0, "type": "end"|"joint"|"connection",
//   "position": [x, y, z], "radius": r}, ...],
//  "edges": [{"a": 0, "b": 3, "polyline": [[x, y, z], ...]}, ...]}
std::string SkeletonToJson(const Skeleton& skeleton);

// Maya ASCII 2008-style scene: one `createNode joint -n "<type>_<id>"` per node (type
// end | joint | connection) with `-p` naming its parent in a breadth-first spanning tree
// of the skeleton graph (one root per connected component: its node of highest degree);
// between a parent and a child, up to 6 joints "seg_<edge>_<k>" follow the edge's
// polyline so the bones keep its shape. `.t` is the translation relative to the parent
// (absolute for a root), `.radi` the node's radius. Edges the spanning tree leaves out
// (cycles) are listed as comments "// cycle edge <a> <b>".
std::string SkeletonToMayaAscii(const Skeleton& skeleton);

// Wavefront OBJ: every node as a vertex ("v x y z", node i is vertex i+1), then each
// edge's interior polyline points as further vertices, and one "l" line per edge through
// its polyline (endpoints are the node vertices). A comment line names the node types.
std::string SkeletonToObj(const Skeleton& skeleton);

// PNG, (2 size) x size pixels: two orthographic views side by side, each looking along
// one of the mesh's two least-extended principal axes (so limbs spread out), of the mesh
// drawn semi-transparent (flat-shaded grey triangles, painter's order, blended 35 % over
// white) with the skeleton over it: polylines in red, end points as blue discs, joints
// green, connection points small orange dots (the report's Fig. 8 style). A caption
// gives the method and the node counts. InvalidArgument for size outside [64, 2048], an
// invalid mesh or an invalid skeleton (ValidateSkeleton).
absl::StatusOr<std::string> RenderSkeletonPng(const mesh::TriangleMesh& mesh,
                                              const Skeleton& skeleton, int size);

// OK when every edge index is in range, every polyline has at least 2 points, and every
// coordinate and radius is finite; InvalidArgument naming the first problem.
absl::Status ValidateSkeleton(const Skeleton& skeleton);

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_EXPORT_H_
