// File: rbf_skeleton.cc
#include "common/skeleton/rbf_skeleton.h"

#include <time.h>

#include <algorithm>
#include <cstdlib>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <mutex>
#include <memory>
#include <numeric>
#include <queue>
#include <set>
#include <thread>
#include <unordered_map>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "common/mesh/principal_frame.h"
#include "common/skeleton/dcg_bvh.h"
#include "common/skeleton/mesh_query.h"
#include "common/skeleton/point_grid.h"
#include "common/skeleton/quality.h"
#include "common/skeleton/centring.h"
#include "common/meshopt/prongs.h"
#include "common/skeleton/snake.h"
#include "common/skeleton/winding_number.h"

namespace lightbone::skeleton {
namespace {

// Binomial smoothing passes over the centring's moves along a chain.
constexpr int kCentringSmoothPasses = 4;

double ThreadCpu() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double ProcessCpu() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double Wall() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// Stage timer: wall and CPU (process CPU when worker threads run, else thread CPU).
struct StageTimer {
  explicit StageTimer(bool threaded) : threaded(threaded), wall(Wall()), cpu(Cpu()) {}
  double Cpu() const { return threaded ? ProcessCpu() : ThreadCpu(); }
  void Stop(double* w, double* c) const {
    *w = Wall() - wall;
    *c = Cpu() - cpu;
  }
  bool threaded;
  double wall, cpu;
};

int ResolveThreads(int t) {
  if (t > 0) return t;
  const unsigned hw = std::thread::hardware_concurrency();
  return hw == 0 ? 1 : static_cast<int>(hw);
}

void ParallelFor(size_t n, int threads, const std::function<void(size_t, size_t)>& fn) {
  if (n == 0) return;
  threads = std::min<int>(threads, static_cast<int>((n + 63) / 64));
  if (threads <= 1) {
    fn(0, n);
    return;
  }
  std::atomic<size_t> next{0};
  const size_t chunk = 64;
  auto worker = [&] {
    for (;;) {
      const size_t b = next.fetch_add(chunk);
      if (b >= n) return;
      fn(b, std::min(n, b + chunk));
    }
  };
  std::vector<std::thread> pool;
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (std::thread& t : pool) t.join();
}

// The mesh with coincident vertices merged (exact positions) and degenerate faces dropped.
struct Welded {
  std::vector<Eigen::Vector3d> pos;
  std::vector<std::array<int, 3>> faces;
  std::vector<std::pair<int, int>> edges;                // unique, u < v
  std::vector<std::vector<std::pair<int, double>>> adj;  // (neighbour, length)
  std::vector<std::pair<int, int>> open_edges;           // edges with one face
  double area = 0;
};

Welded Weld(const mesh::TriangleMesh& m) {
  Welded w;
  std::unordered_map<uint64_t, std::vector<int>> buckets;
  std::vector<int> id(m.vertices.size(), -1);
  for (const mesh::Face& f : m.faces)
    for (uint32_t vi : f) {
      if (id[vi] >= 0) continue;
      const mesh::Vec3& p = m.vertices[vi];
      uint64_t h = 1469598103934665603ull;
      for (float c : p) {
        uint32_t bits;
        std::memcpy(&bits, &c, 4);
        h = (h ^ bits) * 1099511628211ull;
      }
      int found = -1;
      for (int k : buckets[h]) {
        if (w.pos[k] == Eigen::Vector3d(p[0], p[1], p[2])) found = k;
      }
      if (found < 0) {
        found = static_cast<int>(w.pos.size());
        w.pos.emplace_back(p[0], p[1], p[2]);
        buckets[h].push_back(found);
      }
      id[vi] = found;
    }
  std::vector<uint64_t> keys;
  for (const mesh::Face& f : m.faces) {
    const int a = id[f[0]], b = id[f[1]], c = id[f[2]];
    if (a == b || b == c || a == c) continue;
    w.faces.push_back({a, b, c});
    w.area += 0.5 * (w.pos[b] - w.pos[a]).cross(w.pos[c] - w.pos[a]).norm();
    const int t[3] = {a, b, c};
    for (int k = 0; k < 3; ++k) {
      const uint32_t u = std::min(t[k], t[(k + 1) % 3]), v = std::max(t[k], t[(k + 1) % 3]);
      keys.push_back((static_cast<uint64_t>(u) << 32) | v);
    }
  }
  std::sort(keys.begin(), keys.end());
  for (size_t i = 0; i < keys.size();) {
    size_t j = i;
    while (j < keys.size() && keys[j] == keys[i]) ++j;
    if (j - i == 1) {
      w.open_edges.push_back({static_cast<int>(keys[i] >> 32), static_cast<int>(keys[i] & 0xffffffffu)});
    }
    i = j;
  }
  keys.erase(std::unique(keys.begin(), keys.end()), keys.end());
  w.adj.resize(w.pos.size());
  for (uint64_t k : keys) {
    const int u = static_cast<int>(k >> 32), v = static_cast<int>(k & 0xffffffffu);
    w.edges.push_back({u, v});
    const double len = (w.pos[u] - w.pos[v]).norm();
    w.adj[u].push_back({v, len});
    w.adj[v].push_back({u, len});
  }
  return w;
}

// At most `max_seeds` welded vertices, one per occupied voxel (all when few enough).
std::vector<int> ChooseSeeds(const Welded& w, size_t max_seeds) {
  std::vector<int> used;
  std::vector<char> referenced(w.pos.size(), 0);
  for (const auto& f : w.faces)
    for (int v : f) referenced[v] = 1;
  for (size_t i = 0; i < w.pos.size(); ++i)
    if (referenced[i]) used.push_back(static_cast<int>(i));
  if (used.size() <= max_seeds) return used;
  double cell = std::sqrt(w.area / static_cast<double>(max_seeds));
  for (int attempt = 0; attempt < 20; ++attempt) {
    std::unordered_map<uint64_t, int> pick;
    for (int v : used) {
      const Eigen::Vector3d& p = w.pos[v];
      const uint64_t m = (1u << 21) - 1;
      const uint64_t key = ((static_cast<uint64_t>(std::floor(p.x() / cell)) & m) << 42) |
                           ((static_cast<uint64_t>(std::floor(p.y() / cell)) & m) << 21) |
                           (static_cast<uint64_t>(std::floor(p.z() / cell)) & m);
      pick.emplace(key, v);
    }
    if (pick.size() <= max_seeds) {
      std::vector<int> out;
      for (const auto& [k, v] : pick) out.push_back(v);
      std::sort(out.begin(), out.end());
      return out;
    }
    cell *= 1.15;
  }
  std::vector<int> out;  // fallback: a regular stride
  const double stride = static_cast<double>(used.size()) / max_seeds;
  for (size_t i = 0; i < max_seeds; ++i) out.push_back(used[static_cast<size_t>(i * stride)]);
  return out;
}

absl::Status ValidateOptions(const RbfSkeletonOptions& o) {
  auto bad = [](const char* what) {
    return absl::InvalidArgumentError(absl::StrCat("rbf skeleton option ", what, " out of range"));
  };
  if (o.max_seeds < 16 || o.max_seeds > 1'000'000) return bad("max_seeds [16, 1e6]");
  if (o.max_ascent_steps < 1 || o.max_ascent_steps > 100000) return bad("max_ascent_steps");
  if (!(o.ascent_step > 0 && o.ascent_step <= 0.5)) return bad("ascent_step (0, 0.5]");
  if (!(o.ridge_angle_deg > 0 && o.ridge_angle_deg < 180)) return bad("ridge_angle_deg");
  if (!(o.max_travel_ratio > 0 && o.max_travel_ratio < 1e6)) return bad("max_travel_ratio");
  if (!(o.cluster_ratio >= 0 && o.cluster_ratio < 100)) return bad("cluster_ratio");
  if (!(o.min_cluster_radius > 0 && o.min_cluster_radius <= 1)) return bad("min_cluster_radius");
  if (!(o.paper_cluster_radius >= 0 && o.paper_cluster_radius <= 1)) return bad("paper_cluster_radius");
  if (!(o.limb_extrusion >= 0 && o.limb_extrusion < 100)) return bad("limb_extrusion");
  if (o.pu_fallback_vertices > 10'000'000) return bad("pu_fallback_vertices [0, 10000000]");
  if (!(o.prong_limb_extrusion >= 0 && o.prong_limb_extrusion <= o.limb_extrusion))
    return bad("prong_limb_extrusion [0, limb_extrusion]");
  if (!(o.prong_smoothness_ratio > 0 && o.prong_smoothness_ratio <= 1)) return bad("prong_smoothness_ratio (0, 1]");
  if (o.prong_geodesic_sources < 1 || o.prong_geodesic_sources > 4096) return bad("prong_geodesic_sources [1, 4096]");
  if (o.contraction_steps < 0 || o.contraction_steps > 100) return bad("contraction_steps");
  if (!(o.centres_per_sqrt_vertex >= 0 && o.centres_per_sqrt_vertex <= 1e4))
    return bad("centres_per_sqrt_vertex [0, 1e4]");
  if (!(o.seeds_per_centre >= 0 && o.seeds_per_centre <= 1e4)) return bad("seeds_per_centre [0, 1e4]");
  if (!(o.node_spacing > 0 && o.node_spacing <= 10)) return bad("node_spacing");
  if (!(o.w1 >= 0 && o.w1 < 1e6) || !(o.w2 >= 0 && o.w2 < 1e6)) return bad("w1/w2");
  if (o.snake_iterations < 0 || o.snake_iterations > 100000) return bad("snake_iterations");
  if (!(o.snake_spacing > 0 && o.snake_spacing <= 1)) return bad("snake_spacing");
  if (!(o.inside_spacing >= 1e-4 && o.inside_spacing <= 1)) return bad("inside_spacing [1e-4, 1]");
  if (o.centring_iterations < 0 || o.centring_iterations > 1000) return bad("centring_iterations [0, 1000]");
  if (o.threads < 0 || o.threads > 1024) return bad("threads");
  if (!(o.field_perturbation >= 0 && o.field_perturbation <= 1e-2)) return bad("field_perturbation [0, 1e-2]");
  return absl::OkStatus();
}

// The cluster graph with its 2-cells, and its clean-up.
struct ClusterGraph {
  int n = 0;
  std::map<std::pair<int, int>, int> links;  // (a < b) -> mesh edges crossing (strength)
  std::set<std::array<int, 3>> triangles;
};

std::pair<int, int> Key(int a, int b) { return {std::min(a, b), std::max(a, b)}; }

// The prong rule's geodesic sweeps run on at most about this many vertices.
constexpr size_t kProngMaxVertices = 50000;

// Collapses every triangle through its weakest free edge while one exists; returns the
// links removed.
int CollapseTriangles(ClusterGraph* g) {
  std::map<std::pair<int, int>, std::vector<int>> edge_tris;
  std::vector<std::array<int, 3>> tris(g->triangles.begin(), g->triangles.end());
  std::vector<char> alive(tris.size(), 1);
  for (size_t t = 0; t < tris.size(); ++t) {
    const auto& [a, b, c] = tris[t];
    for (auto e : {Key(a, b), Key(b, c), Key(a, c)}) edge_tris[e].push_back(static_cast<int>(t));
  }
  auto live_count = [&](const std::pair<int, int>& e) {
    int k = 0;
    for (int t : edge_tris[e]) k += alive[t];
    return k;
  };
  int removed = 0;
  bool changed = true;
  while (changed) {
    changed = false;
    for (size_t t = 0; t < tris.size(); ++t) {
      if (!alive[t]) continue;
      const auto& [a, b, c] = tris[t];
      std::pair<int, int> best{-1, -1};
      int best_strength = std::numeric_limits<int>::max();
      for (auto e : {Key(a, b), Key(b, c), Key(a, c)}) {
        auto it = g->links.find(e);
        if (it == g->links.end()) continue;
        if (live_count(e) != 1) continue;
        if (it->second < best_strength) {
          best_strength = it->second;
          best = e;
        }
      }
      if (best.first < 0) continue;
      g->links.erase(best);
      alive[t] = 0;
      ++removed;
      changed = true;
    }
  }
  return removed;
}

// Cuts the weakest link of the shortest cycle until the graph has at most `genus` cycles.
//
// The shortest cycle through a link is the link plus the shortest path between its ends
// without it (Dijkstra). Cutting links only lengthens paths, so a link's last measured
// cycle length is a lower bound of its current one: the links wait in a queue by that
// bound (ties by link key) and only those that reach its head are measured again (lazy
// greedy); the head, once measured and still at its bound, is the shortest cycle of the
// graph. A sugar-lump furniture model's medial sheet (1,946 links, 1,370 cycles cut) took
// 3 s when every link was measured for every cut, 0.03 s so. Among cycles within a
// relative 1e-9 of the shortest (the same cycle found from each of its links sums its
// lengths in another order, and rounding must not decide), the first link in key order
// is taken. A cut removes a link on a cycle (never a bridge), so each cut removes exactly
// one cycle.
int CutExtraCycles(const std::vector<Eigen::Vector3d>& pos, int genus, ClusterGraph* g) {
  // Adjacency in link-key order (erasures keep the order of the rest).
  std::vector<std::vector<std::pair<int, double>>> adj(g->n);
  for (const auto& [e, s] : g->links) {
    const double len = (pos[e.first] - pos[e.second]).norm();
    adj[e.first].push_back({e.second, len});
    adj[e.second].push_back({e.first, len});
  }
  int cycles = 0;
  {
    std::vector<char> seen(g->n, 0);
    int comps = 0, verts = 0;
    for (int i = 0; i < g->n; ++i) {
      if (adj[i].empty() || seen[i]) continue;
      ++comps;
      std::vector<int> stack{i};
      seen[i] = 1;
      while (!stack.empty()) {
        const int u = stack.back();
        stack.pop_back();
        ++verts;
        for (const auto& [v, l] : adj[u])
          if (!seen[v]) {
            seen[v] = 1;
            stack.push_back(v);
          }
      }
    }
    cycles = static_cast<int>(g->links.size()) - verts + comps;
  }
  if (cycles <= genus) return 0;
  std::vector<double> dist(g->n, std::numeric_limits<double>::infinity());
  std::vector<int> prev(g->n, -1);
  std::vector<int> touched;
  // Length of the shortest cycle through link e (infinity for a bridge); its links in
  // *cycle when not null.
  auto shortest_cycle = [&](const std::pair<int, int>& e, std::vector<std::pair<int, int>>* cycle) {
    const int src = e.first, dst = e.second;
    const double elen = (pos[src] - pos[dst]).norm();
    for (int v : touched) {
      dist[v] = std::numeric_limits<double>::infinity();
      prev[v] = -1;
    }
    touched.clear();
    std::priority_queue<std::pair<double, int>, std::vector<std::pair<double, int>>, std::greater<>> pq;
    dist[src] = 0;
    touched.push_back(src);
    pq.push({0, src});
    while (!pq.empty()) {
      auto [d, u] = pq.top();
      pq.pop();
      if (d > dist[u]) continue;
      if (u == dst) break;
      for (const auto& [v, l] : adj[u]) {
        if ((u == src && v == dst) || (u == dst && v == src)) continue;
        if (d + l < dist[v]) {
          if (std::isinf(dist[v])) touched.push_back(v);
          dist[v] = d + l;
          prev[v] = u;
          pq.push({dist[v], v});
        }
      }
    }
    const double length = dist[dst] + elen;
    if (cycle != nullptr && std::isfinite(length)) {
      cycle->clear();
      cycle->push_back(e);
      for (int v = dst; prev[v] >= 0 && v != src; v = prev[v]) cycle->push_back(Key(v, prev[v]));
    }
    return length;
  };
  // (bound, link key), smallest first.
  using Entry = std::pair<double, std::pair<int, int>>;
  std::priority_queue<Entry, std::vector<Entry>, std::greater<>> queue;
  for (const auto& [e, s] : g->links) queue.push({0.0, e});
  int cut = 0;
  for (int guard = 0; guard < 10'000'000 && cycles > genus && !queue.empty(); ++guard) {
    // The head measured again until it holds at its bound.
    Entry head = queue.top();
    queue.pop();
    if (!g->links.count(head.second)) continue;  // cut since it was queued
    const double length = shortest_cycle(head.second, nullptr);
    if (!std::isfinite(length)) continue;        // a bridge stays one
    if (length > head.first) {
      queue.push({length, head.second});
      continue;
    }
    // The shortest cycle's length; the first link in key order within 1e-9 of it.
    const double band = length * (1 + 1e-9);
    std::pair<int, int> chosen = head.second;
    std::vector<Entry> measured{{length, head.second}};
    while (!queue.empty() && queue.top().first <= band) {
      const Entry next = queue.top();
      queue.pop();
      if (!g->links.count(next.second)) continue;
      const double l = shortest_cycle(next.second, nullptr);
      if (!std::isfinite(l)) continue;
      measured.push_back({l, next.second});
      if (l <= band && next.second < chosen) chosen = next.second;
    }
    for (const Entry& m : measured) queue.push(m);
    std::vector<std::pair<int, int>> cycle;
    shortest_cycle(chosen, &cycle);
    // The weakest link; among equally weak links the smallest key (not the first along
    // the cycle, whose order depends on the link the cycle was found from).
    std::pair<int, int> weakest = cycle[0];
    for (const auto& e : cycle)
      if (g->links[e] < g->links[weakest] || (g->links[e] == g->links[weakest] && e < weakest)) weakest = e;
    g->links.erase(weakest);
    for (int end : {weakest.first, weakest.second}) {
      const int other = end == weakest.first ? weakest.second : weakest.first;
      auto& list = adj[end];
      list.erase(std::find_if(list.begin(), list.end(), [&](const auto& x) { return x.first == other; }));
    }
    --cycles;
    ++cut;
  }
  return cut;
}

// Branch significance (the extrusion idea of skeleton pruning: a branch matters by how far
// it reaches out of the rest of the shape, measured in its own thickness). A spur is the
// chain of clusters from an end cluster to the first cluster of degree >= 3, its joint j.
// Every cluster k stands for its ball (centre c_k, radius r_k = distance to the surface);
// the rest of the skeleton (every live cluster off the chain) reconstructs the shape
// without the spur as the union of its balls. The spur's protrusion is how far its own
// balls reach out of that union: max over the chain of r_k + min over the rest of
// (|c_k - c_m| - r_m). Its thickness is the largest distance to the surface along its
// polyline (c_j, ..., end) once it has left the joint's ball, and never less than
// `resolution`, the clustering's own scale (nothing finer is resolved). The spur is a limb
// when it protrudes by more than `limb_extrusion` x its thickness: a limb at least as long
// as it is wide protrudes by at least twice its radius (the default 2), while a round cap
// on the body protrudes by about its radius, and a twig from a thick joint straight to a
// nearby piece of surface (the usual spur of a non-tubular body: it runs through a cone
// whose width at the joint's ball is its length) by about its thickness. The maximum, not
// a mean, of the distances along the polyline is what tells that cone from a limb.
//
// Spurs are removed least significant first, one at a time, with the protrusions
// evaluated again after each removal (removing a twig can dissolve a joint, and the
// branch that continues through it is then measured whole). Chains that end in a cluster
// of degree < 3 (an isolated path) and cycles are never touched. When every spur is a
// limb, the prongs of unresolved forks (prongs thinner than `resolution` on joints in one
// region thinner than it) are merged, weakest first, counted in *unresolved_forks; then
// (inside_hull_rule) spurs whose balls lie inside the convex hull of the rest's balls,
// joints on cycles excepted, weakest first, counted in *hull_spurs.
// Returns the spurs removed (all kinds).
int PruneInsignificantBranches(const std::vector<Eigen::Vector3d>& cpos,
                               const std::vector<double>& crad, double limb_extrusion,
                               double prong_extrusion,
                               const std::function<const std::vector<char>&()>& prong_clusters,
                               double resolution,
                               const std::function<double(const Eigen::Vector3d&)>& distance,
                               const std::function<bool(const Eigen::Vector3d&)>& inside,
                               std::vector<std::set<int>>* adj_io, std::vector<char>* alive,
                               bool inside_hull_rule, int* unresolved_forks, int* hull_spurs,
                               int* prong_spurs) {
  std::vector<std::set<int>>& adj = *adj_io;
  const int nc = static_cast<int>(adj.size());
  int removed = 0;
  std::vector<char> on_chain(nc, 0);
  std::map<std::pair<int, int>, double> thickness_of;  // (end, joint) -> thickness
  std::set<std::pair<int, int>> outside_hull;          // (end, joint) of spurs found outside
  // Directions on the unit sphere (a Fibonacci lattice) for the convex-hull test.
  std::vector<Eigen::Vector3d> dirs;
  {
    const int n = 1024;
    const double golden = M_PI * (3 - std::sqrt(5.0));
    for (int i = 0; i < n; ++i) {
      const double z = 1 - (2 * i + 1.0) / n;
      const double rr = std::sqrt(std::max(0.0, 1 - z * z));
      dirs.emplace_back(rr * std::cos(golden * i), rr * std::sin(golden * i), z);
    }
  }
  // How far the balls of `chain` reach out of the convex hull of the balls of `others`:
  // max over directions u of max_k (u.c_k + r_k) - max_m (u.c_m + r_m), over the lattice
  // and then refined around the best direction.
  auto HullExcess = [&](const std::vector<int>& chain, const std::vector<int>& others) {
    auto excess = [&](const Eigen::Vector3d& u) {
      double a = -std::numeric_limits<double>::infinity(), b = a;
      for (int k : chain) a = std::max(a, u.dot(cpos[k]) + crad[k]);
      for (int m : others) b = std::max(b, u.dot(cpos[m]) + crad[m]);
      return a - b;
    };
    double best = -std::numeric_limits<double>::infinity();
    Eigen::Vector3d bu = dirs[0];
    for (const Eigen::Vector3d& u : dirs) {
      const double e = excess(u);
      if (e > best) {
        best = e;
        bu = u;
      }
    }
    for (double step = 0.06; step > 1e-4; step *= 0.5) {
      bool moved = true;
      while (moved) {
        moved = false;
        const Eigen::Vector3d t1 = bu.unitOrthogonal(), t2 = bu.cross(t1);
        for (int q = 0; q < 4; ++q) {
          const Eigen::Vector3d d = (q & 1 ? -1.0 : 1.0) * (q < 2 ? t1 : t2);
          const Eigen::Vector3d u = (bu + step * d).normalized();
          const double e = excess(u);
          if (e > best) {
            best = e;
            bu = u;
            moved = true;
          }
        }
      }
    }
    return best;
  };
  // Whether `joint` lies on a cycle of the live graph: two of its neighbours other than
  // `from` (the spur's cluster next to it) are still connected without it.
  auto JointOnCycle = [&](int joint, int from) {
    std::vector<int> seen(nc, -1);
    int label = 0;
    for (int s0 : adj[joint]) {
      if (s0 == from) continue;
      if (seen[s0] >= 0) return true;
      std::vector<int> stack{s0};
      seen[s0] = label;
      while (!stack.empty()) {
        const int u = stack.back();
        stack.pop_back();
        for (int v : adj[u]) {
          if (v == joint) continue;
          if (seen[v] >= 0 && seen[v] != label) return true;
          if (seen[v] < 0) {
            seen[v] = label;
            stack.push_back(v);
          }
        }
      }
      ++label;
    }
    return false;
  };
  for (;;) {
    std::vector<int> rest;
    for (int c = 0; c < nc; ++c)
      if ((*alive)[c]) rest.push_back(c);
    double weakest = std::numeric_limits<double>::infinity();
    std::vector<int> weakest_chain;
    int weakest_joint = -1;
    // Spurs of the clustering's floor thickness on a joint in a thin region (below), by
    // region: candidates for the unresolved-fork rule.
    struct Prong {
      double significance;
      std::vector<int> chain;
      int joint;
    };
    std::map<int, std::vector<Prong>> thin_prongs;  // by thin region
    std::vector<Prong> spurs;                       // every spur, in end-cluster order
    int n_by_prong = 0;  // spurs limbs by the prong rule only
    // Regions: connected sets of live, non-end clusters thinner than the resolution,
    // labelled by their smallest cluster.
    std::vector<int> region(nc, -1);
    for (int c = 0; c < nc; ++c) {
      if (!(*alive)[c] || adj[c].size() == 1 || !(crad[c] < resolution) || region[c] >= 0) continue;
      std::vector<int> stack{c};
      region[c] = c;
      while (!stack.empty()) {
        const int u = stack.back();
        stack.pop_back();
        for (int v : adj[u])
          if ((*alive)[v] && adj[v].size() != 1 && crad[v] < resolution && region[v] < 0) {
            region[v] = c;
            stack.push_back(v);
          }
      }
    }
    for (int c = 0; c < nc; ++c) {
      if (!(*alive)[c] || adj[c].size() != 1) continue;
      std::vector<int> chain{c};
      int prev = c, cur = *adj[c].begin();
      while (adj[cur].size() == 2 && cur != c) {
        chain.push_back(cur);
        const int nxt = *adj[cur].begin() == prev ? *adj[cur].rbegin() : *adj[cur].begin();
        prev = cur;
        cur = nxt;
      }
      if (adj[cur].size() < 3) continue;  // an isolated path: keep
      for (int k : chain) on_chain[k] = 1;
      double protrusion = -std::numeric_limits<double>::infinity();
      for (int k : chain) {
        double out = std::numeric_limits<double>::infinity();
        for (int m : rest)
          if (!on_chain[m]) out = std::min(out, (cpos[k] - cpos[m]).norm() - crad[m]);
        protrusion = std::max(protrusion, out + crad[k]);
      }
      for (int k : chain) on_chain[k] = 0;
      auto [it, fresh] = thickness_of.try_emplace({c, cur}, resolution);
      if (fresh) {
        // The largest distance to the surface along the chain's polyline once it has left
        // the joint's ball, sampled every resolution / 4 (once per chain: a chain changes
        // only when its joint dissolves, and then its joint is another cluster).
        std::vector<Eigen::Vector3d> poly{cpos[cur]};
        for (auto k = chain.rbegin(); k != chain.rend(); ++k) poly.push_back(cpos[*k]);
        for (size_t i = 0; i + 1 < poly.size(); ++i) {
          const double len = (poly[i + 1] - poly[i]).norm();
          const int n = std::max(1, static_cast<int>(std::ceil(len / (0.25 * resolution))));
          for (int j = 1; j <= n; ++j) {
            const Eigen::Vector3d p = poly[i] + (poly[i + 1] - poly[i]) * (double(j) / n);
            if ((p - cpos[cur]).norm() > crad[cur]) it->second = std::max(it->second, distance(p));
          }
        }
      }
      const double thickness = it->second;
      double significance = protrusion / thickness;
      bool by_prong = false;
      if (significance < limb_extrusion && significance >= prong_extrusion && prong_extrusion > 0) {
        // A spur carrying a prong tip of the surface needs to protrude only by
        // prong_extrusion: its significance is scaled so that limb_extrusion stays the
        // one threshold (and the weakest-first order compares margins).
        const std::vector<char>& tips = prong_clusters();
        if (std::any_of(chain.begin(), chain.end(), [&](int k) { return tips[k] != 0; })) {
          significance *= limb_extrusion / prong_extrusion;
          by_prong = true;
        }
      }
      if (region[cur] >= 0 && thickness <= resolution) {
        thin_prongs[region[cur]].push_back({significance, chain, cur});
      }
      spurs.push_back({significance, chain, cur});
      n_by_prong += by_prong && significance >= limb_extrusion;
      if (significance < weakest) {
        weakest = significance;
        weakest_chain = std::move(chain);
        weakest_joint = cur;
      }
    }
    *prong_spurs = n_by_prong;
    if (weakest_joint < 0) return removed;
    if (!(weakest < limb_extrusion)) {
      // Every spur is a limb by extrusion. A part thinner than the clustering's
      // resolution is not resolved: clusters spaced at the resolution sample the
      // flattened tip of one limb (a hoof, a clawed foot, a flat ear) as a fan of
      // prongs. So prongs thinner than the resolution whose joints lie in one connected
      // region of clusters thinner than the resolution (a fork's joint, or the joints of
      // one fan) are one limb, and only the most significant is kept. The weakest prong
      // of all such regions goes first; the evaluation is repeated (the kept prong then
      // continues through the dissolved joint).
      weakest_joint = -1;
      weakest = std::numeric_limits<double>::infinity();
      for (const auto& [r, prongs] : thin_prongs) {
        if (prongs.size() < 2) continue;
        // The first of equally weak prongs (ends in increasing cluster order).
        const Prong& p = *std::min_element(
            prongs.begin(), prongs.end(),
            [](const Prong& a, const Prong& b) { return a.significance < b.significance; });
        if (p.significance < weakest) {
          weakest = p.significance;
          weakest_chain = p.chain;
          weakest_joint = p.joint;
        }
      }
      if (weakest_joint < 0) {
        // Two spurs of one joint whose tips are thinner than the resolution and see each
        // other through a part thinner than it (the straight segment between them inside,
        // every point of it within the resolution of the surface) end in one plate the
        // clustering does not resolve: a flat ear or a paddle whose ridge the clusters
        // sample as a fork (the rule above, for a fork whose joint lies in the plate
        // too). They are one limb; the weaker goes, the weakest such pair first. Two
        // legs, two fingers or two ears see each other through a gap or through the body.
        for (size_t a = 0; a < spurs.size(); ++a) {
          for (size_t b = a + 1; b < spurs.size(); ++b) {
            if (spurs[a].joint != spurs[b].joint) continue;
            const Prong& weaker = spurs[a].significance <= spurs[b].significance ? spurs[a] : spurs[b];
            if (!(weaker.significance < weakest)) continue;
            const int ta = spurs[a].chain.front(), tb = spurs[b].chain.front();
            if (!(crad[ta] < resolution && crad[tb] < resolution)) continue;
            const double limit = resolution;
            const double len = (cpos[tb] - cpos[ta]).norm();
            const int n = std::clamp(static_cast<int>(std::ceil(len / (0.25 * resolution))), 1, 4096);
            bool plate = true;
            for (int j = 1; j < n && plate; ++j) {
              const Eigen::Vector3d x = cpos[ta] + (cpos[tb] - cpos[ta]) * (double(j) / n);
              plate = distance(x) <= limit && inside(x);
            }
            if (!plate) continue;
            weakest = weaker.significance;
            weakest_chain = weaker.chain;
            weakest_joint = weaker.joint;
          }
        }
      }
      if (weakest_joint >= 0) {
        ++*unresolved_forks;
      } else if (inside_hull_rule) {
        // Every spur is a limb by extrusion and no fork is unresolved. A visible limb
        // reaches out of the convex hull of the rest of the skeleton's balls (it widens
        // the shape's extent in some direction); a spur whose balls all lie inside that
        // hull (a bump between two legs, a twig under the jaw) is not one. A spur whose
        // joint lies on a cycle is not judged so: a cycle spans a hole, and inside the
        // hull around a hole is not inside the body (the elephant's trunk strand in the
        // loop of its trunk and tusk). Weakest first, re-evaluated after each removal (a
        // removal only shrinks the others' rests, so it never brings one inside).
        std::vector<const Prong*> order;
        for (const Prong& p : spurs) order.push_back(&p);
        std::stable_sort(order.begin(), order.end(),
                         [](const Prong* a, const Prong* b) { return a->significance < b->significance; });
        for (const Prong* p : order) {
          // A spur found outside stays outside while its chain is the same (the rest
          // only shrinks), so it is not measured again.
          if (outside_hull.count({p->chain.front(), p->joint})) continue;
          if (JointOnCycle(p->joint, p->chain.back())) continue;
          for (int k : p->chain) on_chain[k] = 1;
          std::vector<int> others;
          for (int m : rest)
            if (!on_chain[m]) others.push_back(m);
          for (int k : p->chain) on_chain[k] = 0;
          if (HullExcess(p->chain, others) > 0) {
            outside_hull.insert({p->chain.front(), p->joint});
          } else {
            weakest = p->significance;
            weakest_chain = p->chain;
            weakest_joint = p->joint;
            ++*hull_spurs;
            break;
          }
        }
      }
      if (weakest_joint < 0) return removed;
    }
    for (size_t k = 0; k < weakest_chain.size(); ++k) {
      const int a = weakest_chain[k];
      const int b = k + 1 < weakest_chain.size() ? weakest_chain[k + 1] : weakest_joint;
      adj[a].erase(b);
      adj[b].erase(a);
      (*alive)[a] = 0;
    }
    ++removed;
  }
}

// The clusters (by `label`, the cluster of each welded vertex) holding a tip of the
// surface: a prong tip of the geodesic scale function's watershed (meshopt/prongs.h, the
// DCG's end points) or an open end. Sets st->prongs and st->open_edges.
std::vector<char> ProngTipClusters(const Welded& w, const std::vector<int>& label, int nc,
                                   const RbfSkeletonOptions& o, RbfSkeletonStats* st) {
  std::vector<char> tips(nc, 0);
  // The prongs of the welded surface; above kProngMaxVertices, of its vertex
  // clustering on a grid of about that many occupied cells (cell edge sqrt(area /
  // kProngMaxVertices)), so that the geodesic sweeps cost O(kProngMaxVertices) on a
  // mesh of any size (a tip's cell marks the clusters of all its vertices).
  mesh::TriangleMesh wm;
  std::vector<std::vector<int>> members;  // coarse vertex -> welded vertices (if coarse)
  auto f32 = [](const Eigen::Vector3d& p) {
    return mesh::Vec3{static_cast<float>(p.x()), static_cast<float>(p.y()), static_cast<float>(p.z())};
  };
  if (w.pos.size() <= kProngMaxVertices || !(w.area > 0)) {
    wm.vertices.reserve(w.pos.size());
    for (const Eigen::Vector3d& p : w.pos) wm.vertices.push_back(f32(p));
    for (const auto& f : w.faces)
      wm.faces.push_back({static_cast<uint32_t>(f[0]), static_cast<uint32_t>(f[1]), static_cast<uint32_t>(f[2])});
  } else {
    const double cell = std::sqrt(w.area / static_cast<double>(kProngMaxVertices));
    const Eigen::Vector3d lo = std::accumulate(
        w.pos.begin(), w.pos.end(), w.pos.front(),
        [](const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return Eigen::Vector3d(a.cwiseMin(b)); });
    std::unordered_map<uint64_t, uint32_t> cell_id;
    std::vector<uint32_t> coarse(w.pos.size());
    std::vector<Eigen::Vector3d> sum;
    for (size_t v = 0; v < w.pos.size(); ++v) {
      const Eigen::Vector3d q = (w.pos[v] - lo) / cell;
      const uint64_t key = (static_cast<uint64_t>(q.x()) & 0x1fffff) << 42 |
                           (static_cast<uint64_t>(q.y()) & 0x1fffff) << 21 |
                           (static_cast<uint64_t>(q.z()) & 0x1fffff);
      const auto [it, fresh] = cell_id.try_emplace(key, static_cast<uint32_t>(sum.size()));
      if (fresh) {
        sum.push_back(Eigen::Vector3d::Zero());
        members.emplace_back();
      }
      coarse[v] = it->second;
      sum[it->second] += w.pos[v];
      members[it->second].push_back(static_cast<int>(v));
    }
    for (size_t c = 0; c < sum.size(); ++c) wm.vertices.push_back(f32(sum[c] / members[c].size()));
    for (const auto& f : w.faces) {
      const uint32_t a = coarse[f[0]], b = coarse[f[1]], c = coarse[f[2]];
      if (a != b && b != c && a != c) wm.faces.push_back({a, b, c});
    }
  }
  meshopt::ProngOptions po;
  po.smoothness_ratio = o.prong_smoothness_ratio;
  po.geodesic_sources = o.prong_geodesic_sources;
  absl::StatusOr<std::vector<meshopt::Prong>> prongs = meshopt::DetectProngs(wm, po);
  // The mesh was validated and its clustering is valid too: no error is expected here,
  // and without prongs only the open ends would count.
  if (prongs.ok()) {
    for (const meshopt::Prong& pr : *prongs) {
      if (members.empty()) {
        if (label[pr.tip] >= 0) tips[label[pr.tip]] = 1;
      } else {
        for (int v : members[pr.tip])
          if (label[v] >= 0) tips[label[v]] = 1;
      }
    }
    st->prongs = static_cast<int>(prongs->size());
  }
  // An open end is a tip too: a boundary vertex (of a welded edge with one face) is
  // where the surface was cut, and a spur reaching it is a limb cut open at its end
  // (a sole, a wrist), as the DCG's open ends.
  for (const auto& [a, b] : w.open_edges) {
    if (label[a] >= 0) tips[label[a]] = 1;
    if (label[b] >= 0) tips[label[b]] = 1;
  }
  st->open_edges = static_cast<int>(w.open_edges.size());
  return tips;
}

// Inside tests for a closed mesh by the crossing parity of a ray on the BVH (as the
// DCG's oracle does), falling back to MeshQuery (CGAL's Side_of_triangle_mesh: on the
// surface counts as inside) when a ray grazes an edge or a plane, or when the point lies
// on the surface; MeshQuery's AABB tree is built only when a test needs it. On an open
// mesh (an edge without an even number of faces), where parity is undefined and CGAL's
// test needs a closed surface, |generalized winding number| >= 1/2 answers every test
// (winding_number.h's OpenMeshInside: the definition the quality measures use, from a
// ray through the mesh closed by fans over its holes). Thread-safe.
class InsideTest {
 public:
  InsideTest(const mesh::TriangleMesh& mesh, const Welded& w, const dcg_internal::TriangleBvh* bvh)
      : mesh_(mesh), bvh_(bvh) {
    std::vector<uint64_t> keys;
    for (const auto& f : w.faces)
      for (int k = 0; k < 3; ++k) {
        const uint32_t u = std::min(f[k], f[(k + 1) % 3]), v = std::max(f[k], f[(k + 1) % 3]);
        keys.push_back((static_cast<uint64_t>(u) << 32) | v);
      }
    std::sort(keys.begin(), keys.end());
    for (size_t i = 0; i < keys.size();) {
      size_t j = i;
      while (j < keys.size() && keys[j] == keys[i]) ++j;
      if ((j - i) % 2 != 0) even_edges_ = false;
      i = j;
    }
  }

  // Builds an open mesh's winding-number hierarchy (the mesh was validated before).
  absl::Status Prepare() {
    if (!even_edges_) {
      winding_ = std::make_unique<OpenMeshInside>(mesh_);
      // Faces not consistently oriented: CGAL's test on the soup it orients itself.
      if (!winding_->oriented()) winding_.reset();
    }
    return absl::OkStatus();
  }

  // Every edge has an even number of faces: the surface bounds a solid without holes.
  bool closed() const { return even_edges_; }

  bool operator()(const Eigen::Vector3d& p) const {
    if (even_edges_) {
      for (int r = 0; r < dcg_internal::kParityRays; ++r) {
        const Eigen::Vector3d& d = dcg_internal::ParityRayDirections()[r];
        int count = 0;
        if (bvh_->Crossings(p, d, &count)) return count % 2 == 1;
      }
    } else if (winding_ != nullptr) {
      return winding_->Inside(p);
    }
    const MeshQuery* q = Query();
    return q != nullptr && q->Inside(p);
  }

 private:
  const MeshQuery* Query() const {
    std::call_once(once_, [this] {
      absl::StatusOr<std::unique_ptr<MeshQuery>> q = MeshQuery::Create(mesh_);
      if (q.ok()) {
        query_ = std::move(*q);
      } else {
        status_ = q.status();
      }
    });
    return query_.get();
  }

  const mesh::TriangleMesh& mesh_;
  const dcg_internal::TriangleBvh* bvh_;
  bool even_edges_ = true;
  std::unique_ptr<OpenMeshInside> winding_;  // open meshes
  mutable std::once_flag once_;
  mutable std::unique_ptr<MeshQuery> query_;
  mutable absl::Status status_;
};

}  // namespace

namespace internal {

bool DenseCellGrid::Build(const std::vector<Eigen::Vector3d>& pts, double cell, size_t max_cells) {
  points_ = &pts;
  cell_ = cell;
  if (pts.empty()) return false;
  lo_ = hi_ = Cell(pts[0]);
  for (const Eigen::Vector3d& p : pts) {
    const std::array<int64_t, 3> c = Cell(p);
    for (int a = 0; a < 3; ++a) {
      lo_[a] = std::min(lo_[a], c[a]);
      hi_[a] = std::max(hi_[a], c[a]);
    }
  }
  double cells = 1;
  for (int a = 0; a < 3; ++a) {
    dim_[a] = hi_[a] - lo_[a] + 1;
    cells *= static_cast<double>(dim_[a]);
  }
  if (cells > static_cast<double>(max_cells)) return false;
  start_.assign(static_cast<size_t>(cells) + 1, 0);
  std::vector<int64_t> of(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    of[i] = Index(Cell(pts[i]));
    ++start_[of[i] + 1];
  }
  for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
  index_.resize(pts.size());
  std::vector<int> fill(start_.begin(), start_.end() - 1);
  for (size_t i = 0; i < pts.size(); ++i) index_[fill[of[i]]++] = static_cast<int>(i);
  return true;
}

}  // namespace internal

absl::StatusOr<Skeleton> ExtractRbfSkeletonWithImplicit(const mesh::TriangleMesh& mesh,
                                                        const implicit::RbfImplicit& f,
                                                        const RbfSkeletonOptions& o,
                                                        const ProgressFn& progress,
                                                        RbfSkeletonStats* stats_out) {
  absl::Status valid = mesh::Validate(mesh);
  if (!valid.ok()) return valid;
  absl::Status ov = ValidateOptions(o);
  if (!ov.ok()) return ov;
  RbfSkeletonStats local;
  RbfSkeletonStats& st = stats_out != nullptr ? *stats_out : local;
  const int threads = ResolveThreads(o.threads);
  const bool threaded = threads > 1;
  const double total_wall0 = Wall();
  const double total_cpu0 = threaded ? ProcessCpu() : ThreadCpu();
  st.rbf = f.stats();
  // The field the skeleton follows: f, or f (1 + e s(p)) for the stability probe.
  const double eps = o.field_perturbation;
  Eigen::Vector3d wave = Eigen::Vector3d::Zero();
  auto value_and_gradient = [&](const Eigen::Vector3d& p, Eigen::Vector3d* g) -> double {
    const double v = f.ValueAndGradient(p, g);
    if (!(eps > 0)) return v;
    const double a = wave.dot(p) + 0.7;
    const double s = std::sin(a), c = std::cos(a);
    if (g != nullptr) *g = *g * (1 + eps * s) + (v * eps * c) * wave;
    return v * (1 + eps * s);
  };

  // ---- Ascent.
  StageTimer ascent_timer(threaded);
  const Welded w = Weld(mesh);
  st.welded_vertices = static_cast<int>(w.pos.size());
  if (w.faces.empty()) return absl::InvalidArgumentError("mesh has no non-degenerate face");
  Eigen::AlignedBox3d box;
  for (const Eigen::Vector3d& p : w.pos) box.extend(p);
  const double diag = box.diagonal().norm();
  if (!(diag > 0)) return absl::InvalidArgumentError("mesh has no extent");
  wave = Eigen::Vector3d(3.1, -1.7, 2.3) / diag;
  // Closest points and distances to the surface on a BVH of the welded triangles
  // (dcg_bvh.h; several times faster per query than the AABB tree behind MeshQuery, and
  // its ties between triangles do not depend on the tree's layout), and inside tests by
  // ray parity on it (InsideTest).
  std::unique_ptr<dcg_internal::TriangleBvh> bvh;
  {
    std::vector<Eigen::Vector3d> ta, tb, tc;
    std::vector<uint32_t> tid;
    for (size_t t = 0; t < w.faces.size(); ++t) {
      ta.push_back(w.pos[w.faces[t][0]]);
      tb.push_back(w.pos[w.faces[t][1]]);
      tc.push_back(w.pos[w.faces[t][2]]);
      tid.push_back(static_cast<uint32_t>(t));
    }
    bvh = std::make_unique<dcg_internal::TriangleBvh>(ta, tb, tc, tid);
  }
  InsideTest inside(mesh, w, bvh.get());
  {
    absl::Status s = inside.Prepare();
    if (!s.ok()) return s;
  }
  auto closest_point = [&bvh](const Eigen::Vector3d& p) {
    Eigen::Vector3d q = p;
    bvh->Closest(p, &q, nullptr);
    return q;
  };
  const std::function<double(const Eigen::Vector3d&)> surface_distance =
      [&bvh](const Eigen::Vector3d& p) { return bvh->Closest(p, nullptr, nullptr); };

  size_t max_seeds = o.max_seeds;
  if (o.seeds_per_centre > 0) {
    max_seeds = std::min<size_t>(
        max_seeds, std::max<size_t>(16, static_cast<size_t>(std::ceil(
                                            o.seeds_per_centre * f.stats().vertices_used))));
  }
  const std::vector<int> seeds = ChooseSeeds(w, max_seeds);
  st.seeds = static_cast<int>(seeds.size());
  const bool ridge = o.stop == RbfAscentStop::kRidge;
  const double cos_ridge = std::cos(o.ridge_angle_deg * M_PI / 180);
  const double step0 = o.ascent_step * diag;
  const double hmin = 1e-4 * diag;
  std::vector<Eigen::Vector3d> end(seeds.size());
  std::vector<char> ok(seeds.size(), 0);
  std::atomic<long> evals{0};
  // Batches of seeds between progress reports (cancellation is checked between them).
  const size_t batch = 512;
  for (size_t b0 = 0; b0 < seeds.size(); b0 += batch) {
    const size_t b1 = std::min(seeds.size(), b0 + batch);
    ParallelFor(b1 - b0, threads, [&](size_t bb, size_t ee) {
    const size_t b = b0 + bb, e = b0 + ee;
    long my_evals = 0;
    for (size_t i = b; i < e; ++i) {
      Eigen::Vector3d p = w.pos[seeds[i]];
      Eigen::Vector3d g;
      double fp = value_and_gradient(p, &g);
      ++my_evals;
      double gn = g.norm();
      if (!(gn > 0) || !std::isfinite(fp)) continue;
      const Eigen::Vector3d d0 = g / gn;
      double h = step0;
      for (int s = 0; s < o.max_ascent_steps; ++s) {
        const Eigen::Vector3d q = p + h * (g / gn);
        Eigen::Vector3d gq;
        const double fq = value_and_gradient(q, &gq);
        ++my_evals;
        if (!std::isfinite(fq)) break;
        if (fq < fp) {
          h *= 0.5;
          if (h < hmin) break;
          continue;
        }
        const double gqn = gq.norm();
        if (ridge && (!(gqn > 0) || gq.dot(d0) < cos_ridge * gqn)) {
          // Crossed the ridge between p and q: bisect the turn.
          Eigen::Vector3d lo = p, hi = q;
          for (int k = 0; k < 5; ++k) {
            const Eigen::Vector3d mid = 0.5 * (lo + hi);
            Eigen::Vector3d gm;
            value_and_gradient(mid, &gm);
            ++my_evals;
            if (gm.dot(d0) < cos_ridge * gm.norm()) hi = mid; else lo = mid;
          }
          p = 0.5 * (lo + hi);
          break;
        }
        p = q;
        fp = fq;
        g = gq;
        gn = gqn;
        if (!(gn > 0)) break;
        h = std::min(step0, h * 1.5);
      }
      end[i] = p;
      ok[i] = 1;
    }
    evals += my_evals;
    });
    absl::Status s = ReportProgress(progress, 0.2 + 0.4 * b1 / seeds.size(), "rbf skeleton: ascent");
    if (!s.ok()) return s;
  }
  st.ascent_evaluations = evals.load();
  // Acceptance and radii of the end points. The closest surface point is kept: it bounds
  // the distance of the point after the contraction below (the radius is the distance
  // surface_distance gives).
  std::vector<double> radius(seeds.size(), 0);
  std::vector<Eigen::Vector3d> foot(seeds.size(), Eigen::Vector3d::Zero());
  for (size_t i = 0; i < seeds.size(); ++i) {
    if (!ok[i]) continue;
    if (!inside(end[i])) {
      ok[i] = 0;
      continue;
    }
    radius[i] = bvh->Closest(end[i], &foot[i], nullptr);
    if (ridge) {
      const double travel = (end[i] - w.pos[seeds[i]]).norm();
      if (travel > o.max_travel_ratio * radius[i] + 0.5 * o.min_cluster_radius * diag) ok[i] = 0;
    }
  }
  for (char c : ok) st.rejected_seeds += !c;
  ascent_timer.Stop(&st.ascent_seconds, &st.ascent_cpu);

  // ---- Clustering, links, clean-up.
  StageTimer graph_timer(threaded);
  std::vector<int> accepted;
  for (size_t i = 0; i < seeds.size(); ++i)
    if (ok[i]) accepted.push_back(static_cast<int>(i));
  if (accepted.empty()) {
    return absl::InvalidArgumentError(
        "rbf skeleton: no surface point reached the inside of the implicit (is the mesh "
        "closed and consistently oriented?)");
  }
  std::vector<Eigen::Vector3d> pts;
  for (int i : accepted) pts.push_back(end[i]);
  // Owner of every vertex: the nearest accepted seed along the mesh (multi-source
  // Dijkstra); seeds are adjacent when their owned regions share a mesh edge.
  std::vector<int> owner(w.pos.size(), -1);
  {
    std::vector<double> dist(w.pos.size(), std::numeric_limits<double>::infinity());
    std::priority_queue<std::pair<double, int>, std::vector<std::pair<double, int>>,
                        std::greater<>> pq;
    for (size_t k = 0; k < accepted.size(); ++k) {
      const int v = seeds[accepted[k]];
      owner[v] = static_cast<int>(k);
      dist[v] = 0;
      pq.push({0, v});
    }
    while (!pq.empty()) {
      auto [d, u] = pq.top();
      pq.pop();
      if (d > dist[u]) continue;
      for (const auto& [v, l] : w.adj[u]) {
        if (d + l < dist[v]) {
          dist[v] = d + l;
          owner[v] = owner[u];
          pq.push({dist[v], v});
        }
      }
    }
  }
  std::vector<std::vector<int>> seed_adj(accepted.size());
  for (const auto& [u, v] : w.edges) {
    const int a = owner[u], b = owner[v];
    if (a < 0 || b < 0 || a == b) continue;
    seed_adj[a].push_back(b);
    seed_adj[b].push_back(a);
  }
  for (auto& l : seed_adj) {
    std::sort(l.begin(), l.end());
    l.erase(std::unique(l.begin(), l.end()), l.end());
  }
  // Contraction: a few mean-shift steps of every end point towards the mean of the end
  // points within its distance to the surface pull a limb's scattered ridge points onto
  // its axis (a step that would leave the mesh is not taken).
  const std::vector<Eigen::Vector3d> ascended = pts;
  std::vector<double> sorted_r;
  for (int i : accepted) sorted_r.push_back(radius[i]);
  std::nth_element(sorted_r.begin(), sorted_r.begin() + sorted_r.size() / 2, sorted_r.end());
  const double median_r = sorted_r[sorted_r.size() / 2];
  {
    const double cell = std::max(median_r, 1e-6 * diag);
    // A lower bound on each point's distance to the surface: a move shorter than it stays
    // inside (the open ball of that radius holds no surface point), so only longer moves
    // need the ray-cast inside test.
    std::vector<double> clearance(pts.size());
    for (size_t k = 0; k < pts.size(); ++k) clearance[k] = radius[accepted[k]];
    for (int iter = 0; iter < (ridge ? o.contraction_steps : 0); ++iter) {
      internal::DenseCellGrid dense;
      std::unique_ptr<PointGrid> sparse;
      if (!dense.Build(pts, cell, size_t{1} << 22)) sparse = std::make_unique<PointGrid>(&pts, cell);
      std::vector<Eigen::Vector3d> next(pts.size());
      for (size_t k = 0; k < pts.size(); ++k) {
        Eigen::Vector3d sum = Eigen::Vector3d::Zero();
        int count = 0;
        auto add = [&](int j) {
          sum += pts[j];
          ++count;
        };
        const double within = std::max(radius[accepted[k]], o.min_cluster_radius * diag);
        if (sparse) {
          sparse->ForEachWithin(pts[k], within, add);
        } else {
          dense.ForEachWithin(pts[k], within, add);
        }
        next[k] = count > 0 ? Eigen::Vector3d(sum / count) : pts[k];
      }
      for (size_t k = 0; k < pts.size(); ++k) {
        const double move = (next[k] - pts[k]).norm();
        if (!(move > 0)) continue;
        if (move < clearance[k]) {
          clearance[k] -= move;
          pts[k] = next[k];
        } else if (inside(next[k])) {
          clearance[k] = 0;
          pts[k] = next[k];
        }
      }
    }
  }
  // Clustering, largest distance to the surface first: each point not yet taken starts a
  // cluster of the free points within rho = max(cluster_ratio x its distance, the minimum).
  // Only the points that start a cluster, and the order, need the distances at the
  // contracted points, so they are measured lazily. Any surface point bounds a point's
  // distance from above: the closest surface points of the ascended points (`foot`) near
  // it, and its distance before the contraction plus the distance it moved. Candidates
  // come off a max-heap of these bounds; a bound that reaches the top is replaced by the
  // measured distance, and a point taken by a cluster is never measured. The order
  // (distance descending, index ascending on ties) is the one a full sort of the measured
  // distances gives, so the clusters are the same.
  const size_t na = accepted.size();
  std::vector<double> depth(na);
  std::vector<char> measured(na);
  {
    std::vector<Eigen::Vector3d> feet(na);
    for (size_t k = 0; k < na; ++k) feet[k] = foot[accepted[k]];
    internal::DenseCellGrid foot_grid;
    const bool with_feet = foot_grid.Build(feet, std::max(median_r, 1e-6 * diag), size_t{1} << 22);
    for (size_t k = 0; k < na; ++k) {
      const double moved = (pts[k] - ascended[k]).norm();
      measured[k] = !(moved > 0);
      // Both bounds carry a relative margin far above rounding, so that they stay above
      // the measured distance.
      depth[k] = (radius[accepted[k]] + moved) * (1 + 1e-9);
      if (!o.lazy_contracted_distances) {
        depth[k] = surface_distance(pts[k]);
        measured[k] = 1;
        ++st.contracted_distances;
      }
      if (measured[k] || !with_feet) continue;
      double nearest2 = std::numeric_limits<double>::infinity();
      foot_grid.ForEachWithin(pts[k], depth[k], [&](int j) {
        nearest2 = std::min(nearest2, (feet[j] - pts[k]).squaredNorm());
      });
      if (std::isfinite(nearest2)) depth[k] = std::min(depth[k], std::sqrt(nearest2) * (1 + 1e-9));
    }
  }
  auto rho_of = [&](double r) {
    return ridge ? std::max(o.cluster_ratio * r, o.min_cluster_radius * diag)
                 : std::max(o.min_cluster_radius, o.paper_cluster_radius) * diag;
  };
  // The grid's cell only sets the query cost (members are sorted below): the median rho
  // before the contraction.
  PointGrid grid(&pts, std::max(rho_of(median_r), 1e-9 * diag));
  std::priority_queue<std::pair<double, int>> heap;  // (depth bound, -index)
  for (size_t k = 0; k < na; ++k) heap.push({depth[k], -static_cast<int>(k)});
  std::vector<int> cluster_of(na, -1);
  std::vector<std::vector<int>> members;
  while (!heap.empty()) {
    const int k = -heap.top().second;
    heap.pop();
    if (cluster_of[k] >= 0) continue;
    if (!measured[k]) {
      depth[k] = surface_distance(pts[k]);
      measured[k] = 1;
      ++st.contracted_distances;
      heap.push({depth[k], -k});
      continue;
    }
    const int c = static_cast<int>(members.size());
    members.emplace_back();
    grid.ForEachWithin(pts[k], rho_of(depth[k]), [&](int j) {
      if (cluster_of[j] < 0) {
        cluster_of[j] = c;
        members[c].push_back(j);
      }
    });
    if (cluster_of[k] < 0) {
      cluster_of[k] = c;
      members[c].push_back(k);
    }
  }
  for (std::vector<int>& m : members) std::sort(m.begin(), m.end());
  const int nc = static_cast<int>(members.size());
  std::vector<Eigen::Vector3d> cpos(nc);
  for (int c = 0; c < nc; ++c) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int j : members[c]) mean += pts[j];
    mean /= static_cast<double>(members[c].size());
    int best = members[c][0];
    for (int j : members[c])
      if ((pts[j] - mean).squaredNorm() < (pts[best] - mean).squaredNorm()) best = j;
    cpos[c] = pts[best];  // the medoid: an accepted (inside) end point
  }
  st.clusters = nc;

  // Labels: every vertex takes the cluster of its owner seed.
  std::vector<int> label(w.pos.size(), -1);
  for (size_t v = 0; v < w.pos.size(); ++v) {
    if (owner[v] >= 0) label[v] = cluster_of[owner[v]];
  }
  ClusterGraph g;
  g.n = nc;
  for (const auto& [u, v] : w.edges) {
    if (label[u] < 0 || label[v] < 0 || label[u] == label[v]) continue;
    ++g.links[Key(label[u], label[v])];
  }
  for (const auto& t : w.faces) {
    std::array<int, 3> l = {label[t[0]], label[t[1]], label[t[2]]};
    if (l[0] < 0 || l[1] < 0 || l[2] < 0) continue;
    std::sort(l.begin(), l.end());
    if (l[0] != l[1] && l[1] != l[2]) g.triangles.insert(l);
  }
  st.links = static_cast<int>(g.links.size());
  st.triangles = static_cast<int>(g.triangles.size());
  st.collapsed = CollapseTriangles(&g);
  absl::StatusOr<int> genus = MeshGenus(mesh);
  if (!genus.ok()) return genus.status();
  st.genus = *genus;
  st.cycles_cut = CutExtraCycles(cpos, st.genus, &g);

  // Cluster radii (distance to the surface).
  std::vector<double> crad(nc);
  for (int c = 0; c < nc; ++c) crad[c] = surface_distance(cpos[c]);

  // Adjacency and spur pruning.
  std::vector<std::set<int>> adj(nc);
  for (const auto& [e, s] : g.links) {
    adj[e.first].insert(e.second);
    adj[e.second].insert(e.first);
  }
  std::vector<char> alive(nc, 0);
  for (int c = 0; c < nc; ++c) alive[c] = !adj[c].empty();
  if (std::none_of(alive.begin(), alive.end(), [](char a) { return a; })) {
    // One cluster only (a blob): a single node.
    int best = 0;
    for (int c = 1; c < nc; ++c)
      if (members[c].size() > members[best].size()) best = c;
    alive[best] = 1;
  }
  {
    // The clustering's scale: no cluster is smaller than this (see rho above).
    const double resolution =
        (ridge ? o.min_cluster_radius : std::max(o.min_cluster_radius, o.paper_cluster_radius)) * diag;
    // Clusters holding a prong tip or an open end of the surface (ProngTipClusters),
    // found only if a spur's significance falls where they decide.
    std::vector<char> prong_cluster;
    bool prongs_done = false;
    auto prong_clusters = [&]() -> const std::vector<char>& {
      if (!prongs_done) prong_cluster = ProngTipClusters(w, label, nc, o, &st);
      prongs_done = true;
      return prong_cluster;
    };
    st.pruned_spurs = PruneInsignificantBranches(
        cpos, crad, o.limb_extrusion, o.prong_limb_extrusion, prong_clusters, resolution, surface_distance,
        [&inside](const Eigen::Vector3d& x) { return inside(x); }, &adj, &alive, o.prune_inside_hull,
        &st.merged_prongs, &st.hull_spurs, &st.prong_spurs);
  }
  graph_timer.Stop(&st.graph_seconds, &st.graph_cpu);
  {
    absl::Status s = ReportProgress(progress, 0.75, "rbf skeleton: graph");
    if (!s.ok()) return s;
  }

  // ---- Chains into edges, snakes.
  StageTimer snake_timer(threaded);
  Skeleton sk;
  sk.method = "rbf";
  std::vector<int> node_of(nc, -1);
  auto add_node = [&](int c) {
    if (node_of[c] < 0) {
      node_of[c] = static_cast<int>(sk.nodes.size());
      SkeletonNode n;
      n.position = cpos[c];
      n.radius = crad[c];
      sk.nodes.push_back(n);
    }
    return node_of[c];
  };
  std::vector<std::vector<int>> chains;  // cluster sequences between kept nodes
  std::set<std::pair<int, int>> walked;
  auto is_anchor = [&](int c) { return alive[c] && adj[c].size() != 2; };
  auto walk = [&](int start, int first) {
    std::vector<int> chain{start};
    int prev = start, cur = first;
    walked.insert(Key(prev, cur));
    chain.push_back(cur);
    while (!is_anchor(cur) && cur != start) {
      const int nxt = *adj[cur].begin() == prev ? *adj[cur].rbegin() : *adj[cur].begin();
      prev = cur;
      cur = nxt;
      walked.insert(Key(prev, cur));
      chain.push_back(cur);
    }
    return chain;
  };
  for (int c = 0; c < nc; ++c) {
    if (!is_anchor(c)) continue;
    add_node(c);
    for (int nb : adj[c])
      if (!walked.count(Key(c, nb))) chains.push_back(walk(c, nb));
  }
  for (int c = 0; c < nc; ++c) {  // pure cycles (every node of degree 2)
    if (!alive[c] || adj[c].size() != 2) continue;
    const int nb = *adj[c].begin();
    if (walked.count(Key(c, nb))) continue;
    chains.push_back(walk(c, nb));
  }
  // Split chains so kept connection nodes are at most node_spacing apart (>= 3 per loop).
  std::vector<std::vector<int>> pieces;
  std::vector<std::pair<size_t, size_t>> chain_pieces;  // [first, last) piece of each chain
  for (const std::vector<int>& chain : chains) {
    const size_t first_piece = pieces.size();
    double total = 0;
    for (size_t k = 0; k + 1 < chain.size(); ++k) total += (cpos[chain[k + 1]] - cpos[chain[k]]).norm();
    double spacing = o.node_spacing * diag;
    if (chain.front() == chain.back()) spacing = std::min(spacing, total / 3);
    std::vector<int> piece{chain[0]};
    double acc = 0;
    for (size_t k = 1; k < chain.size(); ++k) {
      acc += (cpos[chain[k]] - cpos[chain[k - 1]]).norm();
      piece.push_back(chain[k]);
      if (k + 1 < chain.size() && acc >= spacing) {
        pieces.push_back(piece);
        piece = {chain[k]};
        acc = 0;
      }
    }
    pieces.push_back(piece);
    chain_pieces.push_back({first_piece, pieces.size()});
  }
  // Gradient scale for the snakes: median |grad f| over the cluster centres.
  const ScalarField field = [&](const Eigen::Vector3d& p, Eigen::Vector3d* grad) {
    if (grad == nullptr && !(eps > 0)) return f.Value(p);
    return value_and_gradient(p, grad);
  };
  SnakeOptions so;
  so.w1 = o.w1;
  so.w2 = o.w2;
  so.iterations = o.snake_iterations;
  std::vector<SkeletonEdge> edges(pieces.size());
  for (size_t k = 0; k < pieces.size(); ++k) {
    edges[k].a = add_node(pieces[k].front());
    edges[k].b = add_node(pieces[k].back());
  }
  std::atomic<int> pushed{0}, snake_points{0};
  std::vector<std::vector<Eigen::Vector3d>> polys(pieces.size());
  std::vector<std::vector<char>> is_in_all(pieces.size());  // interior points inside
  ParallelFor(pieces.size(), threads, [&](size_t b, size_t e) {
    for (size_t k = b; k < e; ++k) {
      const std::vector<int>& piece = pieces[k];
      // Resample the chain through the cluster centres at snake_spacing.
      std::vector<Eigen::Vector3d> chain;
      for (int c : piece) chain.push_back(cpos[c]);
      double total = 0;
      for (size_t i = 0; i + 1 < chain.size(); ++i) total += (chain[i + 1] - chain[i]).norm();
      const int segs = std::clamp(static_cast<int>(std::ceil(total / (o.snake_spacing * diag))), 1, 200);
      std::vector<Eigen::Vector3d> poly;
      poly.push_back(chain.front());
      size_t seg = 0;
      double seg_start = 0;
      for (int s = 1; s < segs; ++s) {
        const double at = total * s / segs;
        while (seg + 1 < chain.size() - 1 &&
               seg_start + (chain[seg + 1] - chain[seg]).norm() < at) {
          seg_start += (chain[seg + 1] - chain[seg]).norm();
          ++seg;
        }
        const double l = (chain[seg + 1] - chain[seg]).norm();
        const double t = l > 0 ? std::clamp((at - seg_start) / l, 0.0, 1.0) : 0;
        poly.push_back(chain[seg] + t * (chain[seg + 1] - chain[seg]));
      }
      poly.push_back(chain.back());
      if (poly.size() > 2) {
        std::vector<double> gn;
        for (size_t i = 1; i + 1 < poly.size(); ++i) {
          Eigen::Vector3d gi;
          value_and_gradient(poly[i], &gi);
          gn.push_back(gi.norm());
        }
        std::nth_element(gn.begin(), gn.begin() + gn.size() / 2, gn.end());
        const double scale = std::max(gn[gn.size() / 2], 1e-12);
        const std::vector<Eigen::Vector3d> before = poly;
        SnakeOptions local = so;
        local.max_offset = 0.5 * std::min(crad[piece.front()], crad[piece.back()]);
        RefineSnake(field, scale, local, &poly);
        // A candidate the snake moved outside goes back to its start.
        std::vector<char> is_in(poly.size(), 1);
        for (size_t i = 1; i + 1 < poly.size(); ++i) {
          if (inside(poly[i])) continue;
          if (inside(before[i])) {
            poly[i] = before[i];
          } else {
            is_in[i] = 0;
          }
        }
        is_in_all[k] = std::move(is_in);
      }
      polys[k] = std::move(poly);
    }
  });
  // Centring, chain by chain (centring.h): each inside interior point of a chain's
  // polylines, the connection nodes between its pieces included, climbs the distance in
  // its normal plane within its empty ball, which on a closed surface keeps it inside
  // without a test. Where a cross-section is round and thick its most central point is
  // flat and independent climbs scatter, so the moves are smoothed along the chain
  // (binomial passes, the chain's two ends fixed) and kept within each point's own empty
  // ball: the polyline shifts to the middle without zigzags. Not on an open surface:
  // there the distance to the surface does not bound the solid (a point climbs towards a
  // hole, and out of it).
  if (o.centring_iterations > 0 && inside.closed()) {
    auto distance = [&bvh](const Eigen::Vector3d& p, Eigen::Vector3d* c) {
      return bvh->Closest(p, c, nullptr);
    };
    auto no_test = [](const Eigen::Vector3d&) { return true; };
    ParallelFor(chain_pieces.size(), threads, [&](size_t b, size_t e) {
      for (size_t j = b; j < e; ++j) {
        const auto [first, last] = chain_pieces[j];
        // The chain's points in order: (piece, index); a piece's first point is the
        // previous piece's last (a connection node).
        std::vector<std::pair<size_t, size_t>> at;
        for (size_t k = first; k < last; ++k) {
          if (polys[k].empty()) continue;
          for (size_t i = (k == first ? 0 : 1); i < polys[k].size(); ++i) at.push_back({k, i});
        }
        const size_t n = at.size();
        if (n < 3) continue;
        std::vector<Eigen::Vector3d> snaked(n), move(n, Eigen::Vector3d::Zero());
        std::vector<double> room(n, 0);
        std::vector<char> ok(n, 0);
        for (size_t i = 0; i < n; ++i) snaked[i] = polys[at[i].first][at[i].second];
        for (size_t i = 1; i + 1 < n; ++i) {
          const auto [k, li] = at[i];
          // Interior points the snake left inside; connection nodes tested here.
          ok[i] = li + 1 < polys[k].size() && li < is_in_all[k].size() ? is_in_all[k][li]
                                                                      : inside(snaked[i]);
          if (!ok[i]) continue;
          move[i] = CentreInPlane(distance, no_test, snaked[i], snaked[i + 1] - snaked[i - 1],
                                  -1.0, o.centring_iterations) - snaked[i];
          room[i] = bvh->Closest(snaked[i], nullptr, nullptr);
        }
        for (int pass = 0; pass < kCentringSmoothPasses; ++pass) {
          std::vector<Eigen::Vector3d> m = move;
          for (size_t i = 1; i + 1 < n; ++i) m[i] = 0.25 * move[i - 1] + 0.5 * move[i] + 0.25 * move[i + 1];
          move.swap(m);
        }
        for (size_t i = 1; i + 1 < n; ++i) {
          if (!ok[i]) continue;
          const double len = move[i].norm();
          const double cap = 0.9 * room[i];
          const Eigen::Vector3d x =
              snaked[i] + (len > cap ? Eigen::Vector3d(move[i] * (cap / len)) : move[i]);
          const auto [k, li] = at[i];
          polys[k][li] = x;
          if (li + 1 == polys[k].size() && k + 1 < last && !polys[k + 1].empty()) {
            polys[k + 1][0] = x;  // the connection node, shared with the next piece
          }
        }
      }
    });
    // Connection nodes follow their polylines (ends and joints were fixed), their radius
    // the distance at the new place.
    for (size_t k = 0; k < pieces.size(); ++k) {
      if (polys[k].empty()) continue;
      for (const auto& [node, x] : {std::pair{edges[k].a, polys[k].front()},
                                    std::pair{edges[k].b, polys[k].back()}}) {
        if (sk.nodes[node].position == x) continue;
        sk.nodes[node].position = x;
        sk.nodes[node].radius = bvh->Closest(x, nullptr, nullptr);
      }
    }
  }
  ParallelFor(pieces.size(), threads, [&](size_t b, size_t e) {
    for (size_t k = b; k < e; ++k) {
      const std::vector<int>& piece = pieces[k];
      std::vector<Eigen::Vector3d> poly = std::move(polys[k]);
      // Every point of the polyline inside the mesh: resample at inside_spacing and push
      // outside points back in along the surface normal (closest point minus the outward
      // direction times a quarter of the smaller end radius, halved until inside).
      {
        const double step = o.inside_spacing * diag;
        const double depth = 0.25 * std::min(crad[piece.front()], crad[piece.back()]);
        // Moves *x inside; when the normal push fails, onto `fallback` (an inside point).
        auto push_inside = [&](Eigen::Vector3d* x, const Eigen::Vector3d& fallback) {
          if (inside(*x)) return false;
          ++pushed;
          const Eigen::Vector3d c = closest_point(*x);
          Eigen::Vector3d out = *x - c;
          if (out.norm() > 0) {
            out.normalize();
            for (double d = depth; d > 1e-6 * diag; d *= 0.5) {
              const Eigen::Vector3d q = c - out * d;
              if (inside(q)) {
                *x = q;
                return true;
              }
            }
          }
          *x = fallback;
          return true;
        };
        // Passes until the polyline, sampled as the quality measures sample it (every
        // `step` along each segment), is inside. Bounded: 64 passes, and none once this
        // polyline's pushes exceed 4x its first resampling's points, or the polyline 16x
        // them (a link through a region the inside test rejects almost everywhere, as in
        // a sheet-like open CAD surface, cannot be brought in by local pushes).
        size_t first_size = 0, pushes = 0;
        for (int pass = 0; pass < 64; ++pass) {
          std::vector<Eigen::Vector3d> dense{poly.front()};
          for (size_t i = 0; i + 1 < poly.size(); ++i) {
            const double len = (poly[i + 1] - poly[i]).norm();
            const int n = std::clamp(static_cast<int>(std::ceil(len / step)), 1, 1000);
            for (int j = 1; j <= n; ++j) dense.push_back(poly[i] + (poly[i + 1] - poly[i]) * (double(j) / n));
          }
          if (first_size == 0) first_size = dense.size();
          if (dense.size() > 16 * first_size || pushes > 4 * first_size) break;
          bool any = false;
          for (size_t i = 1; i + 1 < dense.size(); ++i) {
            const bool moved = push_inside(&dense[i], dense[i - 1]);
            any |= moved;
            pushes += moved;
          }
          if (!any) break;
          poly = std::move(dense);
        }
      }
      snake_points += static_cast<int>(poly.size());
      edges[k].polyline = std::move(poly);
    }
  });
  st.pushed_inside = pushed.load();
  st.snake_points = snake_points.load();
  sk.edges = std::move(edges);
  if (sk.nodes.empty()) {  // a single cluster
    for (int c = 0; c < nc; ++c)
      if (alive[c]) add_node(c);
  }
  AssignNodeTypes(&sk);
  snake_timer.Stop(&st.snake_seconds, &st.snake_cpu);
  st.total_seconds = Wall() - total_wall0;
  st.total_cpu = (threaded ? ProcessCpu() : ThreadCpu()) - total_cpu0;
  absl::Status s = ReportProgress(progress, 1.0, "rbf skeleton: done");
  if (!s.ok()) return s;
  return sk;
}

absl::StatusOr<Skeleton> ExtractRbfSkeleton(const mesh::TriangleMesh& mesh,
                                            const RbfSkeletonOptions& options,
                                            const ProgressFn& progress,
                                            RbfSkeletonStats* stats_out) {
  absl::Status valid = mesh::Validate(mesh);
  if (!valid.ok()) return valid;
  absl::Status ov = ValidateOptions(options);
  if (!ov.ok()) return ov;
  absl::Status p0 = ReportProgress(progress, 0.0, "rbf skeleton: fit");
  if (!p0.ok()) return p0;
  const double wall0 = Wall();
  const double cpu0 = ThreadCpu();
  const double pcpu0 = ProcessCpu();
  // The whole extraction runs on the mesh turned into its principal axes (skewness signs)
  // and the skeleton is turned back: the fit's 2x2x2 frame, the voxel thinning of centres
  // and seeds and every spacing relative to the bounding box then turn with the model.
  mesh::TriangleMesh turned;
  Eigen::Matrix3d rotation = Eigen::Matrix3d::Identity();
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  const mesh::TriangleMesh* work = &mesh;
  if (options.principal_frame) {
    absl::StatusOr<mesh::PrincipalFrame> frame =
        mesh::SurfacePrincipalFrame(mesh, mesh::AxisSigns::kSkewness);
    if (frame.ok()) {
      for (int i = 0; i < 3; ++i) {
        centroid[i] = frame->centroid[i];
        for (int j = 0; j < 3; ++j) rotation(i, j) = frame->rotation[3 * i + j];
      }
      turned = mesh;
      for (mesh::Vec3& v : turned.vertices) {
        const Eigen::Vector3d q =
            rotation * (Eigen::Vector3d(v[0], v[1], v[2]) - centroid) + centroid;
        v = {static_cast<float>(q[0]), static_cast<float>(q[1]), static_cast<float>(q[2])};
      }
      work = &turned;
    }
  }
  // The fit's off-surface constraints step along the normals: an inside-out surface is
  // turned around first (the skeleton does not depend on the winding).
  if (mesh::SignedVolume(*work) < 0) {
    if (work != &turned) turned = mesh;
    mesh::OrientOutward(&turned);
    work = &turned;
  }
  const mesh::TriangleMesh& m = *work;
  implicit::RbfOptions rbf = options.rbf;
  if (options.centres_per_sqrt_vertex > 0) {
    std::vector<char> used(m.vertices.size(), 0);
    for (const mesh::Face& face : m.faces)
      for (uint32_t v : face) used[v] = 1;
    const double v = static_cast<double>(std::count(used.begin(), used.end(), 1));
    const size_t budget = std::max<size_t>(
        16, static_cast<size_t>(std::ceil(options.centres_per_sqrt_vertex * std::sqrt(v))));
    rbf.max_vertices = rbf.max_vertices > 0 ? std::min(rbf.max_vertices, budget) : budget;
  }
  absl::StatusOr<implicit::RbfImplicit> f = implicit::FitRbf(m, rbf);
  // A dense fit that does not reproduce its own constraints (FitRbf's FailedPrecondition)
  // meets walls thinner than the normal offset between its centres: plates, blades, soups
  // of open parts, common in CAD catalogues (139 of the 395 furniture models). The
  // partition of unity's local fits on more centres resolve them (BENCHMARKS.md).
  bool pu_fallback = false;
  if (!f.ok() && absl::IsFailedPrecondition(f.status()) &&
      rbf.solver == implicit::RbfSolver::kDense && options.pu_fallback_vertices > 0) {
    implicit::RbfOptions pu = rbf;
    pu.solver = implicit::RbfSolver::kPartitionOfUnity;
    pu.max_vertices = options.pu_fallback_vertices;
    absl::StatusOr<implicit::RbfImplicit> g = implicit::FitRbf(m, pu);
    if (g.ok()) {
      f = std::move(g);
      pu_fallback = true;
    } else {
      return absl::Status(g.status().code(),
                          absl::StrCat("rbf skeleton: ", f.status().message(),
                                       "; the partition-of-unity fit failed too: ", g.status().message()));
    }
  }
  if (!f.ok()) return f.status();
  RbfSkeletonStats local;
  RbfSkeletonStats& st = stats_out != nullptr ? *stats_out : local;
  const double fit_wall = Wall() - wall0;
  const double fit_cpu = ResolveThreads(options.rbf.threads) > 1 ? ProcessCpu() - pcpu0 : ThreadCpu() - cpu0;
  absl::Status p1 = ReportProgress(progress, 0.2, "rbf skeleton: fit");
  if (!p1.ok()) return p1;
  absl::StatusOr<Skeleton> sk = ExtractRbfSkeletonWithImplicit(m, *f, options, progress, &st);
  if (sk.ok() && work != &mesh) {
    const Eigen::Matrix3d back = rotation.transpose();
    for (SkeletonNode& n : sk->nodes) n.position = back * (n.position - centroid) + centroid;
    for (SkeletonEdge& e : sk->edges)
      for (Eigen::Vector3d& p : e.polyline) p = back * (p - centroid) + centroid;
  }
  st.fit_seconds = fit_wall;
  st.fit_cpu = fit_cpu;
  st.pu_fallback = pu_fallback;
  st.total_seconds += fit_wall;
  st.total_cpu += fit_cpu;
  return sk;
}

}  // namespace lightbone::skeleton
