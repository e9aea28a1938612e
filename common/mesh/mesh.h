// File: mesh.h
//
// TriangleMesh, Lightbone's one mesh type: plain positions and triangle indices (libigl's
// V/F), and the operations every module needs on it: bounds, validation, normalization.
#ifndef LIGHTBONE_COMMON_MESH_MESH_H_
#define LIGHTBONE_COMMON_MESH_MESH_H_

#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "absl/status/status.h"

namespace lightbone::mesh {

using Vec3 = std::array<float, 3>;
using Face = std::array<uint32_t, 3>;

struct TriangleMesh {
  std::vector<Vec3> vertices;
  std::vector<Face> faces;

  size_t VertexCount() const { return vertices.size(); }
  size_t FaceCount() const { return faces.size(); }
};

struct Bounds {
  Vec3 min{0, 0, 0};
  Vec3 max{0, 0, 0};
};

// Limits a mesh must respect; the defaults admit any real model and refuse memory bombs.
struct MeshLimits {
  size_t max_vertices = 20'000'000;
  size_t max_faces = 40'000'000;
};

// Axis-aligned bounds of the vertices referenced by faces (all vertices when there are no
// faces). Precondition: the mesh is valid.
Bounds ComputeBounds(const TriangleMesh& mesh);

// OK when the mesh has at least one face, every coordinate is finite, every index is in
// range, and the sizes are within `limits`. InvalidArgument names the first problem
// ("face 40 index 9001 >= 812 vertices"); ResourceExhausted for sizes over the limits.
// Degenerate faces (repeated indices, zero area) are allowed: renderers ignore them.
absl::Status Validate(const TriangleMesh& mesh, const MeshLimits& limits = {});

// Translates the center of the bounding box to the origin and scales uniformly so that
// the farthest referenced vertex lies at distance 1 (the model fits the unit sphere, so
// every orthographic view of [-1,1]^2 contains it). InvalidArgument when the mesh has no
// extent (all referenced vertices coincide).
absl::Status NormalizeToUnitSphere(TriangleMesh* mesh);

// Applies a 3x3 linear map (row-major) then a translation to every vertex.
void Transform(const std::array<float, 9>& linear, const Vec3& translation, TriangleMesh* mesh);

// The volume the faces enclose, signed: positive when they wind counter-clockwise seen
// from outside (outward normals), negative for an inside-out mesh. Summed as tetrahedra
// from the bounding box's centre, in double. For an open mesh it is the volume of the
// cone over its faces from that centre, still a fair vote when the holes are small.
// Precondition: the mesh is valid.
double SignedVolume(const TriangleMesh& mesh);

// Reverses the winding of every face when SignedVolume < 0 (a closed surface whose
// normals all point inwards, as some files are written). True when it reversed them.
bool OrientOutward(TriangleMesh* mesh);

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_MESH_H_
