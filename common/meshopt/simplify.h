// File: simplify.h
//
// Quadric-error mesh simplification (Garland & Heckbert 1997): edges collapse in order of
// the plane-quadric error of their optimal position (one unit-weight plane per face, as
// in the paper) until a face count or an error bound is reached. Topology is kept: the link condition, no valence-3 folds, no
// pinches, no face turning over (see edge_collapse.h), so a closed 2-manifold stays a
// closed 2-manifold of the same genus. Boundaries are kept exactly (locked) by default or
// constrained by Garland-Heckbert boundary planes. About 0.8 M input faces per second on
// one core; two threads take a large mesh 1.6x less wall time (tests/bench/meshopt).
#ifndef LIGHTBONE_COMMON_MESHOPT_SIMPLIFY_H_
#define LIGHTBONE_COMMON_MESHOPT_SIMPLIFY_H_

#include <cstddef>
#include <string>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"

namespace lightbone::meshopt {

struct SimplifyOptions {
  // Stop at or below this many faces (0: no face target; then max_error must be set).
  size_t target_faces = 0;
  // Never collapse an edge whose error (root mean squared distance of the new position to
  // the merged planes) exceeds this fraction of the bounding-box diagonal (0: no bound).
  double max_error = 0;
  // Boundary vertices never move (true) or are held by boundary planes (false).
  bool keep_boundary = true;
  // Threads (0: one per hardware thread). Meshes of 200 k faces and more are cut into
  // slabs simplified side by side, then the strip along the cuts; the result is a valid
  // greedy simplification of the same quality, not the one-thread result bit for bit.
  int threads = 0;
};

struct SimplifyReport {
  size_t input_faces = 0;
  size_t output_faces = 0;
  size_t output_vertices = 0;
  size_t collapses = 0;
  size_t rejected_topology = 0;  // candidate collapses refused by the link/valence/pinch tests
  size_t rejected_flip = 0;      // refused because a face would turn over
  double max_error = 0;          // largest collapse error, relative to the diagonal
  bool reached_target = false;   // false: no valid collapse was left (or the bound stopped it)
  int threads = 1;               // threads used
  double seconds = 0;
};

// Simplifies `mesh`. Unreferenced vertices are dropped; the output keeps the surviving
// vertices and faces in their input order. InvalidArgument: invalid mesh (see
// mesh::Validate), neither target nor bound given, negative/NaN bound; CancelledError when
// `progress` returns false.
absl::StatusOr<mesh::TriangleMesh> Simplify(const mesh::TriangleMesh& mesh,
                                            const SimplifyOptions& options,
                                            const ProgressFn& progress = {},
                                            SimplifyReport* report = nullptr);

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_SIMPLIFY_H_
