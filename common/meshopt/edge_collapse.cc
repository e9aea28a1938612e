#include "common/meshopt/edge_collapse.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <memory>
#include <string>
#include <thread>
#include <utility>
#include <vector>

#include "absl/strings/str_cat.h"

namespace lightbone::meshopt::internal {
namespace {

inline Vec3d Sub(const Vec3d& a, const Vec3d& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
inline Vec3d Cross(const Vec3d& a, const Vec3d& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
inline double Dot(const Vec3d& a, const Vec3d& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }

// Spreads the low 21 bits of x to every third bit.
inline uint64_t Spread3(uint64_t x) {
  x &= 0x1FFFFF;
  x = (x | x << 32) & 0x1F00000000FFFFull;
  x = (x | x << 16) & 0x1F0000FF0000FFull;
  x = (x | x << 8) & 0x100F00F00F00F00Full;
  x = (x | x << 4) & 0x10C30C30C30C30C3ull;
  x = (x | x << 2) & 0x1249249249249249ull;
  return x;
}

// The vertices in Morton (Z-curve) order of their positions in the bounding box.
std::vector<uint32_t> MortonOrder(const mesh::TriangleMesh& mesh) {
  const size_t n = mesh.vertices.size();
  float lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  for (size_t i = 0; i < n; ++i) {
    for (int d = 0; d < 3; ++d) {
      const float x = mesh.vertices[i][d];
      if (i == 0 || x < lo[d]) lo[d] = x;
      if (i == 0 || x > hi[d]) hi[d] = x;
    }
  }
  std::vector<std::pair<uint64_t, uint32_t>> key(n);
  for (size_t i = 0; i < n; ++i) {
    uint64_t k = 0;
    for (int d = 0; d < 3; ++d) {
      const double ext = static_cast<double>(hi[d]) - lo[d];
      double t = ext > 0 ? (mesh.vertices[i][d] - lo[d]) / ext : 0.0;
      t = t >= 0 ? std::min(t, 1.0) : 0.0;  // also maps NaN to 0
      k |= Spread3(static_cast<uint64_t>(t * 2097151.0)) << (2 - d);
    }
    key[i] = {k, static_cast<uint32_t>(i)};
  }
  std::sort(key.begin(), key.end());
  std::vector<uint32_t> order(n);
  for (size_t i = 0; i < n; ++i) order[i] = key[i].second;
  return order;
}


}  // namespace

absl::Status EdgeCollapser::Init(const mesh::TriangleMesh& mesh, const CollapseOptions& options) {
  options_ = options;
  const size_t n = mesh.vertices.size();
  // Internal numbering: vertices along a Morton curve, faces by their first vertex there,
  // so the vertices and faces of a neighbourhood share cache lines whatever the input's
  // order (1.6x faster on a subdivided mesh, whose new vertices are scattered).
  order_ = MortonOrder(mesh);
  rank_.resize(n);
  for (uint32_t i = 0; i < n; ++i) rank_[order_[i]] = i;
  vert_.assign(n, Vertex{});
  for (size_t i = 0; i < n; ++i) {
    const mesh::Vec3& p = mesh.vertices[order_[i]];
    vert_[i].p = {p[0], p[1], p[2]};
  }
  stamp_.assign(n, 0);
  {
    // Counting sort of the faces by their smallest internal vertex.
    std::vector<uint32_t> start(n + 1, 0);
    size_t kept = 0;
    for (const mesh::Face& f : mesh.faces) {
      if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
      ++start[std::min({rank_[f[0]], rank_[f[1]], rank_[f[2]]}) + 1];
      ++kept;
    }
    for (size_t i = 0; i < n; ++i) start[i + 1] += start[i];
    faces_.resize(kept);
    face_order_.resize(kept);
    for (uint32_t fi = 0; fi < mesh.faces.size(); ++fi) {
      const mesh::Face& f = mesh.faces[fi];
      if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
      const mesh::Face t = {rank_[f[0]], rank_[f[1]], rank_[f[2]]};
      const uint32_t at = start[std::min({t[0], t[1], t[2]})]++;
      faces_[at] = {t, {kNone, kNone, kNone}};
      face_order_[at] = fi;
    }
  }
  live_faces_ = faces_.size();
  dead_.assign(faces_.size(), 0);
  // Corner lists, threaded through the faces (built backwards so each list runs in face
  // order).
  for (uint32_t fi = static_cast<uint32_t>(faces_.size()); fi-- > 0;) {
    FaceRec& f = faces_[fi];
    for (int k = 0; k < 3; ++k) {
      Vertex& v = vert_[f.v[k]];
      f.next[k] = v.head;
      v.head = 3 * fi + k;
      ++v.valence;
    }
  }
  for (size_t v = 0; v < n; ++v) {
    vert_[v].alive = vert_[v].valence > 0;
    if (!vert_[v].alive) stamp_[v] = kDeadStamp;
  }
  mark_.assign(n, 0);
  tag_ = 0;

  // Per vertex: the quadric of its faces' planes, its edges, and whether it is on a
  // boundary or non-manifold. Vertex by vertex, so that ranges of vertices go to threads;
  // each face's plane is computed alike by its three vertices, and a vertex's list runs in
  // face order, so every quadric is the same sum, in the same order, whatever the threads.
  //
  // Face planes, each with weight 1 as in Garland-Heckbert (and CGAL's GH plane policies):
  // measured on an 832 k-face mesh this gives a lower Hausdorff error at 10 % and 1 % than
  // area weighting (0.018 % vs 0.027 %, 0.218 % vs 0.237 % of the diagonal), which
  // favours large flat triangles over small detailed ones.
  // Edges are counted from the faces around each vertex: boundary edge = 1 face,
  // non-manifold = 3+.
  // Threads for these passes: as many as the simplification may use, 50 k vertices each
  // at least (below that, starting them costs more than they save).
  const int threads = static_cast<int>(std::min<size_t>(
      static_cast<size_t>(std::clamp(options_.threads, 1, 255)), std::max<size_t>(1, n / 50000)));
  auto in_parallel = [threads](size_t count, const auto& fn) {
    auto range = [&](int t, int k) { return static_cast<uint32_t>(count * (t + k) / threads); };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) {
      pool.emplace_back([&, t] { fn(t, range(t, 0), range(t, 1)); });
    }
    fn(0, range(0, 0), range(0, 1));
    for (std::thread& th : pool) th.join();
  };
  // The unit plane of each face (NaN: degenerate), computed once.
  BigVector<std::array<double, 4>> planes(faces_.size());
  in_parallel(faces_.size(), [&](int, uint32_t begin, uint32_t end) {
    for (uint32_t fi = begin; fi < end; ++fi) {
      const mesh::Face& f = faces_[fi].v;
      const Vec3d& p0 = vert_[f[0]].p;
      const Vec3d nrm = Cross(Sub(vert_[f[1]].p, p0), Sub(vert_[f[2]].p, p0));
      const double len = std::sqrt(Dot(nrm, nrm));
      if (!(len > 0)) {
        planes[fi][0] = std::numeric_limits<double>::quiet_NaN();
        continue;
      }
      const Vec3d u = {nrm[0] / len, nrm[1] / len, nrm[2] / len};
      planes[fi] = {u[0], u[1], u[2], -Dot(u, p0)};
    }
  });
  auto per_vertex = [&](uint32_t begin, uint32_t end,
                        BigVector<std::pair<uint32_t, uint32_t>>* edges) {
    std::vector<uint32_t> mark(n, 0), slot(n, 0);
    std::vector<std::pair<uint32_t, uint32_t>> local;  // (neighbour, faces on the edge)
    uint32_t tag = 0;
    for (uint32_t v = begin; v < end; ++v) {
      Vertex& vv = vert_[v];
      if (!vv.alive) continue;
      ++tag;
      local.clear();
      for (uint32_t c = vv.head; c != kNone; c = faces_[c / 3].next[c % 3]) {
        const mesh::Face& f = faces_[c / 3].v;
        const std::array<double, 4>& plane = planes[c / 3];
        if (!std::isnan(plane[0])) vv.q.AddPlane(plane[0], plane[1], plane[2], plane[3], 1.0);
        for (uint32_t w : f) {
          if (w == v) continue;
          if (mark[w] != tag) {
            mark[w] = tag;
            slot[w] = static_cast<uint32_t>(local.size());
            local.push_back({w, 0});
          }
          ++local[slot[w]].second;
        }
      }
      int boundary_edges = 0;
      for (const auto& [w, c] : local) {
        if (c == 1) {
          ++boundary_edges;
          vv.boundary = 1;
        } else if (c > 2) {
          vv.locked = 1;
        }
        if (w > v) edges->push_back({v, w});
      }
      // More than two boundary edges at a vertex: several fans meet there (non-manifold).
      if (boundary_edges > 2) vv.locked = 1;
    }
  };
  edges_.clear();
  if (threads == 1) {
    edges_.reserve(faces_.size() * 3 / 2 + 16);
    per_vertex(0, static_cast<uint32_t>(n), &edges_);
  } else {
    std::vector<BigVector<std::pair<uint32_t, uint32_t>>> parts(threads);
    for (auto& part : parts) part.reserve(faces_.size() * 3 / 2 / threads + 1024);
    in_parallel(n, [&](int t, uint32_t begin, uint32_t end) { per_vertex(begin, end, &parts[t]); });
    size_t total = 0;
    for (const auto& part : parts) total += part.size();
    edges_.reserve(total);
    for (const auto& part : parts) edges_.insert(edges_.end(), part.begin(), part.end());
  }
  BigVector<std::array<double, 4>>().swap(planes);
  bool any_boundary = false;
  for (size_t v = 0; v < n && !any_boundary; ++v) any_boundary = vert_[v].boundary != 0;
  // Boundary constraint planes (Garland-Heckbert sec. 5.1) or locks.
  for (uint32_t fi = 0; any_boundary && fi < faces_.size(); ++fi) {
    const mesh::Face& f = faces_[fi].v;
    for (int k = 0; k < 3; ++k) {
      const uint32_t a = f[k], b = f[(k + 1) % 3];
      if (!vert_[a].boundary || !vert_[b].boundary) continue;
      // Is a-b on one face only?
      int count = 0;
      for (uint32_t c = vert_[a].head; c != kNone; c = faces_[c / 3].next[c % 3]) {
        if (Has(faces_[c / 3].v, b)) ++count;
      }
      if (count != 1) continue;
      if (options_.keep_boundary) {
        vert_[a].locked = vert_[b].locked = 1;
        continue;
      }
      const Vec3d& pa = vert_[a].p;
      const Vec3d e = Sub(vert_[b].p, pa);
      const Vec3d fn = Cross(e, Sub(vert_[f[(k + 2) % 3]].p, pa));
      Vec3d m = Cross(e, fn);
      const double len = std::sqrt(Dot(m, m));
      if (!(len > 0)) continue;
      m = {m[0] / len, m[1] / len, m[2] / len};
      Quadric q;
      q.AddPlane(m[0], m[1], m[2], -Dot(m, pa), options_.boundary_weight);
      vert_[a].q += q;
      vert_[b].q += q;
    }
  }

  return absl::OkStatus();
}

template <class Keep>
void EdgeCollapser::Fill(Worker* w, const BigVector<std::pair<uint32_t, uint32_t>>& edges,
                         Keep keep) {
  w->buckets.assign(kBuckets, {});
  w->current = 0;
  // The first entries, placed bucket by bucket (sized once, no regrowth).
  BigVector<Entry> first;
  first.reserve(edges.size());
  std::vector<uint32_t> count(kBuckets, 0);
  for (const auto& [a, b] : edges) {
    if (!keep(a, b)) continue;
    uint32_t u, v;
    Vec3d p;
    double cost;
    if (!Plan(a, b, &u, &v, &p, &cost)) continue;
    const Entry e{static_cast<float>(std::max(cost, 0.0)), a, b, stamp_[a] + stamp_[b]};
    ++count[BucketOf(*w, e)];
    first.push_back(e);
  }
  for (size_t i = 0; i < kBuckets; ++i) {
    if (count[i] > 0) w->buckets[i].reserve(count[i] + count[i] / 2);
  }
  for (const Entry& e : first) Enqueue(w, e);
}

EdgeCollapser::BigVector<std::pair<uint32_t, uint32_t>> EdgeCollapser::LiveEdges() {
  BigVector<std::pair<uint32_t, uint32_t>> edges;
  edges.reserve(live_faces_ * 3 / 2 + 16);
  for (uint32_t v = 0; v < vert_.size(); ++v) {
    if (!vert_[v].alive) continue;
    ++tag_;
    for (uint32_t c = vert_[v].head; c != kNone; c = faces_[c / 3].next[c % 3]) {
      for (uint32_t w : faces_[c / 3].v) {
        if (w <= v || mark_[w] == tag_) continue;
        mark_[w] = tag_;
        edges.push_back({v, w});
      }
    }
  }
  return edges;
}

bool EdgeCollapser::Plan(uint32_t a, uint32_t b, uint32_t* removed, uint32_t* kept,
                         Vec3d* position, double* cost) const {
  const Vertex& va = vert_[a];
  const Vertex& vb = vert_[b];
  if (va.frozen | vb.frozen) return false;
  const bool la = va.locked, lb = vb.locked;
  if (la && lb) return false;
  const Quadric q = va.q + vb.q;
  if (la || lb) {
    *kept = la ? a : b;
    *removed = la ? b : a;
    *position = la ? va.p : vb.p;
    *cost = q.Evaluate(*position);
    return true;
  }
  if (options_.half_edge) {
    const double ca = q.Evaluate(vb.p);  // a goes into b
    const double cb = q.Evaluate(va.p);
    if (ca <= cb) {
      *removed = a, *kept = b, *cost = ca;
      *position = vb.p;
    } else {
      *removed = b, *kept = a, *cost = cb;
      *position = va.p;
    }
    return true;
  }
  // The vertex with more faces stays (fewer corners to move).
  if (va.valence >= vb.valence) {
    *kept = a, *removed = b;
  } else {
    *kept = b, *removed = a;
  }
  Vec3d p;
  if (q.Minimize(&p)) {
    *position = p;
    *cost = q.Evaluate(p);
    return true;
  }
  const Vec3d mid = {0.5 * (va.p[0] + vb.p[0]), 0.5 * (va.p[1] + vb.p[1]),
                     0.5 * (va.p[2] + vb.p[2])};
  const double cm = q.Evaluate(mid), ca = q.Evaluate(va.p), cb = q.Evaluate(vb.p);
  if (cm <= ca && cm <= cb) {
    *position = mid, *cost = cm;
  } else if (ca <= cb) {
    *position = va.p, *cost = ca;
  } else {
    *position = vb.p, *cost = cb;
  }
  return true;
}

size_t EdgeCollapser::BucketOf(const Worker& w, const Entry& e) {
  uint32_t bits;
  std::memcpy(&bits, &e.cost, 4);
  return std::max<size_t>(bits >> kBucketShift, w.current);
}

void EdgeCollapser::SkipEmpty(Worker* w) {
  while (w->current < kBuckets && w->buckets[w->current].empty()) {
    std::vector<Entry>().swap(w->buckets[w->current]);  // drained for good: free it
    ++w->current;
  }
}

bool EdgeCollapser::Dequeue(Worker* w, Entry* e) {
  SkipEmpty(w);
  if (w->current == kBuckets) return false;
  PopBack(&w->buckets[w->current], e);
  return true;
}

void EdgeCollapser::PopBack(std::vector<Entry>* bucket_ptr, Entry* e) const {
  std::vector<Entry>& bucket = *bucket_ptr;
  *e = bucket.back();
  bucket.pop_back();
  // Entries leave a bucket from its back: warm the caches for those a few pops ahead (the
  // collapses jump across the mesh in cost order, so most of their time is memory
  // latency). Nine in ten entries are stale by the time they leave (an endpoint changed
  // since), so first the stamps that tell them apart, then, for current entries only, the
  // two vertex records, and last, once those have arrived, the first face of each.
  const size_t size = bucket.size();
  if (size >= kPrefetchStamp) {
    const Entry& ahead = bucket[size - kPrefetchStamp];
    __builtin_prefetch(&stamp_[ahead.a]);
    __builtin_prefetch(&stamp_[ahead.b]);
  }
  if (size >= kPrefetchFar) {
    const Entry& far = bucket[size - kPrefetchFar];
    if (Current(far)) {
      for (uint32_t w : {far.a, far.b}) {
        const char* line = reinterpret_cast<const char*>(&vert_[w]);
        __builtin_prefetch(line);
        __builtin_prefetch(line + 64);
      }
    }
  }
  if (size >= kPrefetchNear) {
    const Entry& near = bucket[size - kPrefetchNear];
    if (Current(near)) {
      for (uint32_t w : {near.a, near.b}) {
        const uint32_t c = vert_[w].head;
        if (c != kNone) __builtin_prefetch(&faces_[c / 3]);
      }
    }
  }
}

void EdgeCollapser::Push(Worker* w, uint32_t a, uint32_t b) {
  uint32_t u, v;
  Vec3d p;
  double cost;
  if (!Plan(a, b, &u, &v, &p, &cost)) return;
  Enqueue(w, {static_cast<float>(std::max(cost, 0.0)), a, b, stamp_[a] + stamp_[b]});
}

void EdgeCollapser::Unlink(uint32_t w, uint32_t f) {
  uint32_t* link = &vert_[w].head;
  while (*link != kNone) {
    const uint32_t c = *link;
    if (c / 3 == f) {
      *link = faces_[f].next[c % 3];
      --vert_[w].valence;
      return;
    }
    link = &faces_[c / 3].next[c % 3];
  }
}

bool EdgeCollapser::Collapse(Worker* wk, uint32_t u, uint32_t v, const Vec3d& p,
                             const Hook& hook) {
  CollapseStats* stats = &wk->stats;
  // Apexes of the faces on edge u-v.
  uint32_t opp[2], gone[2];
  int nopp = 0;
  for (uint32_t c = vert_[u].head; c != kNone; c = faces_[c / 3].next[c % 3]) {
    const mesh::Face& f = faces_[c / 3].v;
    if (!Has(f, v)) continue;
    if (nopp == 2) {
      ++stats->rejected_topology;
      return false;
    }
    gone[nopp] = c / 3;
    opp[nopp++] = f[0] != u && f[0] != v ? f[0] : (f[1] != u && f[1] != v ? f[1] : f[2]);
  }
  if (nopp == 0) return false;  // no such edge any more
  Vertex& vu = vert_[u];
  Vertex& vv = vert_[v];
  if (nopp == 1) {
    // Boundary edge: only without keep_boundary; never empty a vertex or a lone triangle.
    if (vu.valence == 1 && vv.valence == 1) {
      ++stats->rejected_topology;
      return false;
    }
  } else if (vu.boundary && vv.boundary) {
    ++stats->rejected_topology;  // interior edge between two boundary vertices: pinch
    return false;
  }
  for (int i = 0; i < nopp; ++i) {
    const Vertex& o = vert_[opp[i]];
    if (o.valence <= 1 || (o.valence <= 3 && !o.boundary)) {
      ++stats->rejected_topology;
      return false;
    }
  }
  // Link condition. (The ring's vertex records are fetched here: the flip test reads
  // their positions and the re-queueing their quadrics.)
  ++wk->tag;
  for (uint32_t c = vv.head; c != kNone; c = faces_[c / 3].next[c % 3]) {
    for (uint32_t w : faces_[c / 3].v) {
      mark_[w] = wk->tag;
      const char* line = reinterpret_cast<const char*>(&vert_[w]);
      __builtin_prefetch(line);
      __builtin_prefetch(line + 64);
    }
  }
  for (uint32_t c = vu.head; c != kNone; c = faces_[c / 3].next[c % 3]) {
    const mesh::Face& f = faces_[c / 3].v;
    if (Has(f, v)) continue;
    for (uint32_t w : f) {
      if (w == u || mark_[w] != wk->tag) continue;
      if (w == opp[0] || (nopp == 2 && w == opp[1])) continue;
      ++stats->rejected_topology;
      return false;
    }
  }
  // Orientation: no face around the edge may turn by 90 degrees or more or degenerate.
  auto turns = [&](uint32_t moved, uint32_t other) {
    const Vec3d& from = vert_[moved].p;
    for (uint32_t c = vert_[moved].head; c != kNone; c = faces_[c / 3].next[c % 3]) {
      const mesh::Face& f = faces_[c / 3].v;
      if (Has(f, other)) continue;
      const int k = c % 3;
      const Vec3d& b = vert_[f[(k + 1) % 3]].p;
      const Vec3d& d = vert_[f[(k + 2) % 3]].p;
      const Vec3d n0 = Cross(Sub(b, from), Sub(d, from));
      const Vec3d n1 = Cross(Sub(b, p), Sub(d, p));
      const double dot = Dot(n0, n1);
      if (!(dot > 1e-12 * std::sqrt(Dot(n0, n0) * Dot(n1, n1))) || !(Dot(n1, n1) > 0)) return true;
    }
    return false;
  };
  if (turns(u, v) || (!options_.half_edge && turns(v, u))) {
    ++stats->rejected_flip;
    return false;
  }
  if (hook) hook(order_[u], order_[v]);
  // Apply: the faces on the edge die (leaving the lists of v and the apexes; u's list goes
  // whole), u's other corners move to v.
  for (int i = 0; i < nopp; ++i) {
    dead_[gone[i]] = 1;
    ++wk->removed;
    Unlink(v, gone[i]);
    Unlink(opp[i], gone[i]);
  }
  for (uint32_t c = vu.head; c != kNone;) {
    FaceRec& f = faces_[c / 3];
    const int k = c % 3;
    const uint32_t next = f.next[k];
    if (!dead_[c / 3]) {
      f.v[k] = v;
      f.next[k] = vv.head;
      vv.head = c;
      ++vv.valence;
    }
    c = next;
  }
  vu.head = kNone;
  vu.valence = 0;
  vu.alive = 0;
  stamp_[u] = kDeadStamp;
  vv.q += vu.q;
  vv.p = p;
  vv.boundary |= vu.boundary;
  ++stamp_[v];
  ++stats->collapses;
  // Every edge around v has a new cost: queue them again (older entries are now stale).
  ++wk->tag;
  mark_[v] = wk->tag;
  for (uint32_t c = vv.head; c != kNone; c = faces_[c / 3].next[c % 3]) {
    for (uint32_t w : faces_[c / 3].v) {
      if (mark_[w] == wk->tag) continue;
      mark_[w] = wk->tag;
      Push(wk, v, w);
    }
  }
  return true;
}

void EdgeCollapser::Process(Worker* w, const Entry& e, double max_error, const Hook& hook) {
  if (!Current(e)) return;  // an endpoint went or changed since: a newer entry exists
  uint32_t u, v;
  Vec3d p;
  double cost;
  if (!Plan(e.a, e.b, &u, &v, &p, &cost)) return;
  const Quadric q = vert_[u].q + vert_[v].q;
  const double err = q.weight > 0 ? std::sqrt(std::max(cost, 0.0) / q.weight) : 0.0;
  if (max_error > 0 && err > max_error) return;
  if (Collapse(w, u, v, p, hook)) w->stats.max_error = std::max(w->stats.max_error, err);
}

namespace {

void Merge(const CollapseStats& from, CollapseStats* into) {
  into->collapses += from.collapses;
  into->rejected_topology += from.rejected_topology;
  into->rejected_flip += from.rejected_flip;
  into->max_error = std::max(into->max_error, from.max_error);
}

}  // namespace

absl::Status EdgeCollapser::Run(size_t target_faces, double max_error, const ProgressFn& progress,
                                const Hook& hook, CollapseStats* stats, const char* stage) {
  const size_t start = live_faces_;
  const int threads = static_cast<int>(std::min<size_t>(
      {static_cast<size_t>(std::max(options_.threads, 1)), size_t{255},
       std::max<size_t>(1, live_faces_ / std::max<size_t>(1, options_.min_faces_per_thread))}));
  bool fresh = true;  // no collapse done yet: Init()'s edge list is current
  if (!hook && threads > 1 && live_faces_ > target_faces) {
    absl::Status s = RunSlabs(threads, start, target_faces, max_error, progress, stage, stats);
    if (!s.ok()) return s;
    stats->threads = threads;
    fresh = live_faces_ == start;
  }
  Worker w;
  w.tag = tag_;
  if (fresh) {
    Fill(&w, edges_, [](uint32_t, uint32_t) { return true; });
  } else {
    Fill(&w, LiveEdges(), [](uint32_t, uint32_t) { return true; });
  }
  BigVector<std::pair<uint32_t, uint32_t>>().swap(edges_);
  absl::Status s = RunSerial(&w, start, target_faces, max_error, progress, hook, stage);
  tag_ = w.tag;
  live_faces_ -= w.removed;
  Merge(w.stats, stats);
  stats->reached_target = live_faces_ <= target_faces;
  return s;
}

absl::Status EdgeCollapser::RunSerial(Worker* w, size_t start, size_t target_faces,
                                      double max_error, const ProgressFn& progress,
                                      const Hook& hook, const char* stage) {
  size_t steps = 0;
  Entry e;
  while (live_faces_ - w->removed > target_faces) {
    if ((++steps & 8191) == 0 && progress) {
      const double total = static_cast<double>(start - std::min(start, target_faces));
      const double done = static_cast<double>(start - (live_faces_ - w->removed));
      absl::Status s = ReportProgress(progress, total > 0 ? std::min(1.0, done / total) : 1.0,
                                      stage);
      if (!s.ok()) return s;
    }
    if (!Dequeue(w, &e)) break;
    Process(w, e, max_error, hook);
  }
  return absl::OkStatus();
}

absl::Status EdgeCollapser::RunSlabs(int threads, size_t start, size_t target_faces,
                                     double max_error, const ProgressFn& progress,
                                     const char* stage, CollapseStats* stats) {
  const uint32_t n = static_cast<uint32_t>(vert_.size());
  // Slabs across the longest axis of the box, with equal numbers of vertices: flat cuts,
  // so the strip along them is short.
  double lo[3] = {0, 0, 0}, hi[3] = {0, 0, 0};
  bool any = false;
  for (uint32_t v = 0; v < n; ++v) {
    if (!vert_[v].alive) continue;
    for (int d = 0; d < 3; ++d) {
      const double x = vert_[v].p[d];
      if (!any || x < lo[d]) lo[d] = x;
      if (!any || x > hi[d]) hi[d] = x;
    }
    any = true;
  }
  int axis = 0;
  for (int d = 1; d < 3; ++d) {
    if (hi[d] - lo[d] > hi[axis] - lo[axis]) axis = d;
  }
  std::vector<double> coord;
  coord.reserve(n);
  for (uint32_t v = 0; v < n; ++v) {
    if (vert_[v].alive) coord.push_back(vert_[v].p[axis]);
  }
  std::vector<double> cuts;
  for (int t = 1; t < threads; ++t) {
    auto at = coord.begin() + static_cast<std::ptrdiff_t>(coord.size() * t / threads);
    std::nth_element(coord.begin(), at, coord.end());
    cuts.push_back(*at);
  }
  std::vector<uint8_t> owner(n, 0);
  for (uint32_t v = 0; v < n; ++v) {
    owner[v] = static_cast<uint8_t>(std::upper_bound(cuts.begin(), cuts.end(), vert_[v].p[axis]) -
                                    cuts.begin());
  }
  // A vertex sharing a face with another slab's vertex is frozen: then a collapse on a
  // slab (both endpoints unfrozen) reads and writes vertices and faces of that slab only.
  for (uint32_t f = 0; f < faces_.size(); ++f) {
    if (dead_[f]) continue;
    const mesh::Face& t = faces_[f].v;
    if (owner[t[0]] != owner[t[1]] || owner[t[0]] != owner[t[2]]) {
      for (uint32_t v : t) vert_[v].frozen = 1;
    }
  }
  size_t strip = 0;  // faces touching a frozen vertex
  for (uint32_t f = 0; f < faces_.size(); ++f) {
    if (dead_[f]) continue;
    const mesh::Face& t = faces_[f].v;
    if (vert_[t[0]].frozen | vert_[t[1]].frozen | vert_[t[2]].frozen) ++strip;
  }
  auto thaw = [&] {
    for (Vertex& v : vert_) v.frozen = 0;
  };
  // The slabs stop once they have removed their share of the faces: the strip's share
  // (twice it, for the collapses its frozen vertices delay around it) is left to the
  // serial phase.
  size_t budget = std::numeric_limits<size_t>::max();
  if (target_faces > 0) {
    const size_t remove = live_faces_ - target_faces;
    const double ratio = static_cast<double>(remove) / static_cast<double>(live_faces_);
    const size_t reserve = static_cast<size_t>(2.0 * ratio * static_cast<double>(strip));
    if (reserve >= remove) {
      thaw();
      return absl::OkStatus();
    }
    budget = remove - reserve;
  }
  // The threads advance bucket by bucket in lockstep (each drains its own part of the
  // lowest non-empty bucket of any thread, then all meet), so every slab is simplified to
  // the same error level, as by one greedy queue, and the result does not depend on how
  // the threads are scheduled. Per round each thread publishes its next bucket, the faces
  // it removed and (thread 0) whether progress asked to stop; double-buffered, so a thread
  // entering the next round does not overwrite what a slower one still reads.
  struct alignas(64) Slot {
    size_t next = 0;
    size_t removed = 0;
    bool cancel = false;
  };
  std::vector<Slot> slots(2 * static_cast<size_t>(threads));
  std::atomic<int> arrived{0};
  std::atomic<uint64_t> generation{0};
  auto meet = [&] {
    const uint64_t gen = generation.load(std::memory_order_acquire);
    if (arrived.fetch_add(1, std::memory_order_acq_rel) + 1 == threads) {
      arrived.store(0, std::memory_order_relaxed);
      generation.store(gen + 1, std::memory_order_release);
      return;
    }
    for (int spin = 0; generation.load(std::memory_order_acquire) == gen; ++spin) {
      if (spin > 256) std::this_thread::yield();
    }
  };
  absl::Status status;  // written by thread 0 only
  std::vector<Worker> workers(threads);
  auto work = [&](int t) {
    Worker& w = workers[t];
    w.tag = tag_;
    Fill(&w, edges_, [&](uint32_t a, uint32_t b) {
      return owner[a] == t && !vert_[a].frozen && !vert_[b].frozen;
    });
    for (size_t round = 0;; ++round) {
      SkipEmpty(&w);
      Slot& mine = slots[(round & 1) * threads + t];
      mine.next = w.current;
      mine.removed = w.removed;
      meet();
      size_t bucket = kBuckets, removed = 0;
      bool cancel = false;
      for (int o = 0; o < threads; ++o) {
        const Slot& s = slots[(round & 1) * threads + o];
        bucket = std::min(bucket, s.next);
        removed += s.removed;
        cancel |= s.cancel;
      }
      if (bucket == kBuckets || removed >= budget || cancel) break;
      if (t == 0 && progress && (round & 63) == 0) {
        const double total = static_cast<double>(start - std::min(start, target_faces));
        const double done = static_cast<double>(removed + start - live_faces_);
        status = ReportProgress(progress, total > 0 ? std::min(1.0, done / total) : 1.0, stage);
        slots[((round + 1) & 1) * threads].cancel = !status.ok();
      }
      if (w.current != bucket) continue;  // nothing of this thread's in that bucket
      std::vector<Entry>* entries = &w.buckets[bucket];
      while (!entries->empty()) {
        Entry e;
        PopBack(entries, &e);
        Process(&w, e, max_error, {});
      }
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(threads - 1);
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (std::thread& th : pool) th.join();
  for (Worker& w : workers) {
    live_faces_ -= w.removed;
    tag_ = std::max(tag_, w.tag);
    Merge(w.stats, stats);
  }
  thaw();
  return status;
}

mesh::TriangleMesh EdgeCollapser::Extract(std::vector<uint32_t>* old_to_new) const {
  mesh::TriangleMesh out;
  // Live faces in input order; vertices in input order, numbered densely.
  std::vector<std::pair<uint32_t, uint32_t>> live;  // (input face, internal face)
  live.reserve(live_faces_);
  for (uint32_t f = 0; f < faces_.size(); ++f) {
    if (!dead_[f]) live.push_back({face_order_[f], f});
  }
  std::sort(live.begin(), live.end());
  std::vector<uint32_t> map(vert_.size(), kNone);  // by input vertex
  for (const auto& [input, f] : live) {
    for (uint32_t v : faces_[f].v) map[order_[v]] = 0;
  }
  uint32_t next = 0;
  for (size_t v = 0; v < map.size(); ++v) {
    if (map[v] == kNone) continue;
    map[v] = next++;
    const Vec3d& p = vert_[rank_[v]].p;
    out.vertices.push_back(
        {static_cast<float>(p[0]), static_cast<float>(p[1]), static_cast<float>(p[2])});
  }
  out.faces.reserve(live.size());
  for (const auto& [input, f] : live) {
    const mesh::Face& t = faces_[f].v;
    out.faces.push_back({map[order_[t[0]]], map[order_[t[1]]], map[order_[t[2]]]});
  }
  if (old_to_new != nullptr) *old_to_new = std::move(map);
  return out;
}

}  // namespace lightbone::meshopt::internal
