// File: kdtree.cc
#include "common/reconstruct/kdtree.h"

#include <algorithm>
#include <numeric>

namespace lightbone::reconstruct {
namespace {
constexpr uint32_t kLeafSize = 8;
}  // namespace

void KdTree::Build(const std::vector<Eigen::Vector3f>& points) {
  pts_ = points;
  index_.resize(points.size());
  std::iota(index_.begin(), index_.end(), 0);
  nodes_.clear();
  nodes_.reserve(2 * points.size() / kLeafSize + 2);
  if (!points.empty()) BuildNode(0, static_cast<uint32_t>(points.size()));
}

uint32_t KdTree::BuildNode(uint32_t begin, uint32_t end) {
  const uint32_t id = static_cast<uint32_t>(nodes_.size());
  nodes_.emplace_back();
  if (end - begin <= kLeafSize) {
    nodes_[id].begin = begin;
    nodes_[id].end = end;
    return id;
  }
  Eigen::Vector3f lo = pts_[begin], hi = pts_[begin];
  for (uint32_t i = begin + 1; i < end; ++i) {
    lo = lo.cwiseMin(pts_[i]);
    hi = hi.cwiseMax(pts_[i]);
  }
  int axis;
  (hi - lo).maxCoeff(&axis);
  const uint32_t mid = begin + (end - begin) / 2;
  // Sort a permutation of [begin, end) by the axis, then apply it to pts_ and index_.
  std::vector<uint32_t> perm(end - begin);
  std::iota(perm.begin(), perm.end(), begin);
  std::nth_element(perm.begin(), perm.begin() + (mid - begin), perm.end(),
                   [&](uint32_t a, uint32_t b) { return pts_[a][axis] < pts_[b][axis]; });
  std::vector<Eigen::Vector3f> p(end - begin);
  std::vector<int> ix(end - begin);
  for (uint32_t i = 0; i < perm.size(); ++i) {
    p[i] = pts_[perm[i]];
    ix[i] = index_[perm[i]];
  }
  std::copy(p.begin(), p.end(), pts_.begin() + begin);
  std::copy(ix.begin(), ix.end(), index_.begin() + begin);
  const float split = pts_[mid][axis];
  const uint32_t left = BuildNode(begin, mid);
  const uint32_t right = BuildNode(mid, end);
  nodes_[id].axis = static_cast<int8_t>(axis);
  nodes_[id].split = split;
  nodes_[id].left = left;
  nodes_[id].right = right;
  return id;
}

int KdTree::Nearest(const Eigen::Vector3f& q, float max_dist2, float* dist2) const {
  int best = -1;
  float best_d2 = max_dist2;
  if (nodes_.empty()) return -1;
  uint32_t stack[64];
  float stack_d[64];
  int top = 0;
  stack[top] = 0;
  stack_d[top++] = 0;
  while (top > 0) {
    --top;
    if (stack_d[top] >= best_d2) continue;
    uint32_t n = stack[top];
    while (nodes_[n].axis >= 0) {
      const Node& node = nodes_[n];
      const float d = q[node.axis] - node.split;
      const uint32_t near = d < 0 ? node.left : node.right;
      const uint32_t far = d < 0 ? node.right : node.left;
      if (d * d < best_d2 && top < 64) {
        stack[top] = far;
        stack_d[top++] = d * d;
      }
      n = near;
    }
    const Node& leaf = nodes_[n];
    for (uint32_t i = leaf.begin; i < leaf.end; ++i) {
      const float d2 = (pts_[i] - q).squaredNorm();
      if (d2 < best_d2) {
        best_d2 = d2;
        best = index_[i];
      }
    }
  }
  if (dist2 != nullptr) *dist2 = best_d2;
  return best;
}

void KdTree::KNearest(const Eigen::Vector3f& q, int k, float max_dist2,
                      std::vector<std::pair<float, int>>* out) const {
  out->clear();
  if (nodes_.empty() || k <= 0) return;
  // `out` is kept as a max-heap on distance while searching.
  float worst = max_dist2;
  uint32_t stack[64];
  float stack_d[64];
  int top = 0;
  stack[top] = 0;
  stack_d[top++] = 0;
  while (top > 0) {
    --top;
    if (stack_d[top] >= worst) continue;
    uint32_t n = stack[top];
    while (nodes_[n].axis >= 0) {
      const Node& node = nodes_[n];
      const float d = q[node.axis] - node.split;
      const uint32_t near = d < 0 ? node.left : node.right;
      const uint32_t far = d < 0 ? node.right : node.left;
      if (d * d < worst && top < 64) {
        stack[top] = far;
        stack_d[top++] = d * d;
      }
      n = near;
    }
    const Node& leaf = nodes_[n];
    for (uint32_t i = leaf.begin; i < leaf.end; ++i) {
      const float d2 = (pts_[i] - q).squaredNorm();
      if (d2 < worst) {
        out->emplace_back(d2, index_[i]);
        std::push_heap(out->begin(), out->end());
        if (static_cast<int>(out->size()) > k) {
          std::pop_heap(out->begin(), out->end());
          out->pop_back();
        }
        if (static_cast<int>(out->size()) == k) worst = out->front().first;
      }
    }
  }
  std::sort_heap(out->begin(), out->end());
}

void KdTree::Radius(const Eigen::Vector3f& q, float radius, std::vector<int>* out) const {
  out->clear();
  if (nodes_.empty()) return;
  const float r2 = radius * radius;
  uint32_t stack[64];
  int top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    if (node.axis < 0) {
      for (uint32_t i = node.begin; i < node.end; ++i) {
        if ((pts_[i] - q).squaredNorm() <= r2) out->push_back(index_[i]);
      }
      continue;
    }
    const float d = q[node.axis] - node.split;
    if (top < 63) {
      if (d - radius <= 0) stack[top++] = node.left;
      if (d + radius >= 0) stack[top++] = node.right;
    }
  }
}

}  // namespace lightbone::reconstruct
