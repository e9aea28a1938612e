// File: prongs.h
//
// Prong features (Wu et al., "Prong Features Detection of a 3D Model Based on the
// Watershed Algorithm"; also section 4.3 of the Domain Connected Graph paper).
//
// Scale function: f(v) = sum over sources s of Geodesic(v, s). The paper sums over every
// vertex (O(V^2 log V)); Lightbone sums over `geodesic_sources` sources picked by
// farthest-point sampling (each pick's Dijkstra is reused for the sum), an area-uniform
// estimate of the same integral. Geodesics are Dijkstra distances on the edge graph.
// On a multi-component mesh each component has its own sources (a source of another
// component is at infinite distance and is left out). f is then normalized to [0, 1] per
// component ((f - min) / (max - min), the paper's "normalized scale function"), so the
// smoothness ratio compares heights above the shape's most central point.
//
// Watershed (the paper's pseudo code): vertices sorted by f, descending; the maximum is
// the first prong. For every vertex v not yet traversed, the water level is set to
// f(v) x smoothness_ratio and the traversed set floods every neighbour above the level;
// if v is still not reached it starts a new prong (Lightbone floods vertices at or above
// the level, so that with ratio 1 exactly the local maxima are prongs). A prong's region is the set of
// vertices its flood reached first. Its valley is the level at which its region first
// touched an older region (0 if never): valley / peak <= smoothness_ratio always.
#ifndef LIGHTBONE_COMMON_MESHOPT_PRONGS_H_
#define LIGHTBONE_COMMON_MESHOPT_PRONGS_H_

#include <cstdint>
#include <vector>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::meshopt {

struct ProngOptions {
  double smoothness_ratio = 0.85;  // in (0, 1]; larger finds more (smaller) prongs
  int geodesic_sources = 48;       // in [1, 4096]; more: closer to the exact sum
  // Prongs whose normalized peak is below this are dropped (in [0, 1]): a local maximum
  // low on the scale function is a bump near the centre of the shape, not a prong.
  double min_peak = 0.2;
};

struct Prong {
  uint32_t tip = 0;                 // vertex with the prong's peak f
  std::vector<uint32_t> vertices;   // the prong's watershed region (includes tip)
  double peak = 0;                  // f(tip)
  double valley = 0;                // f where the region met an older one (0 if never)
};

// Prongs sorted by peak, descending (the first is the global maximum of each component).
// InvalidArgument for an invalid mesh or options out of range.
absl::StatusOr<std::vector<Prong>> DetectProngs(const mesh::TriangleMesh& mesh,
                                                const ProngOptions& options = {});

// The prongs with peak >= min_peak, order kept.
std::vector<Prong> DropLowProngs(std::vector<Prong> prongs, double min_peak);

// The normalized geodesic scale function f (one value per vertex, in [0, 1]; 0 on
// vertices without faces).
absl::StatusOr<std::vector<double>> GeodesicScaleFunction(const mesh::TriangleMesh& mesh,
                                                          int geodesic_sources);

// The watershed alone, on any per-vertex function over the mesh's edge graph.
// InvalidArgument when values.size() != vertex count or a value is not finite.
absl::StatusOr<std::vector<Prong>> WatershedProngs(const mesh::TriangleMesh& mesh,
                                                   const std::vector<double>& values,
                                                   double smoothness_ratio);

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_PRONGS_H_
