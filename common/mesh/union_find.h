// File: union_find.h
//
// Disjoint sets over 0..n-1 with path halving; Union links b's root under a's.
#ifndef LIGHTBONE_COMMON_MESH_UNION_FIND_H_
#define LIGHTBONE_COMMON_MESH_UNION_FIND_H_

#include <cstddef>
#include <numeric>
#include <vector>

namespace lightbone::mesh {

class UnionFind {
 public:
  explicit UnionFind(size_t n) : parent_(n) { std::iota(parent_.begin(), parent_.end(), 0); }
  int Find(int x) {
    while (parent_[x] != x) x = parent_[x] = parent_[parent_[x]];
    return x;
  }
  // False when a and b were already in one set.
  bool Union(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return false;
    parent_[b] = a;
    return true;
  }

 private:
  std::vector<int> parent_;
};

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_UNION_FIND_H_
