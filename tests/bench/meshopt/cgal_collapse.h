// File: cgal_collapse.h
//
// The reference point of the benchmark: CGAL's Surface_mesh_simplification edge collapse
// with Garland-Heckbert plane policies (cost and placement), stopping at a face count.
#ifndef LIGHTBONE_TESTS_BENCH_MESHOPT_CGAL_COLLAPSE_H_
#define LIGHTBONE_TESTS_BENCH_MESHOPT_CGAL_COLLAPSE_H_

#include <cstddef>

#include "common/mesh/mesh.h"

namespace lightbone::meshopt::bench {

// Returns the simplified mesh; `seconds` gets the time of the collapse itself (not the
// conversion to and from CGAL's Surface_mesh).
mesh::TriangleMesh CgalGarlandHeckbert(const mesh::TriangleMesh& mesh, size_t target_faces,
                                       double* seconds);

}  // namespace lightbone::meshopt::bench

#endif  // LIGHTBONE_TESTS_BENCH_MESHOPT_CGAL_COLLAPSE_H_
