// Loading helpers shared by the meshopt tests.
#ifndef LIGHTBONE_TESTS_UNIT_MESHOPT_TEST_MESHES_H_
#define LIGHTBONE_TESTS_UNIT_MESHOPT_TEST_MESHES_H_

#include <string>

#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/util/test_data.h"

namespace lightbone::meshopt {

inline mesh::TriangleMesh Load(const std::string& name) {
  const std::string path = testing::CgalMesh(name);
  auto m = mesh::LoadMeshFile(path);
  EXPECT_TRUE(m.ok()) << testing::MissingDataHint(path) << ": " << m.status();
  return m.ok() ? *m : mesh::TriangleMesh{};
}

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_TESTS_UNIT_MESHOPT_TEST_MESHES_H_
