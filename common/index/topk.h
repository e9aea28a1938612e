// File: topk.h
//
// Ranked hits and their merge: used by the index's scan threads and by the gateway across
// shards. No dependencies beyond the standard library.
#ifndef LIGHTBONE_COMMON_INDEX_TOPK_H_
#define LIGHTBONE_COMMON_INDEX_TOPK_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace lightbone::index {

struct SearchHit {
  std::string id;
  uint32_t distance = 0;
};

// Strict weak order of a ranking: ascending distance, ties by ascending id.
inline bool HitBefore(const SearchHit& a, const SearchHit& b) {
  return a.distance != b.distance ? a.distance < b.distance : a.id < b.id;
}

// Merges ranked lists into the global top k in HitBefore order; an id present in several
// lists is kept once, with its smallest distance. The input lists need not be sorted.
std::vector<SearchHit> MergeTopK(std::vector<std::vector<SearchHit>> lists, size_t k);

}  // namespace lightbone::index

#endif  // LIGHTBONE_COMMON_INDEX_TOPK_H_
