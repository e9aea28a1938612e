// File: query_orientations.h
//
// Query-side extra orientations of the light-field cameras. A match of two LightField
// descriptors tries 6,000 relative rotations of the models (10 x 10 light fields x 60
// rotations of the dodecahedron, sec. 3.1), so a query turned by an arbitrary rotation
// is compared at up to ~17 degrees from its best alignment (mean ~7.8). Describing the
// QUERY a few more times with all its camera systems turned by fixed rotations Q_o, and
// taking the smallest distance over those descriptors, multiplies the alignments tried
// and shrinks that error (mean 6.0 degrees with 2 orientations, 4.7 with 4, 3.7 with 8;
// figures in query_orientations.cc). Stored descriptors are never affected.
#ifndef LIGHTBONE_COMMON_LFD_QUERY_ORIENTATIONS_H_
#define LIGHTBONE_COMMON_LFD_QUERY_ORIENTATIONS_H_

#include <array>

namespace lightbone::lfd {

// Orientations available; orientation 0 is the identity (the stored descriptor).
inline constexpr int kMaxQueryOrientations = 16;

// Row-major rotation matrix of orientation o: the camera directions d of a descriptor
// become Q_o d. For o outside [0, kMaxQueryOrientations) all zeros. Orientations
// 0..N-1 are the best greedy choice for N (each set is a prefix of the next).
std::array<float, 9> QueryOrientation(int o);

// The angle in degrees between `rotation` (row-major, proper) and the nearest relative
// rotation a match of a query described in orientations 0..orientations-1 tries: the
// smallest angle of R^-1 Q_o M_j g M_k^T over o, light fields j, k and the 60 rotations g
// of the dodecahedron. A query that is its original turned by `rotation` is compared
// this far from the true alignment. `orientations` is clamped to [1, kMax...].
double AlignmentErrorDegrees(const std::array<double, 9>& rotation, int orientations);

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_QUERY_ORIENTATIONS_H_
