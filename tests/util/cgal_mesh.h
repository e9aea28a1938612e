// File: cgal_mesh.h
//
// Loading one of CGAL's sample meshes (data/cgal/meshes) in a test: a missing file or a
// load error fails the test with a hint on how to fetch the data, and an empty mesh is
// returned so the test can go on to its own assertions.
#ifndef LIGHTBONE_TESTS_UTIL_CGAL_MESH_H_
#define LIGHTBONE_TESTS_UTIL_CGAL_MESH_H_

#include <string>
#include <utility>

#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "gtest/gtest.h"
#include "tests/util/test_data.h"

namespace lightbone::testing {

inline mesh::TriangleMesh LoadCgalMesh(const std::string& name) {
  const std::string path = CgalMesh(name);
  if (!Exists(path)) {
    ADD_FAILURE() << MissingDataHint(path);
    return {};
  }
  auto m = mesh::LoadMeshFile(path);
  EXPECT_TRUE(m.ok()) << path << ": " << m.status();
  return m.ok() ? *std::move(m) : mesh::TriangleMesh{};
}

}  // namespace lightbone::testing

#endif  // LIGHTBONE_TESTS_UTIL_CGAL_MESH_H_
