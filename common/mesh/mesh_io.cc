// File: mesh_io.cc
//
// Loading goes through assimp. Before assimp sees the bytes, the headers of formats that
// declare their sizes (OFF, PLY) are checked against the limits and the input length,
// because assimp allocates what a header declares: a 40-byte OFF claiming 10^12 vertices
// must be refused here, not by the allocator. After the import (with node transforms
// applied by aiProcess_PreTransformVertices), the sizes are checked again before our own
// buffers are allocated, every triangle of every part is merged into one mesh, and the
// result is validated.
#include "common/mesh/mesh_io.h"

#include <assimp/DefaultLogger.hpp>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <cctype>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"

namespace lightbone::mesh {
namespace {

// An IOSystem with no files: used under ReadFileFromMemory (which wraps it), so that an
// OBJ's `mtllib` or a glTF's external buffer URI cannot make the loader read from disk.
class NoFilesIOSystem : public Assimp::IOSystem {
 public:
  bool Exists(const char*) const override { return false; }
  char getOsSeparator() const override { return '/'; }
  Assimp::IOStream* Open(const char*, const char*) override { return nullptr; }
  void Close(Assimp::IOStream* stream) override { delete stream; }
};

std::string LowerExtension(std::string_view filename) {
  const size_t slash = filename.find_last_of("/\\");
  const std::string_view base = slash == std::string_view::npos ? filename
                                                                : filename.substr(slash + 1);
  const size_t dot = base.find_last_of('.');
  if (dot == std::string_view::npos || dot + 1 >= base.size()) return "";
  const std::string_view e = base.substr(dot + 1);
  return absl::AsciiStrToLower(absl::string_view(e.data(), e.size()));
}

// Splits the start of `bytes` into whitespace-separated tokens, skipping '#' comments,
// stopping after `max_tokens`.
std::vector<std::string> HeaderTokens(std::string_view bytes, size_t max_tokens) {
  std::vector<std::string> tokens;
  size_t i = 0;
  const size_t n = std::min<size_t>(bytes.size(), 1 << 16);
  while (i < n && tokens.size() < max_tokens) {
    const char c = bytes[i];
    if (c == '#') {
      while (i < n && bytes[i] != '\n') ++i;
    } else if (std::isspace(static_cast<unsigned char>(c))) {
      ++i;
    } else {
      const size_t start = i;
      while (i < n && !std::isspace(static_cast<unsigned char>(bytes[i])) && bytes[i] != '#') {
        ++i;
      }
      tokens.emplace_back(bytes.substr(start, i - start));
    }
  }
  return tokens;
}

absl::Status CheckDeclaredCounts(const char* format, uint64_t vertices, uint64_t faces,
                                 size_t bytes, const LoadOptions& options) {
  if (vertices > options.limits.max_vertices) {
    return absl::ResourceExhaustedError(absl::StrCat(format, " declares ", vertices,
                                                     " vertices, limit is ",
                                                     options.limits.max_vertices));
  }
  if (faces > options.limits.max_faces) {
    return absl::ResourceExhaustedError(absl::StrCat(format, " declares ", faces,
                                                     " faces, limit is ",
                                                     options.limits.max_faces));
  }
  // Every vertex and face takes at least one byte in any encoding.
  if (vertices + faces > bytes) {
    return absl::InvalidArgumentError(absl::StrCat(format, " declares ", vertices,
                                                   " vertices and ", faces,
                                                   " faces but the input has only ", bytes,
                                                   " bytes (truncated?)"));
  }
  return absl::OkStatus();
}

// OFF: "[ST][C][N][4][n]OFF" then "nv nf ne" (possibly on the same line).
absl::Status PrecheckOff(std::string_view bytes, const LoadOptions& options,
                         uint64_t* declared_faces) {
  const std::vector<std::string> t = HeaderTokens(bytes, 4);
  if (t.empty()) return absl::InvalidArgumentError("OFF input is empty");
  if (t[0].find("OFF") == std::string::npos) {
    return absl::InvalidArgumentError("OFF input does not start with an OFF keyword");
  }
  uint64_t nv = 0;
  uint64_t nf = 0;
  if (t.size() < 3 || !absl::SimpleAtoi(t[1], &nv) || !absl::SimpleAtoi(t[2], &nf)) {
    return absl::InvalidArgumentError(
        "OFF header must give vertex and face counts after the keyword");
  }
  if (nv == 0 || nf == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("OFF declares ", nv, " vertices and ", nf, " faces: no triangles"));
  }
  *declared_faces = nf;
  return CheckDeclaredCounts("OFF", nv, nf, bytes.size(), options);
}

// PLY: "element vertex N" and "element face M" lines up to "end_header".
absl::Status PrecheckPly(std::string_view bytes, const LoadOptions& options) {
  const size_t end = bytes.find("end_header");
  if (end == std::string_view::npos) {
    return absl::InvalidArgumentError("PLY header has no end_header line (truncated?)");
  }
  uint64_t nv = 0;
  uint64_t nf = 0;
  for (absl::string_view line : absl::StrSplit(absl::string_view(bytes.data(), end), '\n')) {
    std::vector<absl::string_view> w =
        absl::StrSplit(line, absl::ByAnyChar(" \t\r"), absl::SkipEmpty());
    if (w.size() == 3 && w[0] == "element") {
      uint64_t count = 0;
      if (!absl::SimpleAtoi(w[2], &count)) {
        return absl::InvalidArgumentError(
            absl::StrCat("PLY element '", std::string(w[1]), "' has a bad count"));
      }
      if (w[1] == "vertex") nv = count;
      if (w[1] == "face") nf = count;
    }
  }
  return CheckDeclaredCounts("PLY", nv, nf, bytes.size() - end, options);
}

bool LooksLikeOff(std::string_view bytes) {
  const std::vector<std::string> t = HeaderTokens(bytes, 1);
  if (t.empty()) return false;
  const std::string& k = t[0];
  return k.size() <= 8 && k.size() >= 3 && k.compare(k.size() - 3, 3, "OFF") == 0 &&
         k.find_first_not_of("STCN4nOF") == std::string::npos;
}

bool LooksLikePly(std::string_view bytes) {
  return bytes.size() >= 4 && bytes.substr(0, 3) == "ply" &&
         (bytes[3] == '\n' || bytes[3] == '\r');
}

constexpr unsigned kPostProcess = aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                                  aiProcess_PreTransformVertices | aiProcess_SortByPType |
                                  aiProcess_ValidateDataStructure;

std::string ImporterError(const Assimp::Importer& importer) {
  const char* e = importer.GetErrorString();
  return (e != nullptr && *e != '\0') ? std::string(e) : std::string("unknown error");
}

// Merges the triangles of every mesh of a (pre-transformed) scene.
absl::StatusOr<TriangleMesh> SceneToMesh(const aiScene* scene, const LoadOptions& options) {
  if (scene == nullptr || scene->mNumMeshes == 0 || scene->mMeshes == nullptr) {
    return absl::InvalidArgumentError("the file holds no mesh");
  }
  uint64_t total_vertices = 0;
  uint64_t total_triangles = 0;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (am == nullptr || am->mVertices == nullptr || am->mFaces == nullptr) continue;
    if ((am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) continue;
    total_vertices += am->mNumVertices;
    total_triangles += am->mNumFaces;
  }
  if (total_triangles == 0) {
    return absl::InvalidArgumentError("the file holds no triangles (only points or lines?)");
  }
  if (total_vertices > options.limits.max_vertices) {
    return absl::ResourceExhaustedError(absl::StrCat("mesh has ", total_vertices,
                                                     " vertices, limit is ",
                                                     options.limits.max_vertices));
  }
  if (total_triangles > options.limits.max_faces) {
    return absl::ResourceExhaustedError(absl::StrCat("mesh has ", total_triangles,
                                                     " triangles, limit is ",
                                                     options.limits.max_faces));
  }
  TriangleMesh out;
  out.vertices.reserve(total_vertices);
  out.faces.reserve(total_triangles);
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    const aiMesh* am = scene->mMeshes[m];
    if (am == nullptr || am->mVertices == nullptr || am->mFaces == nullptr) continue;
    if ((am->mPrimitiveTypes & aiPrimitiveType_TRIANGLE) == 0) continue;
    const uint32_t base = static_cast<uint32_t>(out.vertices.size());
    for (unsigned v = 0; v < am->mNumVertices; ++v) {
      const aiVector3D& p = am->mVertices[v];
      out.vertices.push_back({p.x, p.y, p.z});
    }
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const aiFace& face = am->mFaces[f];
      if (face.mNumIndices != 3 || face.mIndices == nullptr) continue;  // points, lines
      Face tri;
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= am->mNumVertices) {
          return absl::InvalidArgumentError(
              absl::StrCat("part ", m, " face ", f, " index ", face.mIndices[k], " >= ",
                           am->mNumVertices, " vertices"));
        }
        tri[k] = base + face.mIndices[k];
      }
      out.faces.push_back(tri);
    }
  }
  if (absl::Status s = Validate(out, options.limits); !s.ok()) return s;
  return out;
}

// Shared by both entry points: `path` non-empty means read from disk (sidecar files
// visible), otherwise from `bytes`.
absl::StatusOr<TriangleMesh> Load(std::string_view bytes, std::string_view filename,
                                  const std::string& path, const LoadOptions& options) {
  if (bytes.empty()) return absl::InvalidArgumentError("mesh input is empty");
  if (bytes.size() > options.max_file_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat("mesh input has ", bytes.size(),
                                                     " bytes, limit is ",
                                                     options.max_file_bytes));
  }
  std::string ext = LowerExtension(filename);
  uint64_t off_faces = 0;
  const bool is_off = ext == "off" || (ext.empty() && LooksLikeOff(bytes));
  if (is_off) {
    if (absl::Status s = PrecheckOff(bytes, options, &off_faces); !s.ok()) return s;
  }
  if (ext == "ply" || (ext.empty() && LooksLikePly(bytes))) {
    if (!LooksLikePly(bytes)) {
      return absl::InvalidArgumentError("PLY input does not start with 'ply'");
    }
    if (absl::Status s = PrecheckPly(bytes, options); !s.ok()) return s;
  }

  // Assimp's default logger is a NullLogger unless someone created one; keep it so.
  if (!Assimp::DefaultLogger::isNullLogger()) Assimp::DefaultLogger::kill();
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = nullptr;
  try {
    if (!path.empty()) {
      scene = importer.ReadFile(path, 0);
    } else {
      if (!ext.empty() && !importer.IsExtensionSupported("." + ext)) ext.clear();
      importer.SetIOHandler(new NoFilesIOSystem);  // the importer owns it
      scene = importer.ReadFileFromMemory(bytes.data(), bytes.size(), 0, ext.c_str());
    }
    if (scene == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("cannot parse mesh '", std::string(filename), "': ",
                       ImporterError(importer)));
    }
    // Faces as the file declares them, before triangulation: an OFF with fewer faces than
    // its header says is truncated (assimp stops quietly at the end of the input).
    if (is_off) {
      uint64_t raw_faces = 0;
      for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
        if (scene->mMeshes[m] != nullptr) raw_faces += scene->mMeshes[m]->mNumFaces;
      }
      if (raw_faces < off_faces) {
        return absl::InvalidArgumentError(absl::StrCat("OFF declares ", off_faces,
                                                       " faces but holds ", raw_faces,
                                                       " (truncated?)"));
      }
    }
    scene = importer.ApplyPostProcessing(kPostProcess);
    if (scene == nullptr) {
      return absl::InvalidArgumentError(
          absl::StrCat("invalid mesh '", std::string(filename), "': ",
                       ImporterError(importer)));
    }
    return SceneToMesh(scene, options);
  } catch (const std::bad_alloc&) {
    return absl::ResourceExhaustedError(
        absl::StrCat("out of memory while parsing mesh '", std::string(filename), "'"));
  } catch (const std::exception& e) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot parse mesh '", std::string(filename), "': ", e.what()));
  } catch (...) {
    return absl::InvalidArgumentError(
        absl::StrCat("cannot parse mesh '", std::string(filename), "'"));
  }
}

}  // namespace

absl::StatusOr<TriangleMesh> LoadMeshFromMemory(std::string_view bytes,
                                                std::string_view filename,
                                                const LoadOptions& options) {
  return Load(bytes, filename, "", options);
}

absl::StatusOr<TriangleMesh> LoadMeshFile(const std::string& path, const LoadOptions& options) {
  std::error_code ec;
  if (!std::filesystem::is_regular_file(path, ec)) {
    return absl::NotFoundError(absl::StrCat("no mesh file ", path));
  }
  const uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return absl::NotFoundError(absl::StrCat("cannot stat ", path, ": ", ec.message()));
  if (size > options.max_file_bytes) {
    return absl::ResourceExhaustedError(absl::StrCat("mesh file ", path, " has ", size,
                                                     " bytes, limit is ",
                                                     options.max_file_bytes));
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot open ", path));
  std::string bytes(static_cast<size_t>(size), '\0');
  in.read(bytes.data(), static_cast<std::streamsize>(size));
  if (!in) return absl::InternalError(absl::StrCat("cannot read ", path));
  return Load(bytes, path, path, options);
}

std::string ToOffString(const TriangleMesh& mesh) {
  std::string s = absl::StrCat("OFF\n", mesh.vertices.size(), " ", mesh.faces.size(), " 0\n");
  s.reserve(s.size() + mesh.vertices.size() * 36 + mesh.faces.size() * 24);
  char buf[128];
  for (const Vec3& p : mesh.vertices) {
    // %.9g round-trips a float exactly.
    const int n = std::snprintf(buf, sizeof(buf), "%.9g %.9g %.9g\n", p[0], p[1], p[2]);
    s.append(buf, static_cast<size_t>(n));
  }
  for (const Face& f : mesh.faces) {
    const int n = std::snprintf(buf, sizeof(buf), "3 %u %u %u\n", f[0], f[1], f[2]);
    s.append(buf, static_cast<size_t>(n));
  }
  return s;
}

absl::Status SaveOff(const TriangleMesh& mesh, const std::string& path) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) return absl::InternalError(absl::StrCat("cannot create ", path));
  const std::string s = ToOffString(mesh);
  out.write(s.data(), static_cast<std::streamsize>(s.size()));
  out.close();
  if (!out) return absl::InternalError(absl::StrCat("cannot write ", path));
  return absl::OkStatus();
}

}  // namespace lightbone::mesh
