// File: scan_io.cc
//
// Loading scans: 16-bit depth PNGs (OpenCV), PLY point clouds (a strict reader of its own:
// common/mesh's PLY reader wants faces), scans.json directories (nlohmann::json).
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "absl/strings/str_cat.h"
#include "common/reconstruct/kdtree.h"
#include "common/reconstruct/reconstruct.h"
#include "common/reconstruct/registration.h"
#include "common/service/status_macros.h"

namespace lightbone::reconstruct {
namespace {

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

// Size in bytes of a PLY scalar type, 0 if unknown.
int TypeSize(std::string_view t) {
  if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
  if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
  if (t == "int" || t == "uint" || t == "int32" || t == "uint32" || t == "float" ||
      t == "float32")
    return 4;
  if (t == "double" || t == "float64") return 8;
  return 0;
}

struct PlyProperty {
  std::string name, type, count_type;  // count_type non-empty for lists
};
struct PlyElement {
  std::string name;
  uint64_t count = 0;
  std::vector<PlyProperty> props;
};

class Body {
 public:
  Body(std::string_view b, int format) : b_(b), format_(format) {}
  bool Read(const std::string& type, double* v) {
    if (format_ == 0) {
      while (pos_ < b_.size() && std::isspace(static_cast<unsigned char>(b_[pos_]))) ++pos_;
      if (pos_ >= b_.size()) return false;
      const char* first = b_.data() + pos_;
      const char* last = b_.data() + b_.size();
      if (*first == '+') ++first;
      auto [ptr, ec] = std::from_chars(first, last, *v);
      if (ec != std::errc()) {
        // "nan"/"inf" are read as non-finite (the point is dropped later).
        size_t e = pos_;
        while (e < b_.size() && !std::isspace(static_cast<unsigned char>(b_[e]))) ++e;
        std::string w(b_.substr(pos_, e - pos_));
        for (char& c : w) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
        if (w == "nan" || w == "-nan" || w == "inf" || w == "-inf") {
          *v = w[0] == '-' && w[1] == 'i' ? -INFINITY : (w.find("inf") != w.npos ? INFINITY : NAN);
          pos_ = e;
          return true;
        }
        return false;
      }
      pos_ = static_cast<size_t>(ptr - b_.data());
      return true;
    }
    const int n = TypeSize(type);
    if (b_.size() - pos_ < static_cast<size_t>(n)) return false;
    unsigned char raw[8];
    std::memcpy(raw, b_.data() + pos_, n);
    pos_ += n;
    if (format_ == 2) std::reverse(raw, raw + n);  // big endian on a little-endian host
    auto get = [&](auto x) {
      std::memcpy(&x, raw, sizeof(x));
      return static_cast<double>(x);
    };
    if (type == "char" || type == "int8") *v = get(int8_t());
    else if (type == "uchar" || type == "uint8") *v = get(uint8_t());
    else if (type == "short" || type == "int16") *v = get(int16_t());
    else if (type == "ushort" || type == "uint16") *v = get(uint16_t());
    else if (type == "int" || type == "int32") *v = get(int32_t());
    else if (type == "uint" || type == "uint32") *v = get(uint32_t());
    else if (type == "float" || type == "float32") *v = get(float());
    else *v = get(double());
    return true;
  }

 private:
  std::string_view b_;
  int format_;  // 0 ascii, 1 little, 2 big
  size_t pos_ = 0;
};

absl::Status PlyError(const std::string& name, const std::string& why) {
  return absl::InvalidArgumentError(absl::StrCat("point cloud '", name, "': ", why));
}

absl::StatusOr<std::string> ReadWholeFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(absl::StrCat("cannot read ", path));
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

void FillMissingNormals(Scan* scan) {
  bool need = scan->normals.size() != scan->points.size();
  if (!need) {
    for (const auto& n : scan->normals) {
      if (!n.allFinite() || n.squaredNorm() < 0.25f) {
        need = true;
        break;
      }
    }
  }
  if (!need) return;
  KdTree tree(scan->points);
  scan->normals = EstimateNormals(scan->points, tree, 16, Eigen::Vector3f::Zero());
}

}  // namespace

absl::StatusOr<Scan> LoadPointCloud(std::string_view bytes, std::string name,
                                    const LoadLimits& limits) {
  // Header.
  size_t pos = 0;
  int format = -1;
  std::vector<PlyElement> elements;
  bool ended = false, first = true;
  while (pos < bytes.size() && pos < (1u << 20)) {
    size_t nl = bytes.find('\n', pos);
    if (nl == std::string_view::npos) break;
    std::string_view line = bytes.substr(pos, nl - pos);
    pos = nl + 1;
    auto w = Words(line);
    if (first) {
      if (w.empty() || w[0] != "ply") return PlyError(name, "not a PLY file (no 'ply' line)");
      first = false;
      continue;
    }
    if (w.empty() || w[0] == "comment" || w[0] == "obj_info") continue;
    if (w[0] == "end_header") {
      ended = true;
      break;
    }
    if (w[0] == "format") {
      if (w.size() < 2) return PlyError(name, "bad format line");
      if (w[1] == "ascii") format = 0;
      else if (w[1] == "binary_little_endian") format = 1;
      else if (w[1] == "binary_big_endian") format = 2;
      else return PlyError(name, "unknown PLY format");
    } else if (w[0] == "element") {
      if (w.size() != 3) return PlyError(name, "bad element line");
      PlyElement e;
      e.name = std::string(w[1]);
      auto [p, ec] = std::from_chars(w[2].data(), w[2].data() + w[2].size(), e.count);
      if (ec != std::errc()) return PlyError(name, "bad element count");
      elements.push_back(e);
    } else if (w[0] == "property") {
      if (elements.empty()) return PlyError(name, "property before any element");
      PlyProperty p;
      if (w.size() == 5 && w[1] == "list") {
        p.count_type = std::string(w[2]);
        p.type = std::string(w[3]);
        p.name = std::string(w[4]);
        if (TypeSize(p.count_type) == 0) return PlyError(name, "unknown list count type");
      } else if (w.size() == 3) {
        p.type = std::string(w[1]);
        p.name = std::string(w[2]);
      } else {
        return PlyError(name, "bad property line");
      }
      if (TypeSize(p.type) == 0) return PlyError(name, "unknown property type");
      elements.back().props.push_back(p);
    } else {
      return PlyError(name, absl::StrCat("unknown header keyword '",
                                         std::string(w[0]).substr(0, 40), "'"));
    }
  }
  if (!ended) return PlyError(name, "PLY header has no end_header line");
  if (format < 0) return PlyError(name, "PLY header has no format line");
  Body body(bytes.substr(pos), format);
  Scan scan;
  scan.name = name;
  bool found = false;
  size_t dropped = 0;
  for (const PlyElement& e : elements) {
    const bool is_vertex = e.name == "vertex";
    int ix[6] = {-1, -1, -1, -1, -1, -1};
    if (is_vertex) {
      found = true;
      if (e.count > limits.max_points) {
        return absl::ResourceExhaustedError(absl::StrCat("point cloud '", name, "': ", e.count,
                                                         " points > limit ", limits.max_points));
      }
      const char* names[6] = {"x", "y", "z", "nx", "ny", "nz"};
      for (size_t p = 0; p < e.props.size(); ++p) {
        for (int k = 0; k < 6; ++k) {
          if (e.props[p].name == names[k] && e.props[p].count_type.empty()) ix[k] = int(p);
        }
      }
      if (ix[0] < 0 || ix[1] < 0 || ix[2] < 0) return PlyError(name, "vertex has no x y z");
      // The body must be at least this long (binary): refuse before allocating.
      if (format != 0) {
        size_t row = 0;
        for (const auto& p : e.props) row += p.count_type.empty() ? TypeSize(p.type) : 1;
        if (row * e.count > bytes.size()) return PlyError(name, "truncated vertex data");
      }
      scan.points.reserve(e.count);
    }
    const bool has_normals = ix[3] >= 0 && ix[4] >= 0 && ix[5] >= 0;
    double vals[6];
    for (uint64_t i = 0; i < e.count; ++i) {
      for (size_t p = 0; p < e.props.size(); ++p) {
        const PlyProperty& prop = e.props[p];
        double v;
        if (!prop.count_type.empty()) {
          if (!body.Read(prop.count_type, &v)) return PlyError(name, "truncated body");
          if (!(v >= 0 && v < 1e6)) return PlyError(name, "bad list length");
          for (int k = 0; k < static_cast<int>(v); ++k) {
            double dummy;
            if (!body.Read(prop.type, &dummy)) return PlyError(name, "truncated body");
          }
          continue;
        }
        if (!body.Read(prop.type, &v)) {
          return PlyError(name, absl::StrCat("truncated or malformed ", e.name, " ", i));
        }
        if (is_vertex) {
          for (int k = 0; k < 6; ++k) {
            if (ix[k] == static_cast<int>(p)) vals[k] = v;
          }
        }
      }
      if (!is_vertex) continue;
      const Eigen::Vector3f pt(static_cast<float>(vals[0]), static_cast<float>(vals[1]), static_cast<float>(vals[2]));
      if (!pt.allFinite() || std::abs(vals[0]) > 1e30 || std::abs(vals[1]) > 1e30 ||
          std::abs(vals[2]) > 1e30) {
        ++dropped;
        continue;
      }
      scan.points.push_back(pt);
      if (has_normals) {
        Eigen::Vector3f n(static_cast<float>(vals[3]), static_cast<float>(vals[4]), static_cast<float>(vals[5]));
        if (n.allFinite() && n.norm() > 0.5f) n.normalize();
        scan.normals.push_back(n);
      }
    }
    if (is_vertex) break;  // elements after the vertices are not needed
  }
  if (!found) return PlyError(name, "no vertex element");
  if (scan.points.empty()) {
    return PlyError(name, absl::StrCat("no finite points (", dropped, " non-finite dropped)"));
  }
  FillMissingNormals(&scan);
  return scan;
}

absl::StatusOr<Scan> LoadDepthScan(std::string_view png_bytes, const Intrinsics& k,
                                   std::string name, const LoadLimits& limits) {
  auto bad = [&](const std::string& why) {
    return absl::InvalidArgumentError(absl::StrCat("depth scan '", name, "': ", why));
  };
  if (!(std::isfinite(k.fx) && std::isfinite(k.fy) && k.fx > 0 && k.fy > 0)) {
    return bad("focal lengths must be finite and positive");
  }
  if (!(std::isfinite(k.cx) && std::isfinite(k.cy))) return bad("principal point not finite");
  if (!(std::isfinite(k.depth_scale) && k.depth_scale > 0)) {
    return bad("depth_scale must be finite and positive");
  }
  if (k.width <= 0 || k.height <= 0 || k.width > limits.max_image_side ||
      k.height > limits.max_image_side) {
    return bad(absl::StrCat("bad image size ", k.width, "x", k.height));
  }
  if (png_bytes.empty()) return bad("empty image");
  cv::Mat img;
  try {
    std::vector<uchar> buf(png_bytes.begin(), png_bytes.end());
    img = cv::imdecode(buf, cv::IMREAD_UNCHANGED);
  } catch (const std::exception& e) {
    return bad("cannot decode the image");
  }
  if (img.empty()) return bad("cannot decode the image (not a PNG?)");
  if (img.type() != CV_16UC1) {
    return bad(absl::StrCat("expected a 16-bit single-channel image, got ", img.channels(),
                            " channel(s) of ", img.elemSize1() * 8, " bits"));
  }
  if (img.cols != k.width || img.rows != k.height) {
    return bad(absl::StrCat("image is ", img.cols, "x", img.rows, " but the intrinsics say ",
                            k.width, "x", k.height));
  }
  Scan scan;
  scan.name = name;
  DepthImage di;
  di.intrinsics = k;
  di.depth.assign(size_t(k.width) * k.height, 0.f);
  for (int v = 0; v < k.height; ++v) {
    const uint16_t* row = img.ptr<uint16_t>(v);
    for (int u = 0; u < k.width; ++u) {
      if (row[u] == 0) continue;
      const double z = row[u] / k.depth_scale;
      di.depth[size_t(v) * k.width + u] = float(z);
      scan.points.emplace_back(float((u - k.cx) * z / k.fx), float((v - k.cy) * z / k.fy),
                               float(z));
    }
  }
  if (scan.points.empty()) return bad("no pixel has a depth return (all zero)");
  scan.depth = std::move(di);
  FillMissingNormals(&scan);
  return scan;
}

absl::StatusOr<std::vector<Scan>> LoadScanDirectory(const std::string& dir,
                                                    const LoadLimits& limits) {
  namespace fs = std::filesystem;
  std::error_code ec;
  if (!fs::is_directory(dir, ec)) return absl::NotFoundError(absl::StrCat("no directory ", dir));
  const fs::path root(dir);
  std::vector<Scan> scans;
  if (!fs::exists(root / "scans.json")) {
    std::vector<fs::path> plys;
    for (const auto& entry : fs::directory_iterator(root, ec)) {
      if (entry.path().extension() == ".ply") plys.push_back(entry.path());
    }
    std::sort(plys.begin(), plys.end());
    if (plys.empty()) {
      return absl::InvalidArgumentError(
          absl::StrCat("directory ", dir, " has neither a scans.json nor *.ply scans"));
    }
    if (plys.size() > limits.max_scans) return absl::ResourceExhaustedError("too many scans");
    for (const auto& p : plys) {
      LB_ASSIGN_OR_RETURN(std::string bytes, ReadWholeFile(p.string()));
      LB_ASSIGN_OR_RETURN(Scan s, LoadPointCloud(bytes, p.stem().string(), limits));
      scans.push_back(std::move(s));
    }
    return scans;
  }
  LB_ASSIGN_OR_RETURN(std::string text, ReadWholeFile((root / "scans.json").string()));
  nlohmann::json j = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (j.is_discarded() || !j.is_object()) {
    return absl::InvalidArgumentError("scans.json is not a JSON object");
  }
  auto num = [&](const nlohmann::json& o, const char* key, double* out) {
    if (!o.contains(key) || !o[key].is_number()) return false;
    *out = o[key].get<double>();
    return true;
  };
  Intrinsics k;
  double w = 0, h = 0;
  const bool have_intrinsics = num(j, "fx", &k.fx) && num(j, "fy", &k.fy) &&
                               num(j, "cx", &k.cx) && num(j, "cy", &k.cy) &&
                               num(j, "width", &w) && num(j, "height", &h);
  k.width = static_cast<int>(w);
  k.height = static_cast<int>(h);
  if (j.contains("depth_png") && j["depth_png"].is_object()) {
    num(j["depth_png"], "depth_scale", &k.depth_scale);
  } else {
    num(j, "depth_scale", &k.depth_scale);
  }
  if (!j.contains("scans") || !j["scans"].is_array() || j["scans"].empty()) {
    return absl::InvalidArgumentError("scans.json has no \"scans\" array");
  }
  if (j["scans"].size() > limits.max_scans) return absl::ResourceExhaustedError("too many scans");
  int index = 0;
  for (const auto& e : j["scans"]) {
    const std::string where = absl::StrCat("scans.json entry ", index++);
    if (!e.is_object()) return absl::InvalidArgumentError(where + " is not an object");
    auto file = [&](const char* key) -> std::string {
      if (!e.contains(key) || !e[key].is_string()) return "";
      const std::string f = e[key].get<std::string>();
      // Files are names inside the directory, never paths out of it.
      if (f.empty() || f.find('/') != f.npos || f.find("..") != f.npos) return "";
      return f;
    };
    const std::string depth = file("depth"), ply = file("ply");
    Scan scan;
    if (!depth.empty() && have_intrinsics && fs::exists(root / depth)) {
      LB_ASSIGN_OR_RETURN(std::string bytes, ReadWholeFile((root / depth).string()));
      LB_ASSIGN_OR_RETURN(scan,
                          LoadDepthScan(bytes, k, fs::path(depth).stem().string(), limits));
    } else if (!ply.empty() && fs::exists(root / ply)) {
      LB_ASSIGN_OR_RETURN(std::string bytes, ReadWholeFile((root / ply).string()));
      LB_ASSIGN_OR_RETURN(scan, LoadPointCloud(bytes, fs::path(ply).stem().string(), limits));
    } else {
      return absl::InvalidArgumentError(
          where + " names no readable depth image (with intrinsics) or PLY file");
    }
    if (e.contains("name") && e["name"].is_string()) scan.name = e["name"].get<std::string>();
    if (e.contains("initial_pose")) {
      const auto& m = e["initial_pose"];
      if (!m.is_array() || m.size() != 4) {
        return absl::InvalidArgumentError(where + ": initial_pose must be 4x4");
      }
      Eigen::Matrix4d t;
      for (int r = 0; r < 4; ++r) {
        if (!m[r].is_array() || m[r].size() != 4) {
          return absl::InvalidArgumentError(where + ": initial_pose must be 4x4");
        }
        for (int c = 0; c < 4; ++c) {
          if (!m[r][c].is_number()) {
            return absl::InvalidArgumentError(where + ": initial_pose must be numeric");
          }
          t(r, c) = m[r][c].get<double>();
        }
      }
      if (!t.allFinite()) return absl::InvalidArgumentError(where + ": initial_pose not finite");
      scan.initial_pose = t;
    }
    scans.push_back(std::move(scan));
  }
  return scans;
}

}  // namespace lightbone::reconstruct
