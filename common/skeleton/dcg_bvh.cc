// File: dcg_bvh.cc
//
// Triangle BVH of the DCG skeleton (dcg_bvh.h).
#include "common/skeleton/dcg_bvh.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include <Eigen/Geometry>
#include <emmintrin.h>

namespace lightbone::skeleton::dcg_internal {
namespace {

using Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kLeafSize = 4;
constexpr int kBins = 16;
constexpr int kMaxSahDepth = 48;
// Barycentric slack of the ray-triangle test: a ray through a shared edge or vertex
// hits at least one of its triangles despite rounding.
constexpr double kBaryEps = 1e-9;
// Relative slack on the far end of a ray's slab interval (rounding of the slab test;
// see Ize, "Robust BVH ray traversal"): a box is never missed by a ray that meets it.
constexpr double kSlabEps = 1e-12;
// Squared distances this close (relative) are a tie of Closest.
constexpr double kTieEps = 1e-10;

// Closest point of the triangle (a, a + e1, a + e2) to p (Ericson, Real-Time Collision
// Detection, 5.1.5: Voronoi regions of the vertices, edges and face).
Vector3d ClosestOnTriangle(const Vector3d& p, const Vector3d& a, const Vector3d& ab,
                           const Vector3d& ac) {
  const Vector3d ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return a;
  const Vector3d bp = ap - ab;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return a + ab;
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return a + v * ab;
  }
  const Vector3d cp = ap - ac;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return a + ac;
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return a + w * ac;
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return a + ab + w * (ac - ab);
  }
  const double denom = 1.0 / (va + vb + vc);
  const double v = vb * denom, w = vc * denom;
  return a + v * ab + w * ac;
}

}  // namespace

TriangleBvh::TriangleBvh(const std::vector<Vector3d>& a, const std::vector<Vector3d>& b,
                         const std::vector<Vector3d>& c, const std::vector<uint32_t>& id) {
  const int n = static_cast<int>(a.size());
  if (n == 0) return;
  std::vector<Vector3d> centroid(n), lo(n), hi(n);
  for (int i = 0; i < n; ++i) {
    centroid[i] = (a[i] + b[i] + c[i]) / 3.0;
    lo[i] = a[i].cwiseMin(b[i]).cwiseMin(c[i]);
    hi[i] = a[i].cwiseMax(b[i]).cwiseMax(c[i]);
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  nodes_.reserve(2 * n / kLeafSize + 2);
  Build(0, n, 0, &order, centroid, lo, hi);
  // Float boxes are padded by far more than the float rounding of coordinates of this
  // size (relative 6e-8) so that the float tests are conservative.
  double scale = 0;
  for (int k = 0; k < 3; ++k) {
    scale = std::max({scale, std::abs(nodes_[0].lo[k]), std::abs(nodes_[0].hi[k]),
                      nodes_[0].hi[k] - nodes_[0].lo[k]});
  }
  scale_ = scale;
  nodes4_.reserve(nodes_.size() / 2 + 1);
  Collapse(0, 1e-5 * scale);
  nodes_.clear();
  nodes_.shrink_to_fit();
  tri_a_.resize(n);
  tri_e1_.resize(n);
  tri_e2_.resize(n);
  tri_id_.resize(n);
  for (int i = 0; i < n; ++i) {
    const int t = order[i];
    tri_a_[i] = a[t];
    tri_e1_[i] = b[t] - a[t];
    tri_e2_[i] = c[t] - a[t];
    tri_id_[i] = id[t];
  }
}

int TriangleBvh::Build(int begin, int end, int depth, std::vector<int>* order,
                       const std::vector<Vector3d>& centroid, const std::vector<Vector3d>& lo,
                       const std::vector<Vector3d>& hi) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.push_back(Node());
  Vector3d box_lo = Vector3d::Constant(kInf), box_hi = Vector3d::Constant(-kInf);
  Vector3d c_lo = box_lo, c_hi = box_hi;
  for (int i = begin; i < end; ++i) {
    const int t = (*order)[i];
    box_lo = box_lo.cwiseMin(lo[t]);
    box_hi = box_hi.cwiseMax(hi[t]);
    c_lo = c_lo.cwiseMin(centroid[t]);
    c_hi = c_hi.cwiseMax(centroid[t]);
  }
  for (int k = 0; k < 3; ++k) {
    nodes_[index].lo[k] = box_lo[k];
    nodes_[index].hi[k] = box_hi[k];
  }
  const int n = end - begin;
  const Vector3d extent = c_hi - c_lo;
  if (n <= kLeafSize || !(extent.maxCoeff() > 0)) {
    nodes_[index].first = begin;
    nodes_[index].count = n;
    return index;
  }
  // Binned surface-area heuristic over the three axes.
  auto area = [](const Vector3d& l, const Vector3d& h) {
    const Vector3d e = (h - l).cwiseMax(0.0);
    return e.x() * e.y() + e.y() * e.z() + e.z() * e.x();
  };
  double best_cost = kInf;
  int best_axis = -1, best_split = 0;
  for (int axis = 0; axis < 3; ++axis) {
    if (!(extent[axis] > 0)) continue;
    std::array<int, kBins> count{};
    std::array<Vector3d, kBins> bl, bh;
    bl.fill(Vector3d::Constant(kInf));
    bh.fill(Vector3d::Constant(-kInf));
    const double scale = kBins / extent[axis];
    for (int i = begin; i < end; ++i) {
      const int t = (*order)[i];
      const int bin =
          std::min(kBins - 1, static_cast<int>((centroid[t][axis] - c_lo[axis]) * scale));
      ++count[bin];
      bl[bin] = bl[bin].cwiseMin(lo[t]);
      bh[bin] = bh[bin].cwiseMax(hi[t]);
    }
    // Right-hand sweep, then the left-hand one evaluating each split.
    std::array<double, kBins> right_cost{};
    Vector3d rl = Vector3d::Constant(kInf), rh = Vector3d::Constant(-kInf);
    int rc = 0;
    for (int s = kBins - 1; s > 0; --s) {
      rl = rl.cwiseMin(bl[s]);
      rh = rh.cwiseMax(bh[s]);
      rc += count[s];
      right_cost[s] = rc > 0 ? rc * area(rl, rh) : 0.0;
    }
    Vector3d ll = Vector3d::Constant(kInf), lh = Vector3d::Constant(-kInf);
    int lc = 0;
    for (int s = 1; s < kBins; ++s) {
      ll = ll.cwiseMin(bl[s - 1]);
      lh = lh.cwiseMax(bh[s - 1]);
      lc += count[s - 1];
      if (lc == 0 || lc == n) continue;
      const double cost = lc * area(ll, lh) + right_cost[s];
      if (cost < best_cost) {
        best_cost = cost;
        best_axis = axis;
        best_split = s;
      }
    }
  }
  int mid = begin + n / 2;
  // Past kMaxSahDepth only median splits: the depth (and the traversal stacks) stay
  // bounded by kMaxSahDepth + log2(n) whatever the triangle distribution.
  if (best_axis >= 0 && depth < kMaxSahDepth) {
    const double scale = kBins / extent[best_axis];
    auto* split = std::partition(order->data() + begin, order->data() + end, [&](int t) {
      return std::min(kBins - 1, static_cast<int>((centroid[t][best_axis] - c_lo[best_axis]) *
                                                  scale)) < best_split;
    });
    mid = static_cast<int>(split - order->data());
  }
  if (mid <= begin || mid >= end || depth >= kMaxSahDepth) {  // median split
    int axis = 0;
    extent.maxCoeff(&axis);
    mid = begin + n / 2;
    std::nth_element(order->begin() + begin, order->begin() + mid, order->begin() + end,
                     [&](int x, int y) { return centroid[x][axis] < centroid[y][axis]; });
  }
  Build(begin, mid, depth + 1, order, centroid, lo, hi);
  const int right = Build(mid, end, depth + 1, order, centroid, lo, hi);
  nodes_[index].first = right;
  nodes_[index].count = 0;
  return index;
}

int TriangleBvh::Collapse(int b, double pad) {
  std::vector<int> kids{b};
  while (kids.size() < 4) {
    int pick = -1;
    double pick_area = -1;
    for (size_t i = 0; i < kids.size(); ++i) {
      const Node& nd = nodes_[kids[i]];
      if (nd.count > 0) continue;
      const double ex = nd.hi[0] - nd.lo[0], ey = nd.hi[1] - nd.lo[1], ez = nd.hi[2] - nd.lo[2];
      const double area = ex * ey + ey * ez + ez * ex;
      if (area > pick_area) {
        pick_area = area;
        pick = static_cast<int>(i);
      }
    }
    if (pick < 0) break;
    const int k = kids[pick];
    kids[pick] = k + 1;
    kids.push_back(nodes_[k].first);
  }
  const int index = static_cast<int>(nodes4_.size());
  nodes4_.emplace_back();
  for (int s = 0; s < 4; ++s) {
    Node4& n4 = nodes4_[index];
    if (s >= static_cast<int>(kids.size())) {
      for (int k = 0; k < 3; ++k) {
        n4.box[k][s] = std::numeric_limits<float>::infinity();
        n4.box[k + 3][s] = -std::numeric_limits<float>::infinity();
      }
      n4.child[s] = 0;
      n4.count[s] = -1;
      continue;
    }
    const Node& nd = nodes_[kids[s]];
    for (int k = 0; k < 3; ++k) {
      n4.box[k][s] = std::nextafter(static_cast<float>(nd.lo[k] - pad),
                                    -std::numeric_limits<float>::infinity());
      n4.box[k + 3][s] = std::nextafter(static_cast<float>(nd.hi[k] + pad),
                                        std::numeric_limits<float>::infinity());
    }
    n4.count[s] = nd.count;
    n4.child[s] = nd.first;
  }
  for (int s = 0; s < static_cast<int>(kids.size()); ++s) {
    if (nodes_[kids[s]].count > 0) continue;
    const int c = Collapse(kids[s], pad);  // may move nodes4_
    nodes4_[index].child[s] = c;
  }
  return index;
}

namespace {
struct Entry {
  int32_t index;  // Node4 index, or first triangle when count > 0
  int32_t count;
  float t;        // lower bound: ray entry parameter or squared box distance
};
// Pushes the children of `node` whose bit is set in `mask` (empty slots skipped) onto
// `stack`, farthest first by their bound in `t` (so the nearest is popped first).
template <class Node>
void PushNearestLast(const Node& node, int mask, const float t[4], Entry* stack, int* top) {
  Entry hits[4];
  int n = 0;
  for (int s = 0; s < 4; ++s) {
    if ((mask & (1 << s)) && node.count[s] >= 0) hits[n++] = {node.child[s], node.count[s], t[s]};
  }
  for (int i = 1; i < n; ++i) {
    for (int j = i; j > 0 && hits[j - 1].t < hits[j].t; --j) std::swap(hits[j - 1], hits[j]);
  }
  for (int i = 0; i < n; ++i) stack[(*top)++] = hits[i];
}
// The float slab test's inputs for a ray from p along d: origin and inverse direction per
// axis, and which box row (min or max) is entered first by the sign of each component.
void SetUpSlabs(const Vector3d& p, const Vector3d& d, __m128 o[3], __m128 inv[3],
                int near_row[3], int far_row[3]) {
  for (int k = 0; k < 3; ++k) {
    const double iv = d[k] != 0 ? std::clamp(1.0 / d[k], -1e30, 1e30) : 1e30;
    o[k] = _mm_set1_ps(static_cast<float>(p[k]));
    inv[k] = _mm_set1_ps(static_cast<float>(iv));
    near_row[k] = iv >= 0 ? k : k + 3;
    far_row[k] = iv >= 0 ? k + 3 : k;
  }
}
}  // namespace

double TriangleBvh::FirstHit(const Vector3d& p, const Vector3d& d) const {
  if (nodes4_.empty()) return kInf;
  // Float slab test: near / far rows by the sign of each direction component.
  __m128 o[3], inv[3];
  int near_row[3], far_row[3];
  SetUpSlabs(p, d, o, inv, near_row, far_row);
  double best = kInf;
  Entry stack[4 * (kMaxSahDepth + 40)];
  int top = 0;
  stack[top++] = {0, 0, 0.0f};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.t > best) continue;
    if (e.count > 0) {
      for (int i = e.index; i < e.index + e.count; ++i) {
        // Moller-Trumbore.
        const Vector3d& e1 = tri_e1_[i];
        const Vector3d& e2 = tri_e2_[i];
        const Vector3d pv = d.cross(e2);
        const double det = e1.dot(pv);
        if (det == 0) continue;  // parallel to the plane
        const double inv_det = 1.0 / det;
        const Vector3d tv = p - tri_a_[i];
        const double u = tv.dot(pv) * inv_det;
        if (u < -kBaryEps || u > 1 + kBaryEps) continue;
        const Vector3d qv = tv.cross(e1);
        const double v = d.dot(qv) * inv_det;
        if (v < -kBaryEps || u + v > 1 + kBaryEps) continue;
        const double t = e2.dot(qv) * inv_det;
        if (t >= 0 && t < best) best = t;
      }
      continue;
    }
    const Node4& n4 = nodes4_[e.index];
    __m128 tn = _mm_setzero_ps();
    __m128 tf = _mm_set1_ps(static_cast<float>(best) * (1 + 1e-6f));
    for (int k = 0; k < 3; ++k) {
      const __m128 a = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n4.box[near_row[k]]), o[k]), inv[k]);
      const __m128 b = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n4.box[far_row[k]]), o[k]), inv[k]);
      tn = _mm_max_ps(tn, a);
      tf = _mm_min_ps(tf, b);
    }
    int mask = _mm_movemask_ps(_mm_cmple_ps(tn, tf));
    if (mask == 0) continue;
    alignas(16) float tv[4];
    _mm_store_ps(tv, tn);
    PushNearestLast(n4, mask, tv, stack, &top);
  }
  return best == kInf ? kInf : best * d.norm();
}

bool TriangleBvh::Crossings(const Vector3d& p, const Vector3d& d, int* count, int* winding) const {
  int crossings = 0, signed_crossings = 0;
  if (nodes4_.empty()) {
    *count = 0;
    if (winding != nullptr) *winding = 0;
    return true;
  }
  __m128 o[3], inv[3];
  int near_row[3], far_row[3];
  SetUpSlabs(p, d, o, inv, near_row, far_row);
  const double d_norm2 = d.squaredNorm(), d_norm = std::sqrt(d_norm2);
  const double t_eps = 1e-12 * scale_ / d_norm;  // |t| below this: p on the triangle
  Entry stack[4 * (kMaxSahDepth + 40)];
  int top = 0;
  stack[top++] = {0, 0, 0.0f};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.count > 0) {
      for (int i = e.index; i < e.index + e.count; ++i) {
        const Vector3d& e1 = tri_e1_[i];
        const Vector3d& e2 = tri_e2_[i];
        const Vector3d pv = d.cross(e2);
        const double det = e1.dot(pv);
        // Grazing: |cos| of the ray to the plane's normal below 1e-7.
        if (det * det <= 1e-14 * d_norm2 * e1.cross(e2).squaredNorm()) return false;
        const double inv_det = 1.0 / det;
        const Vector3d tv = p - tri_a_[i];
        const double u = tv.dot(pv) * inv_det;
        if (u < -kBaryEps || u > 1 + kBaryEps) continue;
        const Vector3d qv = tv.cross(e1);
        const double v = d.dot(qv) * inv_det;
        if (v < -kBaryEps || u + v > 1 + kBaryEps) continue;
        const double t = e2.dot(qv) * inv_det;
        if (std::abs(t) <= t_eps) return false;
        if (t < 0) continue;
        if (u <= kBaryEps || v <= kBaryEps || u + v >= 1 - kBaryEps) return false;
        ++crossings;
        signed_crossings += det < 0 ? 1 : -1;  // det = -d . (e1 x e2)
      }
      continue;
    }
    const Node4& n4 = nodes4_[e.index];
    __m128 tn = _mm_setzero_ps();
    __m128 tf = _mm_set1_ps(std::numeric_limits<float>::infinity());
    for (int k = 0; k < 3; ++k) {
      const __m128 a = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n4.box[near_row[k]]), o[k]), inv[k]);
      const __m128 b = _mm_mul_ps(_mm_sub_ps(_mm_load_ps(n4.box[far_row[k]]), o[k]), inv[k]);
      tn = _mm_max_ps(tn, a);
      tf = _mm_min_ps(tf, b);
    }
    const int mask = _mm_movemask_ps(_mm_cmple_ps(tn, tf));
    for (int s = 0; s < 4; ++s) {
      if ((mask & (1 << s)) && n4.count[s] >= 0) stack[top++] = {n4.child[s], n4.count[s], 0.0f};
    }
  }
  *count = crossings;
  if (winding != nullptr) *winding = signed_crossings;
  return true;
}

double TriangleBvh::Closest(const Vector3d& p, Vector3d* closest, uint32_t* id) const {
  if (nodes4_.empty()) return kInf;
  const __m128 px = _mm_set1_ps(static_cast<float>(p.x()));
  const __m128 py = _mm_set1_ps(static_cast<float>(p.y()));
  const __m128 pz = _mm_set1_ps(static_cast<float>(p.z()));
  const __m128 zero = _mm_setzero_ps();
  // Ties (the closest point on an edge or vertex is on every triangle around it) go to
  // the triangle whose plane is farthest from p, the one p faces most squarely: a
  // choice that does not depend on the tree's layout or on rounding.
  double best = kInf, best_plane = -1;
  int best_tri = -1;
  Vector3d best_point = p;
  auto plane_distance = [&](int i) {
    const Vector3d n = tri_e1_[i].cross(tri_e2_[i]);
    const double len = n.norm();
    return len > 0 ? std::abs((p - tri_a_[i]).dot(n)) / len : 0.0;
  };
  // Float box distances are lower bounds up to their rounding: the limit is widened.
  auto limit = [&]() { return best * (1 + kTieEps) * (1 + 1e-5); };
  Entry stack[4 * (kMaxSahDepth + 40)];
  int top = 0;
  stack[top++] = {0, 0, 0.0f};
  while (top > 0) {
    const Entry e = stack[--top];
    if (e.t > limit()) continue;
    if (e.count > 0) {
      for (int i = e.index; i < e.index + e.count; ++i) {
        const Vector3d q = ClosestOnTriangle(p, tri_a_[i], tri_e1_[i], tri_e2_[i]);
        const double d2 = (q - p).squaredNorm();
        if (d2 > best * (1 + kTieEps)) continue;
        if (d2 < best * (1 - kTieEps)) {
          best = d2;
          best_tri = i;
          best_point = q;
          best_plane = -1;
          continue;
        }
        // A tie (relative 1e-10 in squared distance).
        if (best_plane < 0) best_plane = plane_distance(best_tri);
        const double plane = plane_distance(i);
        if (plane > best_plane || (plane == best_plane && tri_id_[i] < tri_id_[best_tri])) {
          best = std::min(best, d2);
          best_tri = i;
          best_point = q;
          best_plane = plane;
        }
      }
      continue;
    }
    const Node4& n4 = nodes4_[e.index];
    auto axis = [&](int k, __m128 pk) {
      const __m128 a = _mm_sub_ps(_mm_load_ps(n4.box[k]), pk);
      const __m128 b = _mm_sub_ps(pk, _mm_load_ps(n4.box[k + 3]));
      const __m128 dk = _mm_max_ps(_mm_max_ps(a, b), zero);
      return _mm_mul_ps(dk, dk);
    };
    const __m128 d2 = _mm_add_ps(_mm_add_ps(axis(0, px), axis(1, py)), axis(2, pz));
    const float lim = static_cast<float>(limit());
    const int mask = _mm_movemask_ps(_mm_cmple_ps(d2, _mm_set1_ps(lim)));
    if (mask == 0) continue;
    alignas(16) float dv[4];
    _mm_store_ps(dv, d2);
    PushNearestLast(n4, mask, dv, stack, &top);
  }
  if (closest != nullptr) *closest = best_point;
  if (id != nullptr) *id = best_tri >= 0 ? tri_id_[best_tri] : 0;
  return std::sqrt(best);
}

namespace {

// One disc's term of the cut distance (see CutDisc): +inf when y is not in its cylinder.
inline double DiscTerm(const CutDisc& cut, const Vector3d& y) {
  const Vector3d r = y - cut.centre;
  const double h = r.dot(cut.normal);
  if ((r - h * cut.normal).norm() > cut.radius || h > cut.radius) return kInf;
  return h >= 0 ? -1.0 : -h;
}

constexpr int kDiscLeafSize = 4;

}  // namespace

DiscTree::DiscTree(std::vector<CutDisc> discs) : discs_(std::move(discs)) {
  if (discs_.empty()) return;
  nodes_.reserve(2 * (discs_.size() / kDiscLeafSize + 1));
  Build(0, static_cast<int>(discs_.size()));
}

int DiscTree::Build(int begin, int end) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  Eigen::AlignedBox3d box;
  double max_radius = 0;
  for (int i = begin; i < end; ++i) {
    box.extend(discs_[i].centre);
    max_radius = std::max(max_radius, discs_[i].radius);
  }
  Node node;
  node.centre = box.center();
  node.max_radius = max_radius;
  for (int i = begin; i < end; ++i) {
    node.spread = std::max(node.spread, (discs_[i].centre - node.centre).norm());
  }
  if (end - begin <= kDiscLeafSize) {
    node.first = begin;
    node.count = end - begin;
    nodes_[index] = node;
    return index;
  }
  int axis = 0;
  box.diagonal().maxCoeff(&axis);
  const int mid = begin + (end - begin) / 2;
  std::nth_element(discs_.begin() + begin, discs_.begin() + mid, discs_.begin() + end,
                   [axis](const CutDisc& a, const CutDisc& b) {
                     return a.centre[axis] < b.centre[axis];
                   });
  Build(begin, mid);
  node.first = Build(mid, end);
  node.count = 0;
  nodes_[index] = node;
  return index;
}

double DiscTree::LinearDistance(const Vector3d& y) const {
  double best = kInf;
  for (const CutDisc& cut : discs_) {
    const double t = DiscTerm(cut, y);
    if (t < 0) return -1.0;
    best = std::min(best, t);
  }
  return best;
}

double DiscTree::DistanceBelow(const Vector3d& y, double limit) const {
  if (nodes_.empty()) return kInf;
  const double lim = std::max(limit, 0.0);
  double best = kInf;
  // Median splits: depth <= log2(discs) + 1; the stack holds at most depth + 1.
  int stack[128];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    // A disc of this node within reach of y has |y - c| <= sqrt(r^2 + max(r, lim)^2);
    // |y - c| >= |y - centre| - spread. Padded by a relative 1e-9 against rounding (an
    // extra disc visited is harmless: DiscTerm decides).
    const double r = node.max_radius;
    const double reach = std::sqrt(r * r + std::max(r, lim) * std::max(r, lim)) * (1 + 1e-9);
    const double gap = (y - node.centre).norm() - node.spread;
    if (gap > reach + 1e-12 * (reach + node.spread)) continue;
    if (node.count > 0) {
      for (int i = node.first; i < node.first + node.count; ++i) {
        const double t = DiscTerm(discs_[i], y);
        if (t < 0) return -1.0;
        best = std::min(best, t);
      }
      continue;
    }
    stack[top++] = node.first;
    stack[top++] = static_cast<int>(&node - nodes_.data()) + 1;
  }
  return best;
}

}  // namespace lightbone::skeleton::dcg_internal
