// File: test_data.h
//
// Where tests find their data. tests/run.sh exports LIGHTBONE_DATA (the folder that
// scripts/fetch-data.sh fills: cgal/, furniture/) and LIGHTBONE_SHARED (the shared folder
// beside the checkout, for the labelled catalogue). A test whose data is missing fails
// with a message saying how to fetch it; it never silently passes.
#ifndef LIGHTBONE_TESTS_UTIL_TEST_DATA_H_
#define LIGHTBONE_TESTS_UTIL_TEST_DATA_H_

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace lightbone::testing {

inline std::string EnvOr(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return (v != nullptr && *v != '\0') ? std::string(v) : fallback;
}

// Repository root, from the compile definition LIGHTBONE_SOURCE_DIR.
inline std::string SourceDir() { return LIGHTBONE_SOURCE_DIR; }

inline std::string DataDir() { return EnvOr("LIGHTBONE_DATA", SourceDir() + "/data"); }

inline std::string SharedDir() { return EnvOr("LIGHTBONE_SHARED", SourceDir() + "/../shared"); }

// Build output folder with the binaries (bin/lightbone-*), from LIGHTBONE_BINARY_DIR.
inline std::string BinDir() { return EnvOr("LIGHTBONE_BIN", std::string(LIGHTBONE_BINARY_DIR) + "/bin"); }

// A CGAL sample mesh by file name ("pig.off").
inline std::string CgalMesh(const std::string& name) { return DataDir() + "/cgal/meshes/" + name; }

// The furniture catalogue root (paths in furniture-dev.tsv are relative to it).
inline std::string FurnitureRoot() { return DataDir() + "/furniture"; }

inline std::string FurnitureLabels() { return SharedDir() + "/data/furniture-dev.tsv"; }

inline bool Exists(const std::string& path) { return std::filesystem::exists(path); }

// The bytes of a file (empty if it cannot be read).
inline std::string ReadFileBytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream data;
  data << in.rdbuf();
  return data.str();
}

// The labelled catalogue lives only in the shared folder beside the checkout (CI has
// it). Tests that need it skip, saying why, on a machine without that folder; any other
// missing data is a failure.
inline bool HaveSharedDir() { return Exists(SharedDir()); }

inline std::string MissingDataHint(const std::string& path) {
  return "missing test data " + path + ": run scripts/fetch-data.sh (or tests/run.sh)";
}

}  // namespace lightbone::testing

#endif  // LIGHTBONE_TESTS_UTIL_TEST_DATA_H_
