// File: progressive.h
//
// Progressive meshes (Hoppe 1996, "Progressive Meshes"): a mesh stored as a coarse base
// mesh plus a stream of vertex splits, each the inverse of one half-edge collapse, in the
// compact binary format of docs/PROGRESSIVE.md ("LBPM"). Half-edge collapses (the
// surviving vertex keeps its exact position) ordered by Garland-Heckbert quadric error
// make every vertex keep its input coordinates, so a full decode gives back the input's
// vertices bit for bit and its faces (same vertex triples, same orientation), both up to
// order. The collapses respect the link condition and never move boundary vertices, so
// every prefix of the stream decodes to a 2-manifold of the input's topology.
//
// The stream is self-checking (a CRC-32 on the header, on the base mesh and on every chunk
// of vertex splits): truncated or corrupted input gives InvalidArgument, never a crash.
#ifndef LIGHTBONE_COMMON_MESHOPT_PROGRESSIVE_H_
#define LIGHTBONE_COMMON_MESHOPT_PROGRESSIVE_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"

namespace lightbone::meshopt {

struct ProgressiveOptions {
  // Stop collapsing at or below this many faces (0: as coarse as the checks allow).
  size_t base_faces = 0;
  // Vertex splits per chunk: the first chunk has 64, each next one twice as many, up to
  // this many (so that a streamed mesh refines quickly at first). 64..1048576.
  size_t max_chunk_vsplits = 8192;
};

struct ProgressiveInfo {
  size_t base_vertices = 0, base_faces = 0;
  size_t vsplits = 0;
  size_t vertices = 0, faces = 0;  // of the full mesh
  size_t chunks = 0;
  size_t bytes = 0;
};

// Encodes `mesh`, which must be an oriented 2-manifold (boundaries allowed). Vertices no
// face uses are not stored. InvalidArgument: invalid or non-manifold mesh, bad options.
absl::StatusOr<std::string> EncodeProgressive(const mesh::TriangleMesh& mesh,
                                              const ProgressiveOptions& options = {},
                                              const ProgressFn& progress = {},
                                              ProgressiveInfo* info = nullptr);

// The header's counts.
struct ProgressiveHeader {
  uint32_t version = 0;
  size_t base_vertices = 0, base_faces = 0, vsplits = 0;
};

// Incremental decoder: Feed() bytes as they arrive (any split); every complete, verified
// unit (header, base mesh, chunk of vertex splits) is applied at once, so Mesh() is
// always the finest level received so far.
class ProgressiveDecoder {
 public:
  // Stop refining at this many vertices (the base mesh is never cut).
  explicit ProgressiveDecoder(size_t max_vertices = SIZE_MAX) : max_vertices_(max_vertices) {}

  // InvalidArgument on a bad magic/version, a checksum mismatch, an inconsistent split
  // or bytes after the end; the decoder is then unusable.
  absl::Status Feed(std::string_view bytes);

  bool HasHeader() const { return state_ > State::kHeader; }
  bool HasBase() const { return state_ > State::kBase; }
  // All vertex splits applied (or max_vertices reached).
  bool Complete() const { return state_ == State::kDone; }
  // OK when Complete(); otherwise InvalidArgument saying where the stream was cut.
  absl::Status Finish() const;

  const ProgressiveHeader& header() const { return header_; }
  size_t AppliedSplits() const { return applied_; }
  size_t VertexCount() const { return positions_.size(); }
  size_t FaceCount() const { return faces_.size(); }
  // The current level of detail (empty before the base mesh arrived).
  mesh::TriangleMesh Mesh() const;

 private:
  enum class State { kHeader, kBase, kChunks, kDone, kError };
  // Returns false (and consumes nothing) when the buffer does not yet hold the whole unit.
  absl::StatusOr<bool> ParseHeader();
  absl::StatusOr<bool> ParseBase();
  absl::StatusOr<bool> ParseChunk();
  absl::Status ApplySplit(std::string_view* in);
  absl::Status Fail(absl::Status s) {
    state_ = State::kError;
    error_ = s;
    return s;
  }

  size_t max_vertices_;
  State state_ = State::kHeader;
  absl::Status error_;
  std::string buffer_;
  size_t consumed_ = 0;  // of buffer_
  size_t chunk_index_ = 0;
  size_t base_bytes_ = 0;
  ProgressiveHeader header_;
  size_t applied_ = 0;
  std::vector<mesh::Vec3> positions_;
  std::vector<mesh::Face> faces_;
  std::vector<std::vector<uint32_t>> vfaces_;
  std::vector<uint32_t> scratch_;
};

// Decodes a whole stream up to `max_vertices` vertices. InvalidArgument for a truncated
// (when max_vertices was not reached), corrupted or malformed stream.
absl::StatusOr<mesh::TriangleMesh> DecodeProgressive(std::string_view bytes,
                                                     size_t max_vertices = SIZE_MAX);

// Cuts a stream into its units: [header + base mesh, chunk 1, chunk 2, ...], the pieces
// StreamProgressive sends one message each. InvalidArgument as DecodeProgressive.
absl::StatusOr<std::vector<std::string_view>> SplitProgressive(std::string_view bytes);

// True when both meshes have the same referenced vertices (bit-exact coordinates) and the
// same faces as oriented triples of positions, each as a multiset (order ignored).
bool SameMeshUpToOrder(const mesh::TriangleMesh& a, const mesh::TriangleMesh& b);

}  // namespace lightbone::meshopt

#endif  // LIGHTBONE_COMMON_MESHOPT_PROGRESSIVE_H_
