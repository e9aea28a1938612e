// File: marching_cubes.h
//
// Iso-surface extraction from a regular scalar grid (RBF samples, TSDF volumes).
//
// Method: marching TETRAHEDRA on the Kuhn (Freudenthal) split of every cube into 6
// tetrahedra around the main diagonal (corner 000 -> 111). The split is the same in every
// cube, so neighbouring cubes split their shared face along the same diagonal and the
// surface is the exact zero set of the piecewise-linear interpolant of the samples. There
// is no ambiguous case: with the symbolic rule "value >= level is inside" every lattice edge
// is either crossed once or not at all, so the output is
//  - welded: one vertex per crossed lattice edge, shared by every triangle around it;
//  - a closed, oriented 2-manifold wherever the level set does not reach the grid boundary
//    or a cell touching an unknown sample (it is open exactly there; never non-manifold);
//  - oriented: triangle normals (counter-clockwise) point from the region value > level
//    towards value < level, i.e. outwards for a field that is larger inside, like the RBF
//    implicits of rbf.h. Set IsosurfaceOptions.inside_is_greater = false for fields that
//    are smaller inside (a TSDF, negative behind the surface).
// A crossing point is kept at least 1e-3 of an edge away from the lattice points so no two
// vertices coincide. Cost: O(cells); one pass, single thread (~0.1 s per million cells).
#ifndef LIGHTBONE_COMMON_IMPLICIT_MARCHING_CUBES_H_
#define LIGHTBONE_COMMON_IMPLICIT_MARCHING_CUBES_H_

#include <array>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::implicit {

struct ScalarGrid {
  std::array<int, 3> dims{0, 0, 0};  // samples per axis (>= 2 each)
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();  // world position of sample (0,0,0)
  double spacing = 1;                 // world distance between neighbouring samples
  std::vector<float> values;          // dims[0]*dims[1]*dims[2], x fastest, then y, then z
  // Optional, empty or the size of values: 0 = unobserved (TSDF). Cells touching an
  // unknown sample emit nothing. Non-finite values are treated as unknown as well.
  std::vector<uint8_t> known;

  size_t Index(int x, int y, int z) const {
    return (static_cast<size_t>(z) * dims[1] + y) * dims[0] + x;
  }
  Eigen::Vector3d Position(int x, int y, int z) const {
    return origin + spacing * Eigen::Vector3d(x, y, z);
  }
};

struct IsosurfaceOptions {
  bool inside_is_greater = true;  // see the orientation note above
  size_t max_triangles = 50'000'000;  // ResourceExhausted beyond
};

// InvalidArgument: dims < 2 or product over 2^31, values/known of the wrong size, spacing
// not finite and > 0, origin or level not finite. The result may be empty (no crossing).
absl::StatusOr<mesh::TriangleMesh> ExtractIsosurface(const ScalarGrid& grid, double level);
absl::StatusOr<mesh::TriangleMesh> ExtractIsosurface(const ScalarGrid& grid, double level,
                                                     const IsosurfaceOptions& options);

// Topology report of a triangle mesh, for tests and the service: an edge is a boundary
// edge when one triangle uses it, non-manifold when more than two do (or two with the
// same direction: inconsistent orientation).
struct MeshTopology {
  size_t vertices = 0, faces = 0, edges = 0;
  size_t boundary_edges = 0;
  size_t non_manifold_edges = 0;
  size_t misoriented_edges = 0;  // shared by two faces traversing it the same way
  size_t non_manifold_vertices = 0;  // a vertex whose faces form more than one fan
  int components = 0;
  int euler_characteristic = 0;  // V - E + F over referenced vertices
  bool ClosedManifold() const {
    return boundary_edges == 0 && non_manifold_edges == 0 && misoriented_edges == 0 &&
           non_manifold_vertices == 0;
  }
};
MeshTopology AnalyzeTopology(const mesh::TriangleMesh& mesh);

}  // namespace lightbone::implicit

#endif  // LIGHTBONE_COMMON_IMPLICIT_MARCHING_CUBES_H_
