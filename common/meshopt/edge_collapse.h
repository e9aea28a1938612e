// File: edge_collapse.h
//
// The edge-collapse engine behind Simplify() and EncodeProgressive(): triangles with
// per-vertex corner lists threaded through the faces (no per-vertex allocation),
// Garland-Heckbert quadrics per vertex, and a monotone bucket queue of candidate collapses
// ordered by quadric error (65536 buckets on the float bit pattern of the cost, i.e. costs
// equal to 1 part in 256 share a bucket: O(1) push and pop where a binary heap spent a
// third of the time). Updates are eager, as in Garland-Heckbert and CGAL: after a collapse
// every edge around the surviving vertex is re-planned and queued again, and older entries
// of those edges are recognised as stale on their way out by a per-vertex stamp (a cost
// depends only on the quadrics and positions of its two endpoints, which change only when
// a vertex survives a collapse). An edge refused once returns to the queue when a collapse
// changes one of its endpoints. Each collapse is checked before it is applied:
//  - the link condition (Dey et al. 1999; Hoppe 1996 sec. 3.2): the vertices adjacent to
//    both endpoints are exactly the apexes of the one or two triangles on the edge;
//  - no apex of valence 3 (a tetrahedral corner would fold into two coincident faces);
//  - an interior edge whose endpoints both lie on the boundary is never collapsed (it
//    would pinch the surface into a non-manifold vertex);
//  - no triangle around the edge turns by 90 degrees or more or becomes degenerate.
// So a 2-manifold input (with or without boundary) stays a 2-manifold with the same
// topology. Non-manifold edges/vertices of the input are locked (never move).
//
// Internal to lightbone_meshopt; not part of its public API.
#ifndef LIGHTBONE_COMMON_MESHOPT_EDGE_COLLAPSE_H_
#define LIGHTBONE_COMMON_MESHOPT_EDGE_COLLAPSE_H_

#include <cstddef>
#include <array>
#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/status.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"
#include "common/base/huge_pages.h"
#include "common/meshopt/quadric.h"

namespace lightbone::meshopt::internal {

inline constexpr uint32_t kNone = 0xFFFFFFFFu;

struct CollapseOptions {
  // Half-edge collapses (the surviving vertex keeps its exact position; Hoppe's PM with
  // exact positions) instead of the quadric-optimal position (Garland-Heckbert sec. 4).
  bool half_edge = false;
  // Boundary and non-manifold vertices never move nor disappear. Otherwise boundary edges
  // get perpendicular constraint planes (Garland-Heckbert sec. 5.1) and may collapse.
  bool keep_boundary = true;
  // Weight of each boundary constraint plane (a face's plane has weight 1).
  double boundary_weight = 10.0;
  // Threads for Run() without a hook. With more than one, the mesh is cut into slabs of
  // equal vertex counts; each thread collapses its slab's interior in cost order, the
  // threads kept within a few percent of each other's current cost, and the strip along
  // the cuts (frozen meanwhile) is simplified last, on one thread, with everything else.
  // Collapses on the slabs never touch a common vertex, so the result is a valid greedy
  // simplification; it differs from the one-thread result only near the cuts.
  int threads = 1;
  // Fewer threads when a thread would get fewer faces than this: below it the strip along
  // the cuts and the start-up cost more than the threads save.
  size_t min_faces_per_thread = 100000;
};

struct CollapseStats {
  size_t collapses = 0;
  size_t rejected_topology = 0;  // link condition, valence 3, pinch
  size_t rejected_flip = 0;      // a face would turn over or degenerate
  double max_error = 0;          // largest sqrt(Q/weight) of a collapse done (absolute)
  bool reached_target = false;
  int threads = 1;               // threads the slabs phase ran on (1: none)
};

class EdgeCollapser {
 public:
  // Called before each collapse of `removed` into `kept` is applied; the engine's state
  // (Face(), VertexFaces()) is still the pre-collapse one. Vertex ids are the input
  // mesh's throughout this interface (the engine numbers vertices along a space-filling
  // curve inside, so that neighbours share cache lines).
  using Hook = std::function<void(uint32_t removed, uint32_t kept)>;

  // Copies the mesh (which must pass mesh::Validate) and builds adjacency and quadrics.
  // Faces with a repeated index are dropped.
  absl::Status Init(const mesh::TriangleMesh& mesh, const CollapseOptions& options);

  // Collapses in order of increasing error until at most `target_faces` faces remain or no
  // valid collapse is left; a collapse whose error exceeds `max_error` (absolute, 0 = no
  // bound) is skipped.
  // `stage` names the work in progress reports.
  absl::Status Run(size_t target_faces, double max_error, const ProgressFn& progress,
                   const Hook& hook, CollapseStats* stats, const char* stage = "simplify");

  // The current mesh: live vertices in their original order, live faces in theirs.
  // `old_to_new` (optional) gets the new index of every original vertex or kNone.
  mesh::TriangleMesh Extract(std::vector<uint32_t>* old_to_new = nullptr) const;

  size_t LiveFaces() const { return live_faces_; }
  // Face f (an opaque index from VertexFaces) in input vertex ids.
  mesh::Face Face(uint32_t f) const {
    const mesh::Face& t = faces_[f].v;
    return {order_[t[0]], order_[t[1]], order_[t[2]]};
  }
  // The live faces around live vertex v, in no particular order.
  void VertexFaces(uint32_t v, std::vector<uint32_t>* out) const {
    out->clear();
    for (uint32_t c = vert_[rank_[v]].head; c != kNone; c = faces_[c / 3].next[c % 3]) {
      out->push_back(c / 3);
    }
  }
  bool VertexAlive(uint32_t v) const { return vert_[rank_[v]].alive != 0; }
  bool Locked(uint32_t v) const { return vert_[rank_[v]].locked != 0; }

 private:
  struct Entry {
    float cost;
    uint32_t a, b;
    uint32_t stamp;  // stamp of a + stamp of b when queued
  };
  // Everything a candidate collapse reads of a vertex, in two cache lines.
  struct alignas(64) Vertex {
    Quadric q;
    Vec3d p;
    uint32_t head = kNone;  // first corner (3 * face + k) of the vertex's list
    uint32_t valence = 0;   // live faces around it
    uint8_t alive = 0, locked = 0, boundary = 0;
    uint8_t frozen = 0;  // on a cut between threads' slabs: no collapse may touch it
  };
  // A bucket queue of candidate collapses (65536 buckets on the float bit pattern of the
  // cost) and the state of the one thread working on it.
  struct Worker {
    std::vector<std::vector<Entry>> buckets;
    size_t current = 0;  // no entry lies below this bucket
    uint32_t tag = 0;    // for mark_; a worker marks only vertices of its own slab
    size_t removed = 0;  // faces removed by this worker's collapses
    CollapseStats stats;
  };
  // Per vertex, bumped whenever its quadric or position change; kDeadStamp once it has
  // been removed. Apart from the vertices so that stale queue entries are told apart
  // without touching the (much larger) vertex records.
  static constexpr uint32_t kDeadStamp = 0x80000000u;
  bool Current(const Entry& e) const {
    const uint32_t sa = stamp_[e.a], sb = stamp_[e.b];
    return ((sa | sb) & kDeadStamp) == 0 && sa + sb == e.stamp;
  }
  // A triangle and, per corner, the next corner of the same vertex's list.
  struct FaceRec {
    mesh::Face v;
    std::array<uint32_t, 3> next;
  };
  static int CornerOf(const mesh::Face& f, uint32_t v) { return f[0] == v ? 0 : (f[1] == v ? 1 : 2); }
  static bool Has(const mesh::Face& f, uint32_t v) { return f[0] == v || f[1] == v || f[2] == v; }

  // Chooses which endpoint goes (`removed`), which stays and where; false when neither
  // may go.
  bool Plan(uint32_t a, uint32_t b, uint32_t* removed, uint32_t* kept, Vec3d* position,
            double* cost) const;
  void Push(Worker* w, uint32_t a, uint32_t b);
  // Queues every edge of `edges` that `keep(a, b)` accepts (buckets sized once).
  template <class Keep>
  void Fill(Worker* w, const HugePageVector<std::pair<uint32_t, uint32_t>>& edges, Keep keep);
  // Every edge between live vertices, once (a < b).
  HugePageVector<std::pair<uint32_t, uint32_t>> LiveEdges();
  // Checks and, if valid, applies the collapse. Returns false (nothing changed) otherwise.
  bool Collapse(Worker* w, uint32_t u, uint32_t v, const Vec3d& p, const Hook& hook);
  // Collapses the edge of a popped entry if it is still current, valid and within bound.
  void Process(Worker* w, const Entry& e, double max_error, const Hook& hook);
  // Removes face f from w's corner list.
  void Unlink(uint32_t w, uint32_t f);
  // One thread, one queue: collapses until `target_faces` faces are left.
  absl::Status RunSerial(Worker* w, size_t start, size_t target_faces, double max_error,
                         const ProgressFn& progress, const Hook& hook, const char* stage);
  // The slabs' phase on `threads` threads (see CollapseOptions::threads); stops with room
  // left for the cuts' strip, which RunSerial then simplifies with the rest.
  absl::Status RunSlabs(int threads, size_t start, size_t target_faces, double max_error,
                        const ProgressFn& progress, const char* stage, CollapseStats* stats);

  CollapseOptions options_;
  template <class T>
  using BigVector = HugePageVector<T>;
  BigVector<Vertex> vert_;
  std::vector<uint32_t> stamp_;
  BigVector<FaceRec> faces_;
  std::vector<uint32_t> order_;      // internal vertex -> input vertex
  std::vector<uint32_t> rank_;       // input vertex -> internal vertex
  std::vector<uint32_t> face_order_; // internal face -> input face
  std::vector<uint8_t> dead_;
  std::vector<uint32_t> mark_;
  uint32_t tag_ = 0;
  static constexpr size_t kPrefetchStamp = 32, kPrefetchFar = 16, kPrefetchNear = 6;
  static constexpr int kBucketShift = 15;  // 2^17 float bit patterns >> 15: 65536 buckets
  static constexpr size_t kBuckets = size_t{1} << (32 - kBucketShift);
  static size_t BucketOf(const Worker& w, const Entry& e);
  static void Enqueue(Worker* w, const Entry& e) { w->buckets[BucketOf(*w, e)].push_back(e); }
  // Moves `current` to the lowest non-empty bucket (kBuckets: the queue is empty).
  static void SkipEmpty(Worker* w);
  // Pops the next entry of the lowest non-empty bucket; false when the queue is empty.
  bool Dequeue(Worker* w, Entry* e);
  // Pops the back of `bucket`, prefetching for the entries a few pops ahead.
  void PopBack(std::vector<Entry>* bucket, Entry* e) const;
  // Edges of the input (a < b), kept from Init() for the first queue.
  BigVector<std::pair<uint32_t, uint32_t>> edges_;
  size_t live_faces_ = 0;
};

}  // namespace lightbone::meshopt::internal

#endif  // LIGHTBONE_COMMON_MESHOPT_EDGE_COLLAPSE_H_
