// Loading helpers shared by the meshopt tests.
#ifndef LIGHTBONE_TESTS_UNIT_MESHOPT_TEST_MESHES_H_
#define LIGHTBONE_TESTS_UNIT_MESHOPT_TEST_MESHES_H_

#include <string>

#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/util/cgal_mesh.h"
#include "tests/util/test_data.h"

namespace lightbone::meshopt {

inline mesh::TriangleMesh Load(const std::string& name) {
  return lightbone::testing::LoadCgalMesh(name);
}

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_TESTS_UNIT_MESHOPT_TEST_MESHES_H_
