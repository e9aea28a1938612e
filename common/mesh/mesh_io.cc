// File: mesh_io.cc
//
// OFF and PLY are read by Lightbone's own strict readers (OFF below, PLY in
// ply_reader.cc): assimp 5.2 clamps bad OFF indices, fills truncated PLY bodies with
// zeros, and crashes or hangs on some malformed PLY headers. Both readers check the
// declared sizes against the limits and the input length before allocating (a 40-byte
// OFF claiming 10^12 vertices is refused, not handed to the allocator). Every other
// format goes through assimp: OBJ and STL in process (with only their own importers),
// the rest in a sandboxed child process (see RunIsolated). After the import (with node transforms
// applied by aiProcess_PreTransformVertices), the sizes are checked again before our own
// buffers are allocated, every triangle of every part is merged into one mesh, and the
// result is validated.
#include "common/mesh/mesh_io.h"

#include <assimp/BaseImporter.h>
#include <assimp/IOStream.hpp>
#include <assimp/IOSystem.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <memory>
#include <set>
#include <string>
#include <type_traits>
#include <vector>

#include "absl/strings/ascii.h"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "common/mesh/ply_reader.h"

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
  if (t.size() > 1 && t[1] == "BINARY") {
    return absl::InvalidArgumentError("binary OFF is not supported");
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

// Lightbone reads OFF itself rather than through assimp: assimp 5.2's OFF importer
// clamps out-of-range indices to the last vertex and stops quietly at a truncation, both
// of which must be errors here, and OFF is the format Lightbone writes (SaveOff). The
// reader is line based like every common OFF tool: a vertex line holds x y z (colors or
// normals after them are ignored), a face line holds n i1 .. in (colors after them are
// ignored); '#' starts a comment. Polygons are fanned into triangles.
class LineReader {
 public:
  explicit LineReader(std::string_view s) : s_(s) {}
  // Next non-empty, non-comment line, without its comment; false at the end.
  bool Next(std::string_view* line) {
    while (pos_ < s_.size()) {
      size_t end = s_.find('\n', pos_);
      if (end == std::string_view::npos) end = s_.size();
      std::string_view l = s_.substr(pos_, end - pos_);
      pos_ = end + 1;
      ++line_number_;
      if (size_t hash = l.find('#'); hash != std::string_view::npos) l = l.substr(0, hash);
      while (!l.empty() && std::isspace(static_cast<unsigned char>(l.front()))) l.remove_prefix(1);
      while (!l.empty() && std::isspace(static_cast<unsigned char>(l.back()))) l.remove_suffix(1);
      if (!l.empty()) {
        *line = l;
        return true;
      }
    }
    return false;
  }
  size_t line_number() const { return line_number_; }

 private:
  std::string_view s_;
  size_t pos_ = 0;
  size_t line_number_ = 0;
};

// Parses the next number of `line` into `value`, advancing `line`.
template <typename T>
bool NextNumber(std::string_view* line, T* value) {
  while (!line->empty() && std::isspace(static_cast<unsigned char>(line->front()))) {
    line->remove_prefix(1);
  }
  if (line->empty()) return false;
  const char* first = line->data();
  const char* last = first + line->size();
  if constexpr (std::is_floating_point_v<T>) {
    // from_chars does not accept a leading '+'.
    if (*first == '+') ++first;
  }
  auto [ptr, ec] = std::from_chars(first, last, *value);
  if (ec != std::errc() || (ptr != last && !std::isspace(static_cast<unsigned char>(*ptr)))) {
    return false;
  }
  line->remove_prefix(static_cast<size_t>(ptr - line->data()));
  return true;
}

absl::StatusOr<TriangleMesh> ParseOff(std::string_view bytes, const LoadOptions& options) {
  uint64_t declared_faces = 0;
  if (absl::Status s = PrecheckOff(bytes, options, &declared_faces); !s.ok()) return s;
  LineReader reader(bytes);
  std::string_view line;
  reader.Next(&line);  // keyword, perhaps followed by the counts
  const size_t keyword_end = line.find_first_of(" \t\r");
  const std::string_view keyword = line.substr(0, keyword_end);
  if (keyword.find("BINARY") != std::string_view::npos ||
      line.find("BINARY") != std::string_view::npos) {
    return absl::InvalidArgumentError("binary OFF is not supported");
  }
  if (keyword.find('4') != std::string_view::npos || keyword.find('n') != std::string_view::npos) {
    return absl::InvalidArgumentError("OFF with other than 3 dimensions is not supported");
  }
  std::string_view counts =
      keyword_end == std::string_view::npos ? std::string_view() : line.substr(keyword_end);
  while (!counts.empty() && std::isspace(static_cast<unsigned char>(counts.front()))) {
    counts.remove_prefix(1);
  }
  if (counts.empty() && !reader.Next(&counts)) {
    return absl::InvalidArgumentError("OFF header has no counts line");
  }
  uint64_t nv = 0, nf = 0;
  if (!NextNumber(&counts, &nv) || !NextNumber(&counts, &nf)) {
    return absl::InvalidArgumentError("OFF counts line must give vertex and face counts");
  }
  TriangleMesh mesh;
  mesh.vertices.resize(nv);
  for (uint64_t v = 0; v < nv; ++v) {
    if (!reader.Next(&line)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "OFF declares ", nv, " vertices but ends after ", v, " (truncated?)"));
    }
    Vec3& p = mesh.vertices[v];
    for (int k = 0; k < 3; ++k) {
      if (!NextNumber(&line, &p[k])) {
        return absl::InvalidArgumentError(absl::StrCat("OFF line ", reader.line_number(),
                                                       ": vertex ", v,
                                                       " needs 3 numbers"));
      }
    }
  }
  mesh.faces.reserve(nf);
  for (uint64_t f = 0; f < nf; ++f) {
    if (!reader.Next(&line)) {
      return absl::InvalidArgumentError(absl::StrCat(
          "OFF declares ", nf, " faces but ends after ", f, " (truncated?)"));
    }
    uint32_t n = 0;
    if (!NextNumber(&line, &n)) {
      return absl::InvalidArgumentError(
          absl::StrCat("OFF line ", reader.line_number(), ": face ", f, " has no size"));
    }
    uint32_t first = 0, prev = 0;
    for (uint32_t k = 0; k < n; ++k) {
      uint32_t i = 0;
      if (!NextNumber(&line, &i)) {
        return absl::InvalidArgumentError(absl::StrCat("OFF line ", reader.line_number(),
                                                       ": face ", f, " needs ", n,
                                                       " indices"));
      }
      if (i >= nv) {
        return absl::InvalidArgumentError(
            absl::StrCat("OFF face ", f, " index ", i, " >= ", nv, " vertices"));
      }
      if (k == 0) first = i;
      if (k >= 2) {
        if (mesh.faces.size() >= options.limits.max_faces) {
          return absl::ResourceExhaustedError(absl::StrCat(
              "OFF polygons give more than ", options.limits.max_faces, " triangles"));
        }
        mesh.faces.push_back({first, prev, i});
      }
      prev = i;
    }
  }
  if (absl::Status s = Validate(mesh, options.limits); !s.ok()) return s;
  return mesh;
}

// assimp's OBJ number parser reads "nan" or "inf" as ordinary values; a vertex line
// whose coordinates are not finite numbers is refused here, naming the line.
absl::Status PrecheckObjVertices(std::string_view bytes) {
  LineReader reader(bytes);
  std::string_view line;
  while (reader.Next(&line)) {
    if (line.size() < 2 || line[0] != 'v' || (line[1] != ' ' && line[1] != '\t')) continue;
    line.remove_prefix(2);
    for (int k = 0; k < 3; ++k) {
      float value = 0;
      std::string_view before = line;
      if (!NextNumber(&line, &value) || !std::isfinite(value)) {
        while (!before.empty() && std::isspace(static_cast<unsigned char>(before.front()))) {
          before.remove_prefix(1);
        }
        const std::string token(before.substr(0, std::min<size_t>(before.find(' '), 20)));
        return absl::InvalidArgumentError(absl::StrCat("OBJ line ", reader.line_number(),
                                                       ": vertex coordinate '", token,
                                                       "' is not a finite number"));
      }
    }
  }
  return absl::OkStatus();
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

// assimp 5.2's OBJ importer puts the `l` (line) records of a group into the same aiMesh
// as its faces without setting aiPrimitiveType_LINE, and aiProcess_ValidateDataStructure
// then refuses the whole file (4 of the Scopia catalogue's models). Recomputing each
// mesh's primitive types from its faces lets aiProcess_SortByPType split the lines off
// and drop them (AI_CONFIG_PP_SBP_REMOVE), as for any other file with lines.
void FixPrimitiveTypes(aiScene* scene) {
  if (scene == nullptr || scene->mMeshes == nullptr) return;
  for (unsigned m = 0; m < scene->mNumMeshes; ++m) {
    aiMesh* am = scene->mMeshes[m];
    if (am == nullptr || am->mFaces == nullptr) continue;
    unsigned types = 0;
    for (unsigned f = 0; f < am->mNumFaces; ++f) {
      const unsigned n = am->mFaces[f].mNumIndices;
      types |= n == 1   ? aiPrimitiveType_POINT
               : n == 2 ? aiPrimitiveType_LINE
               : n == 3 ? aiPrimitiveType_TRIANGLE
                        : aiPrimitiveType_POLYGON;
    }
    am->mPrimitiveTypes = types;
  }
}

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

// Formats whose assimp importers run in this process: OBJ (the catalogue's format) and
// STL, whose readers survived mutation testing of real files (tests/unit/mesh
// MutatedFiles... and thousands more mutations during development). glTF did not: a
// mutated glTF 1.0 file trips an ai_assert in assimp's glTF importer, which aborts the
// process, so glTF goes to the child like every other format. A child costs ~5 ms plus
// the copy-on-write faults of a cold heap (bed1.obj: ~70 ms in a child, 6 ms here).
// Only the importers registered for the extension are kept, so a hostile file named
// .obj cannot reach another importer through assimp's detection by content.
bool TrustedInProcess(const std::string& ext) { return ext == "obj" || ext == "stl"; }

// Parses with assimp in this process: from disk when `path` is set (sidecar files
// visible), otherwise from `bytes` with no file access at all. With `only_ext`, every
// importer not registered for `ext` is removed first.
absl::StatusOr<TriangleMesh> ImportWithAssimp(std::string_view bytes, std::string ext,
                                              std::string_view filename,
                                              const std::string& path, bool only_ext,
                                              const LoadOptions& options) {
  // Assimp logs through DefaultLogger, a NullLogger until someone calls
  // DefaultLogger::create; Lightbone never does, so parsing stays quiet. Problems reach
  // the caller through the returned status (assimp's own error string included).
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE,
                              aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  std::vector<std::unique_ptr<Assimp::BaseImporter>> removed;  // ours once unregistered
  if (only_ext) {
    std::vector<Assimp::BaseImporter*> others;
    for (size_t i = 0; i < importer.GetImporterCount(); ++i) {
      Assimp::BaseImporter* imp = importer.GetImporter(i);
      if (imp == nullptr) continue;
      std::set<std::string> extensions;
      imp->GetExtensionList(extensions);
      if (extensions.count(ext) == 0) others.push_back(imp);
    }
    for (Assimp::BaseImporter* imp : others) {
      if (importer.UnregisterLoader(imp) == aiReturn_SUCCESS) removed.emplace_back(imp);
    }
  }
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
    FixPrimitiveTypes(const_cast<aiScene*>(scene));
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

// --- Running an importer in a child process -------------------------------------------
//
// assimp's importers are not hardened against hostile input: mutating valid files made
// its COLLADA reader spin forever, its PLY reader crash and its glTF reader abort on an
// assertion. So every assimp import other than the TrustedInProcess formats runs in a forked child with a CPU and address-space limit and a wall-clock deadline; the
// mesh (already validated) comes back through a pipe. A crash, hang or memory bomb in
// the importer becomes an error status here instead of taking the server down. The
// child only parses, writes the pipe and _exit()s: it touches no lock another thread of
// the parent could have held except malloc's, which glibc makes safe across fork.

bool WriteAll(int fd, const void* data, size_t n) {
  const char* p = static_cast<const char*>(data);
  while (n > 0) {
    const ssize_t w = ::write(fd, p, n);
    if (w < 0 && errno == EINTR) continue;
    if (w <= 0) return false;
    p += w;
    n -= static_cast<size_t>(w);
  }
  return true;
}

void ChildReport(int fd, const absl::StatusOr<TriangleMesh>& result) {
  const int32_t code = static_cast<int32_t>(result.status().code());
  const std::string message(result.status().message().substr(0, 4000));
  const uint32_t len = static_cast<uint32_t>(message.size());
  const uint64_t nv = result.ok() ? result->vertices.size() : 0;
  const uint64_t nf = result.ok() ? result->faces.size() : 0;
  bool ok = WriteAll(fd, &code, 4) && WriteAll(fd, &len, 4) &&
            WriteAll(fd, message.data(), len) && WriteAll(fd, &nv, 8) && WriteAll(fd, &nf, 8);
  if (ok && result.ok()) {
    ok = WriteAll(fd, result->vertices.data(), nv * sizeof(Vec3)) &&
         WriteAll(fd, result->faces.data(), nf * sizeof(Face));
  }
  (void)ok;
}

size_t CurrentAddressSpaceBytes() {
  std::ifstream statm("/proc/self/statm");
  size_t pages = 0;
  statm >> pages;
  return pages * static_cast<size_t>(::sysconf(_SC_PAGESIZE));
}

template <typename Work>
absl::StatusOr<TriangleMesh> RunIsolated(Work work, std::string_view filename,
                                         const LoadOptions& options) {
  const std::string name(filename);
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) {
    return absl::InternalError(absl::StrCat("pipe: ", std::strerror(errno)));
  }
  const size_t address_space = CurrentAddressSpaceBytes() + options.importer_memory_bytes;
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(fds[0]);
    ::close(fds[1]);
    return absl::ResourceExhaustedError(absl::StrCat("fork: ", std::strerror(errno)));
  }
  if (pid == 0) {  // child
    ::close(fds[0]);
    // assimp prints assertion failures to stderr; the parent reports them instead.
    const int devnull = ::open("/dev/null", O_WRONLY);
    if (devnull >= 0) ::dup2(devnull, STDERR_FILENO);
    rlimit cpu{};
    cpu.rlim_cur = cpu.rlim_max =
        static_cast<rlim_t>(std::max(1.0, std::ceil(options.importer_timeout_seconds)));
    ::setrlimit(RLIMIT_CPU, &cpu);
    rlimit as{};
    as.rlim_cur = as.rlim_max = address_space;
    ::setrlimit(RLIMIT_AS, &as);
    ChildReport(fds[1], work());
    ::_exit(0);
  }
  ::close(fds[1]);
  // Parent: read everything the child writes, until EOF or the deadline.
  std::string data;
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(options.importer_timeout_seconds);
  bool timed_out = false;
  char buf[1 << 16];
  for (;;) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) {
      timed_out = true;
      break;
    }
    pollfd pfd{fds[0], POLLIN, 0};
    const int pr = ::poll(&pfd, 1, static_cast<int>(std::min<int64_t>(left.count(), 1000)));
    if (pr < 0 && errno == EINTR) continue;
    if (pr < 0) break;
    if (pr == 0) continue;
    const ssize_t n = ::read(fds[0], buf, sizeof(buf));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) break;  // EOF (child done or dead) or error
    data.append(buf, static_cast<size_t>(n));
  }
  ::close(fds[0]);
  if (timed_out) ::kill(pid, SIGKILL);
  int wstatus = 0;
  while (::waitpid(pid, &wstatus, 0) < 0 && errno == EINTR) {
  }
  if (timed_out) {
    return absl::InvalidArgumentError(absl::StrCat(
        "parsing mesh '", name, "' did not finish within ",
        options.importer_timeout_seconds, " s (malformed input?)"));
  }
  // Decode the report.
  size_t at = 0;
  auto take = [&](void* out, size_t n) {
    if (data.size() - at < n) return false;
    std::memcpy(out, data.data() + at, n);
    at += n;
    return true;
  };
  int32_t code = 0;
  uint32_t len = 0;
  uint64_t nv = 0, nf = 0;
  std::string message;
  bool complete = take(&code, 4) && take(&len, 4) && len <= 4000 && data.size() - at >= len;
  if (complete) {
    message = data.substr(at, len);
    at += len;
    complete = take(&nv, 8) && take(&nf, 8);
  }
  if (!complete) {
    if (WIFSIGNALED(wstatus)) {
      const int sig = WTERMSIG(wstatus);
      if (sig == SIGXCPU) {
        return absl::InvalidArgumentError(absl::StrCat(
            "parsing mesh '", name, "' used more than ", options.importer_timeout_seconds,
            " s of CPU (malformed input?)"));
      }
      return absl::InvalidArgumentError(absl::StrCat("the importer crashed (signal ", sig,
                                                     ") on mesh '", name,
                                                     "': malformed input"));
    }
    return absl::InternalError(absl::StrCat("the importer for mesh '", name,
                                            "' ended without a result"));
  }
  if (code != 0) return absl::Status(static_cast<absl::StatusCode>(code), message);
  if (nv > options.limits.max_vertices || nf > options.limits.max_faces ||
      data.size() - at != nv * sizeof(Vec3) + nf * sizeof(Face)) {
    return absl::InternalError(absl::StrCat("the importer for mesh '", name,
                                            "' returned a malformed result"));
  }
  TriangleMesh mesh;
  mesh.vertices.resize(nv);
  mesh.faces.resize(nf);
  take(mesh.vertices.data(), nv * sizeof(Vec3));
  take(mesh.faces.data(), nf * sizeof(Face));
  return mesh;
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
  if (ext == "off" || (ext.empty() && LooksLikeOff(bytes))) return ParseOff(bytes, options);
  if (ext == "obj") {
    if (absl::Status s = PrecheckObjVertices(bytes); !s.ok()) return s;
  }
  if (ext == "ply" || (ext.empty() && LooksLikePly(bytes))) return ParsePly(bytes, options);
  if (TrustedInProcess(ext)) return ImportWithAssimp(bytes, ext, filename, path, true, options);
  // Everything else (COLLADA, 3DS, FBX, ... or a format to be guessed) in a child.
  return RunIsolated(
      [&] { return ImportWithAssimp(bytes, ext, filename, path, false, options); }, filename,
      options);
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
