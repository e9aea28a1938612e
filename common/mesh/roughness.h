// File: roughness.h
//
// How rough a surface is at the scale of its own triangles: the dihedral angles across
// its edges, weighted by edge length. A clean model's surface is piecewise flat or
// smooth, so most of its edge length lies between coplanar or nearly coplanar triangles
// (0 degrees on CAD parts, a few degrees on finely tessellated curved surfaces), and its
// sharp edges are few and long; a surface whose vertices were jittered (a noisy scan or
// the robustness evaluation's vertex noise, perturb.h) folds at nearly every edge.
#ifndef LIGHTBONE_COMMON_MESH_ROUGHNESS_H_
#define LIGHTBONE_COMMON_MESH_ROUGHNESS_H_

#include "common/mesh/mesh.h"

namespace lightbone::mesh {

struct Roughness {
  // Length-weighted quantiles of the dihedral angle (degrees, 0 = coplanar) over the
  // interior edges: the 25th, 50th and 75th percentiles.
  double p25_degrees = 0, median_degrees = 0, p75_degrees = 0;
  // Fraction of the interior edge length at most 1 degree from coplanar.
  double flat_fraction = 0;
  // Interior edges (two faces) considered; vertices at one position count as one.
  size_t edges = 0;
};

// The statistics of a valid mesh (Validate); all zero when it has no interior edge.
// Degenerate faces are skipped; edges shared by more than two faces are not interior.
Roughness MeasureRoughness(const TriangleMesh& mesh);

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_ROUGHNESS_H_
