// File: ply_reader.cc
#include "common/mesh/ply_reader.h"

#include <cctype>
#include <charconv>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"

namespace lightbone::mesh {
namespace {

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

bool ParseType(std::string_view name, Type* type) {
  static const struct {
    const char* name;
    Type type;
  } kTypes[] = {{"char", Type::kInt8},      {"int8", Type::kInt8},
                {"uchar", Type::kUint8},    {"uint8", Type::kUint8},
                {"short", Type::kInt16},    {"int16", Type::kInt16},
                {"ushort", Type::kUint16},  {"uint16", Type::kUint16},
                {"int", Type::kInt32},      {"int32", Type::kInt32},
                {"uint", Type::kUint32},    {"uint32", Type::kUint32},
                {"float", Type::kFloat32},  {"float32", Type::kFloat32},
                {"double", Type::kFloat64}, {"float64", Type::kFloat64}};
  for (const auto& t : kTypes) {
    if (name == t.name) {
      *type = t.type;
      return true;
    }
  }
  return false;
}

size_t TypeSize(Type t) {
  switch (t) {
    case Type::kInt8:
    case Type::kUint8:
      return 1;
    case Type::kInt16:
    case Type::kUint16:
      return 2;
    case Type::kInt32:
    case Type::kUint32:
    case Type::kFloat32:
      return 4;
    case Type::kFloat64:
      return 8;
  }
  return 1;
}

bool IsInteger(Type t) { return t != Type::kFloat32 && t != Type::kFloat64; }

struct Property {
  std::string name;
  Type type = Type::kFloat32;
  bool is_list = false;
  Type count_type = Type::kUint8;
};

struct Element {
  std::string name;
  uint64_t count = 0;
  std::vector<Property> properties;
};

enum class Format { kAscii, kLittle, kBig };

std::vector<std::string_view> Words(std::string_view line) {
  std::vector<std::string_view> words;
  size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    const size_t start = i;
    while (i < line.size() && !std::isspace(static_cast<unsigned char>(line[i]))) ++i;
    if (i > start) words.push_back(line.substr(start, i - start));
  }
  return words;
}

// Reads values from the body, bounds-checked; `error` is set on the first problem.
class BodyReader {
 public:
  BodyReader(std::string_view body, Format format) : body_(body), format_(format) {}

  // Reads one value of type `t` as double (exact for every PLY integer type).
  bool Read(Type t, double* value) {
    if (format_ == Format::kAscii) return ReadAscii(t, value);
    const size_t n = TypeSize(t);
    if (body_.size() - pos_ < n) return false;
    unsigned char raw[8];
    std::memcpy(raw, body_.data() + pos_, n);
    pos_ += n;
    const bool little_host = [] {
      const uint16_t one = 1;
      unsigned char b;
      std::memcpy(&b, &one, 1);
      return b == 1;
    }();
    if ((format_ == Format::kLittle) != little_host) {
      for (size_t i = 0; i < n / 2; ++i) std::swap(raw[i], raw[n - 1 - i]);
    }
    switch (t) {
      case Type::kInt8: { int8_t v; std::memcpy(&v, raw, 1); *value = v; break; }
      case Type::kUint8: { uint8_t v; std::memcpy(&v, raw, 1); *value = v; break; }
      case Type::kInt16: { int16_t v; std::memcpy(&v, raw, 2); *value = v; break; }
      case Type::kUint16: { uint16_t v; std::memcpy(&v, raw, 2); *value = v; break; }
      case Type::kInt32: { int32_t v; std::memcpy(&v, raw, 4); *value = v; break; }
      case Type::kUint32: { uint32_t v; std::memcpy(&v, raw, 4); *value = v; break; }
      case Type::kFloat32: { float v; std::memcpy(&v, raw, 4); *value = v; break; }
      case Type::kFloat64: { double v; std::memcpy(&v, raw, 8); *value = v; break; }
    }
    return true;
  }

  // Skips `count` values of type `t`.
  bool Skip(Type t, uint64_t count) {
    if (format_ != Format::kAscii) {
      const uint64_t n = TypeSize(t) * count;
      if (count > body_.size() || body_.size() - pos_ < n) return false;
      pos_ += n;
      return true;
    }
    double v;
    for (uint64_t i = 0; i < count; ++i) {
      if (!ReadAscii(t, &v)) return false;
    }
    return true;
  }

  size_t remaining() const { return body_.size() - pos_; }

 private:
  bool ReadAscii(Type t, double* value) {
    while (pos_ < body_.size() && std::isspace(static_cast<unsigned char>(body_[pos_]))) {
      ++pos_;
    }
    if (pos_ >= body_.size()) return false;
    const char* first = body_.data() + pos_;
    const char* last = body_.data() + body_.size();
    if (*first == '+') ++first;
    double v = 0;
    auto [ptr, ec] = std::from_chars(first, last, v);
    if (ec != std::errc() || (ptr != last && !std::isspace(static_cast<unsigned char>(*ptr)))) {
      return false;
    }
    if (IsInteger(t) && v != static_cast<double>(static_cast<int64_t>(v))) return false;
    pos_ = static_cast<size_t>(ptr - body_.data());
    *value = v;
    return true;
  }

  std::string_view body_;
  Format format_;
  size_t pos_ = 0;
};

}  // namespace

absl::StatusOr<TriangleMesh> ParsePly(std::string_view bytes, const LoadOptions& options) {
  // Header.
  size_t pos = 0;
  auto next_line = [&](std::string_view* line) {
    if (pos >= bytes.size()) return false;
    size_t end = bytes.find('\n', pos);
    if (end == std::string_view::npos) end = bytes.size();
    *line = bytes.substr(pos, end - pos);
    if (!line->empty() && line->back() == '\r') line->remove_suffix(1);
    pos = end + 1;
    return true;
  };
  std::string_view line;
  if (!next_line(&line) || Words(line) != std::vector<std::string_view>{"ply"}) {
    return absl::InvalidArgumentError("PLY input does not start with a 'ply' line");
  }
  Format format = Format::kAscii;
  bool have_format = false;
  std::vector<Element> elements;
  bool ended = false;
  size_t line_number = 1;
  while (!ended && next_line(&line)) {
    ++line_number;
    if (pos > (1u << 20)) break;  // no real header is this long
    const std::vector<std::string_view> w = Words(line);
    auto bad = [&](const std::string& why) {
      return absl::InvalidArgumentError(
          absl::StrCat("PLY header line ", line_number, ": ", why));
    };
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      ended = true;
    } else if (w[0] == "format") {
      if (w.size() != 3) return bad("format needs a type and a version");
      if (w[1] == "ascii") {
        format = Format::kAscii;
      } else if (w[1] == "binary_little_endian") {
        format = Format::kLittle;
      } else if (w[1] == "binary_big_endian") {
        format = Format::kBig;
      } else {
        return bad(absl::StrCat("unknown format '", std::string(w[1]).substr(0, 40), "'"));
      }
      have_format = true;
    } else if (w[0] == "element") {
      Element e;
      if (w.size() != 3) return bad("element needs a name and a count");
      e.name = std::string(w[1]);
      auto [p, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (ec != std::errc() || p != w[2].data() + w[2].size()) {
        return bad(absl::StrCat("element '", e.name.substr(0, 40), "' has a bad count"));
      }
      elements.push_back(std::move(e));
    } else if (w[0] == "property") {
      if (elements.empty()) return bad("property before any element");
      Property p;
      if (w.size() == 5 && w[1] == "list") {
        p.is_list = true;
        if (!ParseType(w[2], &p.count_type) || !ParseType(w[3], &p.type)) {
          return bad("unknown list property type");
        }
        if (!IsInteger(p.count_type)) return bad("list count type must be an integer");
        p.name = std::string(w[4]);
      } else if (w.size() == 3) {
        if (!ParseType(w[1], &p.type)) {
          return bad(absl::StrCat("unknown property type '", std::string(w[1]).substr(0, 40),
                                  "'"));
        }
        p.name = std::string(w[2]);
      } else {
        return bad("property needs a type and a name");
      }
      elements.back().properties.push_back(std::move(p));
    } else {
      return bad(absl::StrCat("unknown keyword '", std::string(w[0]).substr(0, 40), "'"));
    }
  }
  if (!ended) return absl::InvalidArgumentError("PLY header has no end_header line");
  if (!have_format) return absl::InvalidArgumentError("PLY header has no format line");

  // Which element and properties hold what we need.
  int vertex_element = -1, face_element = -1;
  int xyz[3] = {-1, -1, -1};
  int index_list = -1;
  for (size_t e = 0; e < elements.size(); ++e) {
    const Element& el = elements[e];
    if (el.name == "vertex" && vertex_element < 0) {
      vertex_element = int(e);
      for (size_t p = 0; p < el.properties.size(); ++p) {
        for (int k = 0; k < 3; ++k) {
          if (el.properties[p].name == std::string(1, char('x' + k)) &&
              !el.properties[p].is_list) {
            xyz[k] = int(p);
          }
        }
      }
    }
    if (el.name == "face" && face_element < 0) {
      face_element = int(e);
      for (size_t p = 0; p < el.properties.size(); ++p) {
        const Property& pr = el.properties[p];
        if (pr.is_list && (pr.name == "vertex_indices" || pr.name == "vertex_index") &&
            IsInteger(pr.type)) {
          index_list = int(p);
        }
      }
    }
  }
  if (vertex_element < 0 || xyz[0] < 0 || xyz[1] < 0 || xyz[2] < 0) {
    return absl::InvalidArgumentError("PLY has no vertex element with x, y and z");
  }
  const uint64_t nv = elements[vertex_element].count;
  const uint64_t nf = face_element < 0 ? 0 : elements[face_element].count;
  if (face_element < 0 || nf == 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("PLY has ", nv, " vertices and no faces (a point cloud?)"));
  }
  if (index_list < 0) {
    return absl::InvalidArgumentError("PLY face element has no vertex_indices list");
  }
  if (nv > options.limits.max_vertices) {
    return absl::ResourceExhaustedError(absl::StrCat("PLY declares ", nv,
                                                     " vertices, limit is ",
                                                     options.limits.max_vertices));
  }
  if (nf > options.limits.max_faces) {
    return absl::ResourceExhaustedError(absl::StrCat("PLY declares ", nf,
                                                     " faces, limit is ",
                                                     options.limits.max_faces));
  }
  const std::string_view body = pos <= bytes.size() ? bytes.substr(pos) : std::string_view();
  // Every vertex and face takes at least one byte (in ASCII, at least two).
  if (nv + nf > body.size()) {
    return absl::InvalidArgumentError(absl::StrCat("PLY declares ", nv, " vertices and ", nf,
                                                   " faces but its body has only ",
                                                   body.size(), " bytes (truncated?)"));
  }

  TriangleMesh mesh;
  mesh.vertices.resize(nv);
  mesh.faces.reserve(nf);
  BodyReader reader(body, format);
  for (size_t e = 0; e < elements.size(); ++e) {
    const Element& el = elements[e];
    const bool is_vertex = int(e) == vertex_element;
    const bool is_face = int(e) == face_element;
    if (!is_vertex && !is_face && el.count > body.size()) {
      return absl::InvalidArgumentError(absl::StrCat("PLY element '", el.name.substr(0, 40),
                                                     "' declares ", el.count,
                                                     " entries, more than the input holds"));
    }
    for (uint64_t i = 0; i < el.count; ++i) {
      auto truncated = [&] {
        return absl::InvalidArgumentError(absl::StrCat(
            "PLY ", el.name.substr(0, 40), " ", i, " of ", el.count,
            " is truncated or malformed"));
      };
      for (size_t p = 0; p < el.properties.size(); ++p) {
        const Property& pr = el.properties[p];
        if (!pr.is_list) {
          double v = 0;
          if (!reader.Read(pr.type, &v)) return truncated();
          if (is_vertex) {
            for (int k = 0; k < 3; ++k) {
              if (int(p) == xyz[k]) mesh.vertices[i][k] = static_cast<float>(v);
            }
          }
          continue;
        }
        double count_value = 0;
        if (!reader.Read(pr.count_type, &count_value) || count_value < 0) return truncated();
        const uint64_t n = static_cast<uint64_t>(count_value);
        if (!(is_face && int(p) == index_list)) {
          if (!reader.Skip(pr.type, n)) return truncated();
          continue;
        }
        uint32_t first = 0, prev = 0;
        for (uint64_t k = 0; k < n; ++k) {
          double iv = 0;
          if (!reader.Read(pr.type, &iv)) return truncated();
          if (iv < 0 || iv >= double(nv)) {
            return absl::InvalidArgumentError(absl::StrCat(
                "PLY face ", i, " index ", static_cast<int64_t>(iv), " >= ", nv,
                " vertices or negative"));
          }
          const uint32_t idx = static_cast<uint32_t>(iv);
          if (k == 0) first = idx;
          if (k >= 2) {
            if (mesh.faces.size() >= options.limits.max_faces) {
              return absl::ResourceExhaustedError(absl::StrCat(
                  "PLY polygons give more than ", options.limits.max_faces, " triangles"));
            }
            mesh.faces.push_back({first, prev, idx});
          }
          prev = idx;
        }
      }
    }
  }
  if (absl::Status s = Validate(mesh, options.limits); !s.ok()) return s;
  return mesh;
}

}  // namespace lightbone::mesh
