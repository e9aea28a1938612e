// File: prongs.cc
#include "common/meshopt/prongs.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <queue>
#include <string>
#include <utility>

#include "absl/strings/str_cat.h"

namespace lightbone::meshopt {
namespace {

// Vertex adjacency in CSR form with edge lengths.
struct EdgeGraph {
  std::vector<uint32_t> offsets;  // size V + 1
  std::vector<uint32_t> targets;
  std::vector<double> lengths;
};

EdgeGraph BuildEdgeGraph(const mesh::TriangleMesh& mesh) {
  const size_t n = mesh.vertices.size();
  std::vector<std::pair<uint32_t, uint32_t>> pairs;
  pairs.reserve(mesh.faces.size() * 6);
  for (const mesh::Face& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = f[k], b = f[(k + 1) % 3];
      if (a == b) continue;
      pairs.emplace_back(a, b);
      pairs.emplace_back(b, a);
    }
  }
  std::sort(pairs.begin(), pairs.end());
  pairs.erase(std::unique(pairs.begin(), pairs.end()), pairs.end());
  EdgeGraph g;
  g.offsets.assign(n + 1, 0);
  for (const auto& p : pairs) ++g.offsets[p.first + 1];
  for (size_t i = 0; i < n; ++i) g.offsets[i + 1] += g.offsets[i];
  g.targets.resize(pairs.size());
  g.lengths.resize(pairs.size());
  for (size_t i = 0; i < pairs.size(); ++i) {
    g.targets[i] = pairs[i].second;
    const mesh::Vec3& a = mesh.vertices[pairs[i].first];
    const mesh::Vec3& b = mesh.vertices[pairs[i].second];
    const double dx = double(a[0]) - b[0], dy = double(a[1]) - b[1], dz = double(a[2]) - b[2];
    g.lengths[i] = std::sqrt(dx * dx + dy * dy + dz * dz);
  }
  return g;
}

void Dijkstra(const EdgeGraph& g, uint32_t source, std::vector<double>* dist) {
  const double inf = std::numeric_limits<double>::infinity();
  dist->assign(g.offsets.size() - 1, inf);
  using Item = std::pair<double, uint32_t>;
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
  (*dist)[source] = 0;
  heap.emplace(0.0, source);
  while (!heap.empty()) {
    const auto [d, v] = heap.top();
    heap.pop();
    if (d > (*dist)[v]) continue;
    for (uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
      const uint32_t w = g.targets[e];
      const double nd = d + g.lengths[e];
      if (nd < (*dist)[w]) {
        (*dist)[w] = nd;
        heap.emplace(nd, w);
      }
    }
  }
}

absl::Status CheckRatio(double r) {
  if (!(r > 0 && r <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("smoothness_ratio ", r, " is outside (0, 1]"));
  }
  return absl::OkStatus();
}

}  // namespace

std::vector<Prong> DropLowProngs(std::vector<Prong> prongs, double min_peak) {
  std::vector<Prong> out;
  for (Prong& p : prongs) {
    if (p.peak >= min_peak) out.push_back(std::move(p));
  }
  return out;
}

absl::StatusOr<std::vector<double>> GeodesicScaleFunction(const mesh::TriangleMesh& mesh,
                                                          int geodesic_sources) {
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  if (geodesic_sources < 1 || geodesic_sources > 4096) {
    return absl::InvalidArgumentError(
        absl::StrCat("geodesic_sources ", geodesic_sources, " is outside [1, 4096]"));
  }
  const size_t n = mesh.vertices.size();
  const EdgeGraph g = BuildEdgeGraph(mesh);
  std::vector<double> f(n, 0.0);
  std::vector<char> used(n, 0);
  for (const mesh::Face& face : mesh.faces) used[face[0]] = used[face[1]] = used[face[2]] = 1;
  // Components in vertex order; each gets its own farthest-point sources.
  std::vector<int> comp(n, -1);
  std::vector<double> dist, mind(n, std::numeric_limits<double>::infinity());
  for (size_t seed = 0; seed < n; ++seed) {
    if (!used[seed] || comp[seed] >= 0) continue;
    const int c = static_cast<int>(seed);
    std::vector<uint32_t> members;
    std::vector<uint32_t> stack{static_cast<uint32_t>(seed)};
    comp[seed] = c;
    while (!stack.empty()) {
      const uint32_t v = stack.back();
      stack.pop_back();
      members.push_back(v);
      for (uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
        if (comp[g.targets[e]] < 0) {
          comp[g.targets[e]] = c;
          stack.push_back(g.targets[e]);
        }
      }
    }
    uint32_t source = static_cast<uint32_t>(seed);
    const int k = std::min<int>(geodesic_sources, static_cast<int>(members.size()));
    for (int i = 0; i < k; ++i) {
      Dijkstra(g, source, &dist);
      double best = -1;
      uint32_t next = source;
      for (uint32_t v : members) {
        f[v] += dist[v];
        mind[v] = std::min(mind[v], dist[v]);
        if (mind[v] > best) {
          best = mind[v];
          next = v;
        }
      }
      if (best <= 0) break;  // every member is a source already
      source = next;
    }
    // Normalized per component to [0, 1] (the paper's "normalized scale function").
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    for (uint32_t v : members) {
      lo = std::min(lo, f[v]);
      hi = std::max(hi, f[v]);
    }
    for (uint32_t v : members) f[v] = hi > lo ? (f[v] - lo) / (hi - lo) : 1.0;
  }
  return f;
}

absl::StatusOr<std::vector<Prong>> WatershedProngs(const mesh::TriangleMesh& mesh,
                                                   const std::vector<double>& values,
                                                   double smoothness_ratio) {
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  if (absl::Status s = CheckRatio(smoothness_ratio); !s.ok()) return s;
  const size_t n = mesh.vertices.size();
  if (values.size() != n) {
    return absl::InvalidArgumentError(
        absl::StrCat(values.size(), " values for ", n, " vertices"));
  }
  for (size_t i = 0; i < n; ++i) {
    if (!std::isfinite(values[i])) {
      return absl::InvalidArgumentError(absl::StrCat("value ", i, " is not finite"));
    }
  }
  const EdgeGraph g = BuildEdgeGraph(mesh);
  std::vector<char> used(n, 0);
  for (const mesh::Face& face : mesh.faces) used[face[0]] = used[face[1]] = used[face[2]] = 1;
  std::vector<uint32_t> order;
  order.reserve(n);
  for (uint32_t v = 0; v < n; ++v) {
    if (used[v]) order.push_back(v);
  }
  std::stable_sort(order.begin(), order.end(),
                   [&](uint32_t a, uint32_t b) { return values[a] > values[b]; });

  // label[v] = prong index once traversed; the frontier (neighbours of the traversed set)
  // is a max-heap on f, each entry carrying the label of the vertex that reached it.
  std::vector<int> label(n, -1);
  std::vector<Prong> prongs;
  using Item = std::pair<double, std::pair<uint32_t, int>>;
  std::priority_queue<Item> frontier;
  auto traverse = [&](uint32_t v, int l) {
    label[v] = l;
    prongs[l].vertices.push_back(v);
    for (uint32_t e = g.offsets[v]; e < g.offsets[v + 1]; ++e) {
      const uint32_t w = g.targets[e];
      if (label[w] < 0) {
        frontier.push({values[w], {w, l}});
      } else if (label[w] != l) {
        // Two regions touch at level f(v): the younger one (higher index) records its
        // valley the first time.
        const int young = std::max(l, label[w]);
        if (prongs[young].valley == 0 && young > 0) {
          prongs[young].valley = std::min(values[v], values[w]);
        }
      }
    }
  };
  for (uint32_t vi : order) {
    if (label[vi] >= 0) continue;
    const double level = values[vi] * smoothness_ratio;
    while (!frontier.empty() && frontier.top().first >= level) {
      const auto [v, l] = frontier.top().second;
      frontier.pop();
      if (label[v] >= 0) continue;
      traverse(v, l);
    }
    if (label[vi] >= 0) continue;
    Prong p;
    p.tip = vi;
    p.peak = values[vi];
    prongs.push_back(std::move(p));
    traverse(vi, static_cast<int>(prongs.size()) - 1);
  }
  // Flood the rest so that every vertex has a region.
  while (!frontier.empty()) {
    const auto [v, l] = frontier.top().second;
    frontier.pop();
    if (label[v] < 0) traverse(v, l);
  }
  return prongs;
}

absl::StatusOr<std::vector<Prong>> DetectProngs(const mesh::TriangleMesh& mesh,
                                                const ProngOptions& options) {
  if (absl::Status s = CheckRatio(options.smoothness_ratio); !s.ok()) return s;
  if (!(options.min_peak >= 0 && options.min_peak <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("min_peak ", options.min_peak, " is outside [0, 1]"));
  }
  absl::StatusOr<std::vector<double>> f = GeodesicScaleFunction(mesh, options.geodesic_sources);
  if (!f.ok()) return f.status();
  absl::StatusOr<std::vector<Prong>> prongs =
      WatershedProngs(mesh, *f, options.smoothness_ratio);
  if (!prongs.ok()) return prongs.status();
  return DropLowProngs(std::move(*prongs), options.min_peak);
}

}  // namespace lightbone::meshopt
