// File: topk.cc
//
// MergeTopK: the k best hits of several ranked lists (the scan threads of one shard, or
// the shards of a search). Sorting the concatenation in HitBefore order puts each id's
// smallest distance first, so a single pass that skips ids already taken deduplicates.
// The lists are short (threads x k, shards x k), so a sort is cheaper than a heap's
// bookkeeping.
#include "common/index/topk.h"

#include <algorithm>
#include <iterator>
#include <unordered_set>
#include <utility>

namespace lightbone::index {

std::vector<SearchHit> MergeTopK(std::vector<std::vector<SearchHit>> lists, size_t k) {
  std::vector<SearchHit> all;
  if (k == 0) return all;
  size_t total = 0;
  for (const auto& list : lists) total += list.size();
  all.reserve(total);
  for (auto& list : lists) {
    std::move(list.begin(), list.end(), std::back_inserter(all));
  }
  std::sort(all.begin(), all.end(), HitBefore);

  std::vector<SearchHit> out;
  out.reserve(std::min(k, all.size()));
  std::unordered_set<std::string> taken;
  taken.reserve(std::min(k, all.size()) * 2);
  for (auto& hit : all) {
    if (out.size() == k) break;
    if (!taken.insert(hit.id).second) continue;  // a later, larger duplicate
    out.push_back(std::move(hit));
  }
  return out;
}

}  // namespace lightbone::index
