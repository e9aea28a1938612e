#include "common/meshopt/progressive.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>
#include <tuple>

#include "absl/strings/str_cat.h"
#include "common/meshopt/edge_collapse.h"
#include "common/meshopt/topology.h"

namespace lightbone::meshopt {
namespace {

constexpr char kMagic[4] = {'L', 'B', 'P', 'M'};
constexpr uint32_t kVersion = 1;
constexpr size_t kFirstChunk = 64;
constexpr size_t kMaxCount = 40'000'000;       // vertices, faces or splits in a stream
constexpr size_t kMaxUnitBytes = 1u << 30;     // one base section or chunk
using internal::kNone;

// ---- byte-level coding ----------------------------------------------------------------

uint32_t Crc32(std::string_view data) {
  static const auto table = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  uint32_t c = 0xFFFFFFFFu;
  for (unsigned char b : data) c = table[(c ^ b) & 0xFF] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void PutVarint(uint64_t v, std::string* out) {
  while (v >= 0x80) {
    out->push_back(static_cast<char>((v & 0x7F) | 0x80));
    v >>= 7;
  }
  out->push_back(static_cast<char>(v));
}

void PutU32(uint32_t v, std::string* out) {
  for (int i = 0; i < 4; ++i) out->push_back(static_cast<char>((v >> (8 * i)) & 0xFF));
}

// False when `in` ends before the varint does (or it is longer than 10 bytes).
bool GetVarint(std::string_view* in, uint64_t* v) {
  uint64_t r = 0;
  for (int i = 0; i < 10 && i < static_cast<int>(in->size()); ++i) {
    const uint8_t b = static_cast<uint8_t>((*in)[i]);
    r |= uint64_t{b & 0x7Fu} << (7 * i);
    if ((b & 0x80) == 0) {
      in->remove_prefix(i + 1);
      *v = r;
      return true;
    }
  }
  return false;
}

bool GetU32(std::string_view* in, uint32_t* v) {
  if (in->size() < 4) return false;
  uint32_t r = 0;
  for (int i = 0; i < 4; ++i) r |= uint32_t{static_cast<uint8_t>((*in)[i])} << (8 * i);
  in->remove_prefix(4);
  *v = r;
  return true;
}

uint64_t ZigZag(int64_t v) { return (static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63); }
int64_t UnZigZag(uint64_t v) { return static_cast<int64_t>(v >> 1) ^ -static_cast<int64_t>(v & 1); }

// Order-preserving map of float bit patterns onto uint32 (so nearby floats have nearby keys).
uint32_t FloatKey(float f) {
  uint32_t b = 0;
  std::memcpy(&b, &f, 4);
  return (b & 0x80000000u) ? ~b : (b | 0x80000000u);
}
float KeyFloat(uint32_t k) {
  const uint32_t b = (k & 0x80000000u) ? (k & 0x7FFFFFFFu) : ~k;
  float f;
  std::memcpy(&f, &b, 4);
  return f;
}

// The split vertex's predicted position: the mean of its future neighbours in walk order.
mesh::Vec3 Predict(const std::vector<mesh::Vec3>& pos, const uint32_t* ring, size_t count) {
  double s[3] = {0, 0, 0};
  for (size_t i = 0; i < count; ++i) {
    for (int c = 0; c < 3; ++c) s[c] += pos[ring[i]][c];
  }
  return {static_cast<float>(s[0] / count), static_cast<float>(s[1] / count),
          static_cast<float>(s[2] / count)};
}

absl::Status Corrupt(const std::string& what) {
  return absl::InvalidArgumentError(absl::StrCat("corrupted progressive mesh: ", what));
}

// ---- encoder ----------------------------------------------------------------------------

struct Record {
  uint32_t u, v;
  uint32_t ring_begin, ring_size;       // u's ring in walk order: v, a, r1 .. b
  uint32_t vring_begin, vring_size;     // v's neighbours after the collapse
};

}  // namespace

absl::StatusOr<std::string> EncodeProgressive(const mesh::TriangleMesh& mesh,
                                              const ProgressiveOptions& options,
                                              const ProgressFn& progress,
                                              ProgressiveInfo* info) {
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  if (options.max_chunk_vsplits < 64 || options.max_chunk_vsplits > (1u << 20)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "max_chunk_vsplits must be in 64..1048576, got ", options.max_chunk_vsplits));
  }
  const TopologyReport topo = AnalyzeTopology(mesh);
  if (!topo.IsManifold()) {
    return absl::InvalidArgumentError(
        "a progressive mesh needs an oriented 2-manifold input: " + topo.Summary());
  }
  internal::EdgeCollapser engine;
  internal::CollapseOptions copts;
  copts.half_edge = true;
  copts.keep_boundary = true;
  if (absl::Status s = engine.Init(mesh, copts); !s.ok()) return s;

  std::vector<Record> records;
  std::vector<uint32_t> rings;
  std::vector<uint32_t> mark(mesh.vertices.size(), 0);
  uint32_t tag = 0;
  std::vector<uint32_t> fs, ws;  // faces around u, around a vertex of the merged ring
  absl::Status hook_status;
  const auto hook = [&](uint32_t u, uint32_t v) {
    Record r;
    r.u = u;
    r.v = v;
    r.ring_begin = static_cast<uint32_t>(rings.size());
    engine.VertexFaces(u, &fs);
    // Face with corner u followed by v, then walk u's fan.
    auto next_of = [&](uint32_t fi, uint32_t* next, uint32_t* prev) {
      const mesh::Face& f = engine.Face(fi);
      const int k = f[0] == u ? 0 : (f[1] == u ? 1 : 2);
      *next = f[(k + 1) % 3];
      *prev = f[(k + 2) % 3];
    };
    uint32_t want = v;
    rings.push_back(v);
    for (size_t step = 0; step < fs.size(); ++step) {
      bool found = false;
      for (uint32_t fi : fs) {
        uint32_t nx, pv;
        next_of(fi, &nx, &pv);
        if (nx == want) {
          want = pv;
          found = true;
          break;
        }
      }
      if (!found) {
        hook_status = absl::InternalError("progressive encoder: open fan at an interior vertex");
        break;
      }
      if (want == v) break;
      rings.push_back(want);
    }
    r.ring_size = static_cast<uint32_t>(rings.size() - r.ring_begin);
    // v's neighbours after the collapse: N(v) + N(u) - {u, v}.
    r.vring_begin = static_cast<uint32_t>(rings.size());
    ++tag;
    mark[u] = mark[v] = tag;
    for (uint32_t w : {u, v}) {
      engine.VertexFaces(w, &ws);
      for (uint32_t fi : ws) {
        for (uint32_t x : engine.Face(fi)) {
          if (mark[x] == tag) continue;
          mark[x] = tag;
          rings.push_back(x);
        }
      }
    }
    r.vring_size = static_cast<uint32_t>(rings.size() - r.vring_begin);
    records.push_back(r);
  };
  internal::CollapseStats stats;
  if (absl::Status s = engine.Run(options.base_faces, 0.0, progress, hook, &stats, "progressive encode"); !s.ok()) {
    return s;
  }
  if (!hook_status.ok()) return hook_status;

  // Decoder ids: base vertices in input order, then one per split in decode order.
  std::vector<uint32_t> id;
  const mesh::TriangleMesh base = engine.Extract(&id);
  const uint32_t n0 = static_cast<uint32_t>(base.vertices.size());
  for (size_t i = 0; i < records.size(); ++i) {
    id[records[records.size() - 1 - i].u] = n0 + static_cast<uint32_t>(i);
  }

  std::string out;
  // Header.
  out.append(kMagic, 4);
  out.push_back(static_cast<char>(kVersion));
  out.push_back(0);  // flags
  PutVarint(base.vertices.size(), &out);
  PutVarint(base.faces.size(), &out);
  PutVarint(records.size(), &out);
  std::string base_section;
  base_section.reserve(base.vertices.size() * 12 + base.faces.size() * 6);
  for (const mesh::Vec3& p : base.vertices) {
    for (float c : p) {
      uint32_t b = 0;
      std::memcpy(&b, &c, 4);
      PutU32(b, &base_section);
    }
  }
  for (const mesh::Face& f : base.faces) {
    for (uint32_t v : f) PutVarint(v, &base_section);
  }
  PutVarint(base_section.size(), &out);
  PutU32(Crc32(out), &out);
  out += base_section;
  PutU32(Crc32(base_section), &out);

  // Vertex splits, in reverse collapse order, in chunks.
  std::vector<uint32_t> sorted;
  std::string payload;
  size_t chunk = kFirstChunk, done = 0, chunks = 0;
  while (done < records.size()) {
    const size_t count = std::min(chunk, records.size() - done);
    payload.clear();
    for (size_t i = done; i < done + count; ++i) {
      const Record& r = records[records.size() - 1 - i];
      const uint32_t* ring = rings.data() + r.ring_begin;
      sorted.clear();
      for (uint32_t j = 0; j < r.vring_size; ++j) sorted.push_back(id[rings[r.vring_begin + j]]);
      std::sort(sorted.begin(), sorted.end());
      const uint32_t a = id[ring[1]];
      const size_t a_index = std::lower_bound(sorted.begin(), sorted.end(), a) - sorted.begin();
      const size_t k = r.ring_size - 2;  // faces that move to the new vertex
      PutVarint(id[r.v], &payload);
      const size_t k1 = k - 1;
      PutVarint(a_index * 8 + std::min<size_t>(k1, 7), &payload);
      if (k1 >= 7) PutVarint(k1 - 7, &payload);
      const mesh::Vec3 pred = Predict(mesh.vertices, ring, r.ring_size);
      for (int c = 0; c < 3; ++c) {
        const int64_t delta = int64_t{FloatKey(mesh.vertices[r.u][c])} - int64_t{FloatKey(pred[c])};
        PutVarint(ZigZag(delta), &payload);
      }
    }
    std::string unit;
    PutVarint(count, &unit);
    PutVarint(payload.size(), &unit);
    unit += payload;
    out += unit;
    PutU32(Crc32(unit), &out);
    done += count;
    ++chunks;
    chunk = std::min(chunk * 2, options.max_chunk_vsplits);
  }
  if (info != nullptr) {
    info->base_vertices = base.vertices.size();
    info->base_faces = base.faces.size();
    info->vsplits = records.size();
    info->vertices = base.vertices.size() + records.size();
    info->faces = base.faces.size() + 2 * records.size();
    info->chunks = chunks;
    info->bytes = out.size();
  }
  return out;
}

// ---- decoder ----------------------------------------------------------------------------

absl::StatusOr<bool> ProgressiveDecoder::ParseHeader() {
  std::string_view in(buffer_);
  in.remove_prefix(consumed_);
  const std::string_view start = in;
  if (in.size() < 6) {
    if (std::memcmp(in.data(), kMagic, std::min<size_t>(in.size(), 4)) != 0) {
      return Corrupt("not a Lightbone progressive mesh (bad magic)");
    }
    return false;
  }
  if (std::memcmp(in.data(), kMagic, 4) != 0) {
    return Corrupt("not a Lightbone progressive mesh (bad magic)");
  }
  const uint32_t version = static_cast<uint8_t>(in[4]);
  if (version != kVersion) {
    return absl::InvalidArgumentError(
        absl::StrCat("unsupported progressive mesh version ", version, " (this build reads ", kVersion, ")"));
  }
  in.remove_prefix(6);
  uint64_t nv = 0, nf = 0, ns = 0, bb = 0;
  if (!GetVarint(&in, &nv) || !GetVarint(&in, &nf) || !GetVarint(&in, &ns) ||
      !GetVarint(&in, &bb)) {
    if (in.size() >= 40) return Corrupt("header varint too long");
    return false;
  }
  const size_t header_len = start.size() - in.size();
  uint32_t crc = 0;
  if (!GetU32(&in, &crc)) return false;
  if (crc != Crc32(start.substr(0, header_len))) return Corrupt("header checksum mismatch");
  if (nv < 3 || nf < 1 || nv > kMaxCount || nf > kMaxCount || ns > kMaxCount || bb > kMaxUnitBytes) {
    return Corrupt(absl::StrCat("implausible header counts (", nv, " base vertices, ", nf,
                                " base faces, ", ns, " splits, ", bb, " base bytes)"));
  }
  header_.version = version;
  header_.base_vertices = nv;
  header_.base_faces = nf;
  header_.vsplits = ns;
  base_bytes_ = bb;
  consumed_ += header_len + 4;
  return true;
}

absl::StatusOr<bool> ProgressiveDecoder::ParseBase() {
  std::string_view in(buffer_);
  in.remove_prefix(consumed_);
  if (in.size() < base_bytes_ + 4) return false;
  std::string_view section = in.substr(0, base_bytes_);
  std::string_view tail = in.substr(base_bytes_);
  uint32_t crc = 0;
  GetU32(&tail, &crc);
  if (crc != Crc32(section)) return Corrupt("base mesh checksum mismatch");
  const size_t nv = header_.base_vertices, nf = header_.base_faces;
  // At least 12 bytes per vertex and 3 per face: checked before anything is allocated.
  if (section.size() < nv * 12 + nf * 3) {
    return Corrupt("base mesh shorter than its vertex and face counts");
  }
  positions_.resize(nv);
  for (size_t i = 0; i < nv; ++i) {
    for (int c = 0; c < 3; ++c) {
      uint32_t b = 0;
      GetU32(&section, &b);
      float f;
      std::memcpy(&f, &b, 4);
      if (!std::isfinite(f)) return Corrupt(absl::StrCat("base vertex ", i, " is not finite"));
      positions_[i][c] = f;
    }
  }
  faces_.resize(nf);
  vfaces_.assign(nv, {});
  for (size_t f = 0; f < nf; ++f) {
    for (int c = 0; c < 3; ++c) {
      uint64_t v;
      if (!GetVarint(&section, &v)) return Corrupt("base mesh faces cut short");
      if (v >= nv) return Corrupt(absl::StrCat("base face ", f, " index ", v, " >= ", nv, " vertices"));
      faces_[f][c] = static_cast<uint32_t>(v);
    }
    const mesh::Face& t = faces_[f];
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      return Corrupt(absl::StrCat("base face ", f, " repeats a vertex"));
    }
    for (uint32_t v : t) vfaces_[v].push_back(static_cast<uint32_t>(f));
  }
  if (!section.empty()) return Corrupt("extra bytes in the base mesh");
  consumed_ += base_bytes_ + 4;
  return true;
}

absl::Status ProgressiveDecoder::ApplySplit(std::string_view* in) {
  uint64_t v64, code, extra = 0;
  if (!GetVarint(in, &v64) || !GetVarint(in, &code)) return Corrupt("vertex split cut short");
  size_t k = (code & 7) + 1;
  if ((code & 7) == 7) {
    if (!GetVarint(in, &extra)) return Corrupt("vertex split cut short");
    if (extra > kMaxCount) return Corrupt("vertex split fan too large");
    k += extra;
  }
  const uint64_t a_index = code >> 3;
  const size_t n = positions_.size();
  if (v64 >= n) return Corrupt(absl::StrCat("vertex split of vertex ", v64, " >= ", n, " vertices"));
  const uint32_t v = static_cast<uint32_t>(v64);
  std::vector<uint32_t>& vf = vfaces_[v];
  // v's neighbours, sorted.
  scratch_.clear();
  for (uint32_t fi : vf) {
    for (uint32_t w : faces_[fi]) {
      if (w != v) scratch_.push_back(w);
    }
  }
  std::sort(scratch_.begin(), scratch_.end());
  scratch_.erase(std::unique(scratch_.begin(), scratch_.end()), scratch_.end());
  if (a_index >= scratch_.size()) return Corrupt("vertex split neighbour out of range");
  // (k == faces of v is legitimate on a boundary vertex whose old faces all touched u.)
  if (k > vf.size()) return Corrupt("vertex split moves more faces than its vertex has");
  const uint32_t a = scratch_[a_index];
  // Walk v's fan from the face (v, a, .) over k faces.
  auto corner = [&](uint32_t fi, uint32_t* next, uint32_t* prev) {
    const mesh::Face& f = faces_[fi];
    const int c = f[0] == v ? 0 : (f[1] == v ? 1 : 2);
    *next = f[(c + 1) % 3];
    *prev = f[(c + 2) % 3];
  };
  std::vector<uint32_t> ring;  // v, a, r1, ..., b
  std::vector<uint32_t> moved;
  ring.reserve(k + 2);
  moved.reserve(k);
  ring.push_back(v);
  ring.push_back(a);
  uint32_t want = a;
  for (size_t step = 0; step < k; ++step) {
    uint32_t face = kNone, prev = kNone;
    for (uint32_t fi : vf) {
      uint32_t nx, pv;
      corner(fi, &nx, &pv);
      if (nx == want) {
        face = fi;
        prev = pv;
        break;
      }
    }
    if (face == kNone) return Corrupt("vertex split walks off its vertex's fan");
    if (std::find(moved.begin(), moved.end(), face) != moved.end()) {
      return Corrupt("vertex split fan wraps around");
    }
    moved.push_back(face);
    ring.push_back(prev);
    want = prev;
  }
  const uint32_t b = ring.back();
  if (b == a) return Corrupt("vertex split with a single neighbour");
  const mesh::Vec3 pred = Predict(positions_, ring.data(), ring.size());
  mesh::Vec3 p;
  for (int c = 0; c < 3; ++c) {
    uint64_t zz;
    if (!GetVarint(in, &zz)) return Corrupt("vertex split position cut short");
    const int64_t key = int64_t{FloatKey(pred[c])} + UnZigZag(zz);
    if (key < 0 || key > int64_t{0xFFFFFFFF}) return Corrupt("vertex split position out of range");
    p[c] = KeyFloat(static_cast<uint32_t>(key));
    if (!std::isfinite(p[c])) return Corrupt("vertex split position is not finite");
  }
  // Apply: the moved faces go to the new vertex u; two new faces (u, v, a) and (v, u, b).
  const uint32_t u = static_cast<uint32_t>(n);
  positions_.push_back(p);
  vfaces_.emplace_back();
  std::vector<uint32_t>& uf = vfaces_[u];
  std::vector<uint32_t>& vf2 = vfaces_[v];
  for (uint32_t fi : moved) {
    for (uint32_t& w : faces_[fi]) {
      if (w == v) w = u;
    }
    uf.push_back(fi);
    vf2.erase(std::find(vf2.begin(), vf2.end(), fi));
  }
  const uint32_t f1 = static_cast<uint32_t>(faces_.size());
  faces_.push_back({u, v, a});
  faces_.push_back({v, u, b});
  uf.push_back(f1);
  uf.push_back(f1 + 1);
  vf2.push_back(f1);
  vf2.push_back(f1 + 1);
  vfaces_[a].push_back(f1);
  vfaces_[b].push_back(f1 + 1);
  ++applied_;
  return absl::OkStatus();
}

absl::StatusOr<bool> ProgressiveDecoder::ParseChunk() {
  std::string_view in(buffer_);
  in.remove_prefix(consumed_);
  const std::string_view start = in;
  uint64_t count = 0, len = 0;
  if (!GetVarint(&in, &count) || !GetVarint(&in, &len)) {
    if (in.size() >= 20) return Corrupt("chunk header varint too long");
    return false;
  }
  if (count == 0 || count > header_.vsplits - applied_ || len > kMaxUnitBytes) {
    return Corrupt(absl::StrCat("chunk ", chunk_index_, " has implausible sizes (", count,
                                " splits in ", len, " bytes)"));
  }
  if (in.size() < len + 4) return false;
  const size_t unit_len = start.size() - in.size() + len;
  std::string_view payload = in.substr(0, len);
  std::string_view tail = in.substr(len);
  uint32_t crc = 0;
  GetU32(&tail, &crc);
  if (crc != Crc32(start.substr(0, unit_len))) {
    return Corrupt(absl::StrCat("chunk ", chunk_index_, " checksum mismatch"));
  }
  for (uint64_t i = 0; i < count; ++i) {
    if (positions_.size() >= max_vertices_) break;
    absl::Status s = ApplySplit(&payload);
    if (!s.ok()) return s;
  }
  if (positions_.size() < max_vertices_ && !payload.empty()) {
    return Corrupt(absl::StrCat("chunk ", chunk_index_, " has trailing bytes"));
  }
  consumed_ += unit_len + 4;
  ++chunk_index_;
  return true;
}

absl::Status ProgressiveDecoder::Feed(std::string_view bytes) {
  if (state_ == State::kError) return error_;
  if (state_ == State::kDone) {
    if (!bytes.empty() && applied_ == header_.vsplits) {
      return Fail(Corrupt(absl::StrCat(bytes.size(), " bytes after the end of the stream")));
    }
    return absl::OkStatus();
  }
  buffer_.append(bytes.data(), bytes.size());
  while (true) {
    absl::StatusOr<bool> step = true;
    switch (state_) {
      case State::kHeader:
        step = ParseHeader();
        if (step.ok() && *step) state_ = State::kBase;
        break;
      case State::kBase:
        step = ParseBase();
        if (step.ok() && *step) state_ = State::kChunks;
        break;
      case State::kChunks:
        if (applied_ == header_.vsplits || positions_.size() >= max_vertices_) {
          state_ = State::kDone;
          break;
        }
        step = ParseChunk();
        break;
      default:
        break;
    }
    if (!step.ok()) return Fail(step.status());
    if (state_ == State::kChunks && (applied_ == header_.vsplits || positions_.size() >= max_vertices_)) {
      state_ = State::kDone;
    }
    if (state_ == State::kDone) {
      if (applied_ == header_.vsplits && consumed_ < buffer_.size()) {
        return Fail(Corrupt(absl::StrCat(buffer_.size() - consumed_,
                                         " bytes after the end of the stream")));
      }
      buffer_.clear();
      consumed_ = 0;
      return absl::OkStatus();
    }
    if (!*step) break;
  }
  // Drop what was consumed once it is a good part of the buffer.
  if (consumed_ > (1u << 16) && consumed_ * 2 > buffer_.size()) {
    buffer_.erase(0, consumed_);
    consumed_ = 0;
  }
  return absl::OkStatus();
}

absl::Status ProgressiveDecoder::Finish() const {
  switch (state_) {
    case State::kDone:
      return absl::OkStatus();
    case State::kError:
      return error_;
    case State::kHeader:
      return absl::InvalidArgumentError("truncated progressive mesh: the header is incomplete");
    case State::kBase:
      return absl::InvalidArgumentError("truncated progressive mesh: the base mesh is incomplete");
    case State::kChunks:
      return absl::InvalidArgumentError(absl::StrCat(
          "truncated progressive mesh: ", applied_, " of ", header_.vsplits,
          " vertex splits arrived (cut in chunk ", chunk_index_, ")"));
  }
  return absl::InternalError("unknown decoder state");
}

mesh::TriangleMesh ProgressiveDecoder::Mesh() const {
  mesh::TriangleMesh m;
  if (state_ <= State::kBase || state_ == State::kError) {
    if (state_ != State::kError || positions_.empty()) return m;
  }
  m.vertices = positions_;
  m.faces = faces_;
  return m;
}

absl::StatusOr<mesh::TriangleMesh> DecodeProgressive(std::string_view bytes, size_t max_vertices) {
  ProgressiveDecoder decoder(max_vertices);
  if (absl::Status s = decoder.Feed(bytes); !s.ok()) return s;
  if (absl::Status s = decoder.Finish(); !s.ok()) return s;
  return decoder.Mesh();
}

absl::StatusOr<std::vector<std::string_view>> SplitProgressive(std::string_view bytes) {
  // Decode once to validate, then cut at the unit boundaries (header+base, chunks).
  std::vector<std::string_view> units;
  std::string_view in = bytes;
  if (in.size() < 6 || std::memcmp(in.data(), kMagic, 4) != 0) {
    return Corrupt("not a Lightbone progressive mesh (bad magic)");
  }
  ProgressiveDecoder check;
  if (absl::Status s = check.Feed(bytes); !s.ok()) return s;
  if (absl::Status s = check.Finish(); !s.ok()) return s;
  std::string_view rest = in.substr(6);
  uint64_t nv = 0, nf = 0, ns = 0, bb = 0;
  GetVarint(&rest, &nv);
  GetVarint(&rest, &nf);
  GetVarint(&rest, &ns);
  GetVarint(&rest, &bb);
  rest.remove_prefix(4 + bb + 4);
  units.push_back(bytes.substr(0, bytes.size() - rest.size()));
  while (!rest.empty()) {
    std::string_view p = rest;
    uint64_t count = 0, len = 0;
    GetVarint(&p, &count);
    GetVarint(&p, &len);
    const size_t unit = rest.size() - p.size() + len + 4;
    units.push_back(rest.substr(0, unit));
    rest.remove_prefix(unit);
  }
  return units;
}

bool SameMeshUpToOrder(const mesh::TriangleMesh& a, const mesh::TriangleMesh& b) {
  using Key = std::array<uint32_t, 3>;
  auto key = [](const mesh::Vec3& p) {
    Key k;
    std::memcpy(k.data(), p.data(), 12);
    return k;
  };
  auto canonical = [&](const mesh::TriangleMesh& m, std::vector<Key>* verts,
                       std::vector<std::array<Key, 3>>* faces) {
    std::vector<uint8_t> used(m.vertices.size(), 0);
    for (const mesh::Face& f : m.faces) {
      std::array<Key, 3> t = {key(m.vertices[f[0]]), key(m.vertices[f[1]]), key(m.vertices[f[2]])};
      // Rotate the smallest first (keeps the orientation).
      const int r = (t[1] < t[0] && t[1] < t[2]) ? 1 : ((t[2] < t[0] && t[2] < t[1]) ? 2 : 0);
      faces->push_back({t[r], t[(r + 1) % 3], t[(r + 2) % 3]});
      for (uint32_t v : f) used[v] = 1;
    }
    for (size_t v = 0; v < m.vertices.size(); ++v) {
      if (used[v]) verts->push_back(key(m.vertices[v]));
    }
    std::sort(verts->begin(), verts->end());
    std::sort(faces->begin(), faces->end());
  };
  std::vector<Key> va, vb;
  std::vector<std::array<Key, 3>> fa, fb;
  canonical(a, &va, &fa);
  canonical(b, &vb, &fb);
  return va == vb && fa == fb;
}

}  // namespace lightbone::meshopt
