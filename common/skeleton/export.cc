// File: export.cc
#include "common/skeleton/export.h"

#include <algorithm>
#include <cmath>
#include <deque>
#include <numeric>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace lightbone::skeleton {
namespace {

bool Finite(const Eigen::Vector3d& p) { return p.allFinite(); }

std::string Num(double v) { return absl::StrFormat("%.9g", v); }

}  // namespace

absl::Status ValidateSkeleton(const Skeleton& s) {
  const int n = static_cast<int>(s.nodes.size());
  for (int i = 0; i < n; ++i) {
    if (!Finite(s.nodes[i].position) || !std::isfinite(s.nodes[i].radius)) {
      return absl::InvalidArgumentError(absl::StrCat("skeleton node ", i, " is not finite"));
    }
  }
  for (size_t i = 0; i < s.edges.size(); ++i) {
    const SkeletonEdge& e = s.edges[i];
    if (e.a < 0 || e.a >= n || e.b < 0 || e.b >= n) {
      return absl::InvalidArgumentError(
          absl::StrCat("skeleton edge ", i, " (", e.a, ", ", e.b, ") out of range for ", n,
                       " nodes"));
    }
    if (e.polyline.size() < 2) {
      return absl::InvalidArgumentError(
          absl::StrCat("skeleton edge ", i, " has ", e.polyline.size(), " polyline points (< 2)"));
    }
    for (const Eigen::Vector3d& p : e.polyline) {
      if (!Finite(p)) {
        return absl::InvalidArgumentError(absl::StrCat("skeleton edge ", i, " is not finite"));
      }
    }
  }
  return absl::OkStatus();
}

std::string SkeletonToJson(const Skeleton& s) {
  nlohmann::json j;
  j["method"] = s.method;
  nlohmann::json nodes = nlohmann::json::array();
  for (size_t i = 0; i < s.nodes.size(); ++i) {
    const SkeletonNode& n = s.nodes[i];
    nodes.push_back({{"id", i},
                     {"type", NodeTypeName(n.type)},
                     {"position", {n.position.x(), n.position.y(), n.position.z()}},
                     {"radius", n.radius}});
  }
  nlohmann::json edges = nlohmann::json::array();
  for (const SkeletonEdge& e : s.edges) {
    nlohmann::json poly = nlohmann::json::array();
    for (const Eigen::Vector3d& p : e.polyline) poly.push_back({p.x(), p.y(), p.z()});
    edges.push_back({{"a", e.a}, {"b", e.b}, {"polyline", poly}});
  }
  j["nodes"] = std::move(nodes);
  j["edges"] = std::move(edges);
  return j.dump(1);
}

std::string SkeletonToObj(const Skeleton& s) {
  std::string out = absl::StrCat("# Lightbone skeleton (", s.method, "): ", s.nodes.size(),
                                 " nodes, ", s.edges.size(), " edges\n# node types:");
  for (size_t i = 0; i < s.nodes.size(); ++i) {
    absl::StrAppend(&out, " ", i + 1, "=", NodeTypeName(s.nodes[i].type));
  }
  absl::StrAppend(&out, "\n");
  for (const SkeletonNode& n : s.nodes) {
    absl::StrAppend(&out, "v ", Num(n.position.x()), " ", Num(n.position.y()), " ",
                    Num(n.position.z()), "\n");
  }
  size_t next = s.nodes.size() + 1;
  std::vector<std::string> lines;
  for (const SkeletonEdge& e : s.edges) {
    std::string line = absl::StrCat("l ", e.a + 1);
    for (size_t k = 1; k + 1 < e.polyline.size(); ++k) {
      const Eigen::Vector3d& p = e.polyline[k];
      absl::StrAppend(&out, "v ", Num(p.x()), " ", Num(p.y()), " ", Num(p.z()), "\n");
      absl::StrAppend(&line, " ", next++);
    }
    absl::StrAppend(&line, " ", e.b + 1, "\n");
    lines.push_back(std::move(line));
  }
  for (const std::string& l : lines) out += l;
  return out;
}

std::string SkeletonToMayaAscii(const Skeleton& s) {
  std::string out =
      "//Maya ASCII 2008 scene\n//Name: lightbone_skeleton.ma\n"
      "//Codeset: UTF-8\nrequires maya \"2008\";\ncurrentUnit -l centimeter -a degree -t film;\n";
  absl::StrAppend(&out, "// Lightbone skeleton (", s.method, "): ", s.nodes.size(), " nodes, ",
                  s.edges.size(), " edges\n");
  const int n = static_cast<int>(s.nodes.size());
  std::vector<std::vector<std::pair<int, int>>> adj(n);  // (neighbour, edge)
  for (size_t i = 0; i < s.edges.size(); ++i) {
    const SkeletonEdge& e = s.edges[i];
    if (e.a < 0 || e.b < 0 || e.a >= n || e.b >= n) continue;
    adj[e.a].push_back({e.b, static_cast<int>(i)});
    if (e.b != e.a) adj[e.b].push_back({e.a, static_cast<int>(i)});
  }
  auto name = [&](int i) { return absl::StrCat(NodeTypeName(s.nodes[i].type), "_", i); };
  auto joint = [&](const std::string& jn, const std::string& parent, const Eigen::Vector3d& t,
                   double radius) {
    absl::StrAppend(&out, "createNode joint -n \"", jn, "\"");
    if (!parent.empty()) absl::StrAppend(&out, " -p \"", parent, "\"");
    absl::StrAppend(&out, ";\n\tsetAttr \".t\" -type \"double3\" ", Num(t.x()), " ", Num(t.y()),
                    " ", Num(t.z()), " ;\n\tsetAttr \".radi\" ", Num(std::max(radius, 1e-6)),
                    ";\n");
  };
  std::vector<char> seen(n, 0);
  std::vector<char> edge_used(s.edges.size(), 0);
  // Roots: highest degree first.
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return adj[a].size() > adj[b].size(); });
  std::vector<std::string> cycle_lines;
  for (int root : order) {
    if (seen[root]) continue;
    seen[root] = 1;
    joint(name(root), "", s.nodes[root].position, s.nodes[root].radius);
    std::deque<int> queue{root};
    while (!queue.empty()) {
      const int u = queue.front();
      queue.pop_front();
      for (const auto& [v, ei] : adj[u]) {
        if (edge_used[ei]) continue;
        edge_used[ei] = 1;
        if (seen[v]) {
          cycle_lines.push_back(absl::StrCat("// cycle edge ", s.edges[ei].a, " ", s.edges[ei].b, "\n"));
          continue;
        }
        seen[v] = 1;
        // Interior polyline points from u to v, at most 6.
        std::vector<Eigen::Vector3d> poly = s.edges[ei].polyline;
        if (s.edges[ei].a != u) std::reverse(poly.begin(), poly.end());
        std::string parent = name(u);
        Eigen::Vector3d parent_pos = s.nodes[u].position;
        const int interior = static_cast<int>(poly.size()) - 2;
        const int keep = std::min(interior, 6);
        for (int k = 1; k <= keep; ++k) {
          const int idx = 1 + static_cast<int>(std::lround((k - 0.5) * interior / keep - 0.5));
          const Eigen::Vector3d p = poly[std::clamp(idx, 1, interior)];
          const std::string jn = absl::StrCat("seg_", ei, "_", k);
          const double r = s.nodes[u].radius + (s.nodes[v].radius - s.nodes[u].radius) * k / (keep + 1.0);
          joint(jn, parent, p - parent_pos, r);
          parent = jn;
          parent_pos = p;
        }
        joint(name(v), parent, s.nodes[v].position - parent_pos, s.nodes[v].radius);
        queue.push_back(v);
      }
    }
  }
  for (const std::string& l : cycle_lines) out += l;
  return out;
}

absl::StatusOr<std::string> RenderSkeletonPng(const mesh::TriangleMesh& m, const Skeleton& s,
                                              int size) {
  if (size < 64 || size > 2048) {
    return absl::InvalidArgumentError(absl::StrCat("image size ", size, " not in [64, 2048]"));
  }
  absl::Status valid = mesh::Validate(m);
  if (!valid.ok()) return valid;
  absl::Status sv = ValidateSkeleton(s);
  if (!sv.ok()) return sv;

  // Principal axes of the vertices.
  const size_t nv = m.vertices.size();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const mesh::Vec3& v : m.vertices) mean += Eigen::Vector3d(v[0], v[1], v[2]);
  mean /= static_cast<double>(nv);
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
  for (const mesh::Vec3& v : m.vertices) {
    const Eigen::Vector3d d = Eigen::Vector3d(v[0], v[1], v[2]) - mean;
    cov += d * d.transpose();
  }
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(cov);
  // Columns by increasing eigenvalue: e3 (least), e2, e1 (most extended).
  Eigen::Vector3d e1 = eig.eigenvectors().col(2), e2 = eig.eigenvectors().col(1),
                  e3 = eig.eigenvectors().col(0);
  // Prefer image "up" along world +Y (then +Z) when the axis has a component there.
  auto orient = [](Eigen::Vector3d v) {
    if (v.y() < -1e-3 || (std::abs(v.y()) <= 1e-3 && v.z() < 0)) v = -v;
    return v;
  };
  e1 = orient(e1);
  e2 = orient(e2);
  e3 = e1.cross(e2);
  struct View {
    Eigen::Vector3d right, up, toward;  // toward: from the object to the camera
  };
  const View views[2] = {{e1, e2, e3}, {e1, e3, -e2}};

  cv::Mat canvas(size, 2 * size, CV_8UC3, cv::Scalar(255, 255, 255));
  double extent = 0;
  for (const mesh::Vec3& v : m.vertices) {
    const Eigen::Vector3d d = Eigen::Vector3d(v[0], v[1], v[2]) - mean;
    extent = std::max({extent, std::abs(d.dot(e1)), std::abs(d.dot(e2)), std::abs(d.dot(e3))});
  }
  if (!(extent > 0)) return absl::InvalidArgumentError("mesh has no extent");
  const double scale = 0.45 * size / extent;
  constexpr int kShift = 4;  // sub-pixel bits for OpenCV drawing
  for (int vi = 0; vi < 2; ++vi) {
    const View& view = views[vi];
    cv::Mat tile = canvas(cv::Rect(vi * size, 0, size, size));
    auto project = [&](const Eigen::Vector3d& p) {
      const Eigen::Vector3d d = p - mean;
      return cv::Point(static_cast<int>(std::lround((size / 2.0 + d.dot(view.right) * scale) * (1 << kShift))),
                       static_cast<int>(std::lround((size / 2.0 - d.dot(view.up) * scale) * (1 << kShift))));
    };
    // Mesh: flat-shaded triangles back to front, then blended over white.
    cv::Mat shaded(size, size, CV_8UC3, cv::Scalar(255, 255, 255));
    cv::Mat covered(size, size, CV_8U, cv::Scalar(0));
    std::vector<std::pair<double, size_t>> depth(m.faces.size());
    for (size_t f = 0; f < m.faces.size(); ++f) {
      Eigen::Vector3d c = Eigen::Vector3d::Zero();
      for (uint32_t k : m.faces[f]) c += Eigen::Vector3d(m.vertices[k][0], m.vertices[k][1], m.vertices[k][2]);
      depth[f] = {(c / 3 - mean).dot(view.toward), f};
    }
    std::sort(depth.begin(), depth.end());
    const Eigen::Vector3d light = (view.toward + 0.5 * view.up + 0.3 * view.right).normalized();
    for (const auto& [z, f] : depth) {
      Eigen::Vector3d p[3];
      cv::Point q[3];
      for (int k = 0; k < 3; ++k) {
        const mesh::Vec3& v = m.vertices[m.faces[f][k]];
        p[k] = Eigen::Vector3d(v[0], v[1], v[2]);
        q[k] = project(p[k]);
      }
      Eigen::Vector3d nrm = (p[1] - p[0]).cross(p[2] - p[0]);
      const double len = nrm.norm();
      if (!(len > 0)) continue;
      nrm /= len;
      const double lambert = std::abs(nrm.dot(light));
      const int g = static_cast<int>(90 + 150 * lambert);
      cv::fillConvexPoly(shaded, q, 3, cv::Scalar(g, g * 0.95, g * 0.85), cv::LINE_8, kShift);
      cv::fillConvexPoly(covered, q, 3, cv::Scalar(255), cv::LINE_8, kShift);
    }
    cv::Mat blended;
    cv::addWeighted(shaded, 0.35, tile, 0.65, 0, blended);
    blended.copyTo(tile, covered);
    // Skeleton: polylines, then nodes.
    const int thick = std::max(1, size / 256);
    for (const SkeletonEdge& e : s.edges) {
      std::vector<cv::Point> pts;
      for (const Eigen::Vector3d& p : e.polyline) pts.push_back(project(p));
      cv::polylines(tile, pts, false, cv::Scalar(30, 30, 220), thick + 1, cv::LINE_AA, kShift);
    }
    for (const SkeletonNode& n : s.nodes) {
      const cv::Point c = project(n.position);
      switch (n.type) {
        case NodeType::kEnd:
          cv::circle(tile, c, (3 * thick + 2) << kShift, cv::Scalar(200, 80, 20), cv::FILLED, cv::LINE_AA, kShift);
          break;
        case NodeType::kJoint:
          cv::circle(tile, c, (3 * thick + 2) << kShift, cv::Scalar(40, 170, 40), cv::FILLED, cv::LINE_AA, kShift);
          break;
        case NodeType::kConnection:
          cv::circle(tile, c, (thick + 1) << kShift, cv::Scalar(0, 140, 255), cv::FILLED, cv::LINE_AA, kShift);
          break;
      }
    }
  }
  int ends = 0, joints = 0;
  for (const SkeletonNode& n : s.nodes) {
    ends += n.type == NodeType::kEnd;
    joints += n.type == NodeType::kJoint;
  }
  const std::string caption = absl::StrCat(s.method.empty() ? "skeleton" : s.method, ": ",
                                           s.nodes.size(), " nodes, ", ends, " ends (blue), ",
                                           joints, " joints (green), ", s.edges.size(), " edges");
  cv::putText(canvas, caption, cv::Point(8, size - 10), cv::FONT_HERSHEY_SIMPLEX,
              std::max(0.35, size / 1400.0), cv::Scalar(40, 40, 40), 1, cv::LINE_AA);
  std::vector<uchar> png;
  if (!cv::imencode(".png", canvas, png)) return absl::InternalError("PNG encoding failed");
  return std::string(png.begin(), png.end());
}

}  // namespace lightbone::skeleton
