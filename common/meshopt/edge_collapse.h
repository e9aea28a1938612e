// File: edge_collapse.h
//
// The edge-collapse engine behind Simplify() and EncodeProgressive(): a mesh held as
// triangles plus per-vertex triangle lists, Garland-Heckbert quadrics per vertex, and a
// monotone bucket queue of candidate collapses ordered by quadric error (65536 buckets on
// the float bit pattern of the cost, i.e. costs equal to 1 part in 256 share a bucket:
// O(1) push and pop where a binary heap spent a third of the time). The queue is lazy: a
// collapse only records where the removed vertex went; an entry whose endpoints moved or
// whose cost grew is re-evaluated and pushed again when it reaches the top. Merged
// quadrics only grow (Q_u + Q_v + Q_w >= Q_v + Q_w everywhere), so this pops collapses in
// the same order as re-queueing every edge around each collapse, at a fraction of the
// heap traffic. Each collapse is checked before it is applied:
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
#include <cstdint>
#include <functional>
#include <vector>

#include "absl/status/status.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"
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
};

struct CollapseStats {
  size_t collapses = 0;
  size_t rejected_topology = 0;  // link condition, valence 3, pinch
  size_t rejected_flip = 0;      // a face would turn over or degenerate
  double max_error = 0;          // largest sqrt(Q/weight) of a collapse done (absolute)
  bool reached_target = false;
};

class EdgeCollapser {
 public:
  // Called before each collapse of `removed` into `kept` is applied; the engine's state
  // (Faces(), VertexFaces()) is still the pre-collapse one.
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
  const std::vector<mesh::Face>& Faces() const { return faces_; }
  bool FaceAlive(uint32_t f) const { return !dead_[f]; }
  const std::vector<uint32_t>& VertexFaces(uint32_t v) const { return vfaces_[v]; }
  bool VertexAlive(uint32_t v) const { return alive_[v]; }
  bool Locked(uint32_t v) const { return locked_[v]; }

 private:
  struct Entry {
    float cost;
    uint32_t a, b;
  };
  // The live vertex an original vertex has been merged into.
  uint32_t Find(uint32_t v) {
    while (forward_[v] != v) v = forward_[v] = forward_[forward_[v]];
    return v;
  }
  // Chooses which endpoint goes (`removed`), which stays and where; false when neither
  // may go.
  bool Plan(uint32_t a, uint32_t b, uint32_t* removed, uint32_t* kept, Vec3d* position,
            double* cost) const;
  void Push(uint32_t a, uint32_t b);
  // Checks and, if valid, applies the collapse. Returns false (nothing changed) otherwise.
  bool Collapse(uint32_t u, uint32_t v, const Vec3d& p, const Hook& hook, CollapseStats* stats);
  void CompactFaces(uint32_t v);

  CollapseOptions options_;
  std::vector<Vec3d> pos_;
  std::vector<Quadric> quadric_;
  std::vector<mesh::Face> faces_;
  std::vector<uint8_t> dead_;
  std::vector<std::vector<uint32_t>> vfaces_;
  std::vector<uint8_t> alive_, locked_, boundary_;
  std::vector<uint32_t> forward_;
  std::vector<uint32_t> mark_;
  uint32_t tag_ = 0;
  static constexpr int kBucketShift = 15;  // 2^17 float bit patterns >> 15: 65536 buckets
  void Enqueue(const Entry& e);
  bool Dequeue(Entry* e);
  std::vector<std::vector<Entry>> buckets_;
  size_t current_bucket_ = 0;
  std::vector<uint32_t> ring_;
  size_t live_faces_ = 0;
};

}  // namespace lightbone::meshopt::internal

#endif  // LIGHTBONE_COMMON_MESHOPT_EDGE_COLLAPSE_H_
