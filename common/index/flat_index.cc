// File: flat_index.cc
//
// The exhaustive shard index: every query is scored against every model with the
// LightField distance of Chen et al. 2003 (eq. 2 for a model query, the sketch
// distance of sec. 3.3 for drawings). The scan is split into contiguous slot ranges, one
// per worker thread; each worker keeps a bounded max-heap of its k best (distance, slot)
// pairs, so the per-model cost is one distance and at most one heap operation, and the
// workers' lists are merged with MergeTopK.
//
// The cascade of sec. 3.2 (cascade_index.h, the shard's default index) keeps the same
// ids_/slots_ bookkeeping, move-last-into-the-hole removal, contiguous descriptor array,
// thread split, bounded heaps and MergeTopK, and adds a 448-byte stage-1 plane per model.
#include "common/index/flat_index.h"

#include "common/index/id_table.h"

#include <algorithm>
#include <cstdint>
#include <cstring>
#include <queue>
#include <thread>
#include <utility>

#include "common/base/huge_pages.h"
#include "common/lfd/match.h"

namespace lightbone::index {
namespace {

using lfd::kDescriptorBytes;

// Below this many models per worker a thread costs more to start (~50-100 us) than it
// saves. One ModelDistance is 6,000 alignments (~8 us), so a few dozen models fill a
// thread; one sketch record against 100 silhouettes is ~0.1 us, so sketches need
// thousands.
constexpr size_t kMinModelsPerThreadModel = 32;
constexpr size_t kMinRecordsPerThreadSketch = 4096;

// The descriptor array is the bulk of a shard's memory and is read front to back on
// every search: ask for transparent huge pages on it (common/base/huge_pages.h), which
// cuts the page faults of filling it and the TLB misses of scanning it.
void AdviseHugePages(std::vector<uint8_t>* v) { lightbone::AdviseHugePages(v->data(), v->capacity()); }

struct Scored {
  uint32_t distance;
  size_t slot;
};

}  // namespace

void FlatIndex::Add(const std::string& id, const uint8_t* descriptor) {
  absl::MutexLock lock(&mu_);
  auto [it, inserted] = slots_.try_emplace(id, ids_.size());
  if (!inserted) {
    std::memcpy(descriptors_.data() + it->second * kDescriptorBytes, descriptor, kDescriptorBytes);
    return;
  }
  ids_.push_back(id);
  if (descriptors_.size() + kDescriptorBytes > descriptors_.capacity()) {
    // Grow by 1/4 rather than the vector's doubling: the array is most of a shard's
    // memory, and doubling would leave up to half of it unused. (Each growth touches
    // fresh pages, so bulk loads call Reserve first.)
    descriptors_.reserve(descriptors_.size() + descriptors_.size() / 4 + 64 * kDescriptorBytes);
    AdviseHugePages(&descriptors_);
  }
  descriptors_.insert(descriptors_.end(), descriptor, descriptor + kDescriptorBytes);
}

bool FlatIndex::Remove(const std::string& id) {
  absl::MutexLock lock(&mu_);
  auto it = slots_.find(id);
  if (it == slots_.end()) return false;
  const size_t hole = it->second;
  const size_t last = ids_.size() - 1;
  slots_.erase(it);
  if (hole != last) {
    // Keep the arrays dense: the last model moves into the hole.
    std::memcpy(descriptors_.data() + hole * kDescriptorBytes,
                descriptors_.data() + last * kDescriptorBytes, kDescriptorBytes);
    ids_[hole] = std::move(ids_[last]);
    slots_[ids_[hole]] = hole;
  }
  ids_.pop_back();
  descriptors_.resize(ids_.size() * kDescriptorBytes);
  return true;
}

void FlatIndex::Reserve(size_t models) {
  absl::MutexLock lock(&mu_);
  if (models <= ids_.size()) return;
  descriptors_.reserve(models * kDescriptorBytes);
  AdviseHugePages(&descriptors_);
  ids_.reserve(models);
  slots_.reserve(models);
}

size_t FlatIndex::size() const {
  absl::ReaderMutexLock lock(&mu_);
  return ids_.size();
}

size_t FlatIndex::MemoryBytes() const {
  absl::ReaderMutexLock lock(&mu_);
  return descriptors_.capacity() + IdTableBytes(ids_, slots_);
}

template <typename Score>
std::vector<SearchHit> FlatIndex::Scan(const SearchOptions& options, size_t min_per_thread,
                                       Score score) const {
  absl::ReaderMutexLock lock(&mu_);
  const size_t n = ids_.size();
  if (n == 0 || options.k == 0) return {};
  const size_t k = std::min(options.k, n);

  // Excluded ids become a per-slot mask once, so the scan never hashes a string.
  std::vector<char> excluded;
  if (!options.exclude_ids.empty()) {
    excluded.assign(n, 0);
    for (const auto& id : options.exclude_ids) {
      auto it = slots_.find(id);
      if (it != slots_.end()) excluded[it->second] = 1;
    }
  }

  size_t threads = options.threads > 0 ? static_cast<size_t>(options.threads)
                                       : std::max(1u, std::thread::hardware_concurrency());
  threads = std::max<size_t>(1, std::min(threads, n / std::max<size_t>(1, min_per_thread)));

  // The ranking order on (distance, slot): ties broken by id, as HitBefore does.
  auto ranks_before = [this](const Scored& a, const Scored& b) {
    return a.distance != b.distance ? a.distance < b.distance : ids_[a.slot] < ids_[b.slot];
  };
  auto scan_range = [&](size_t begin, size_t end) {
    // Max-heap: the top is the worst of the k best so far.
    std::priority_queue<Scored, std::vector<Scored>, decltype(ranks_before)> heap(ranks_before);
    for (size_t slot = begin; slot < end; ++slot) {
      if (!excluded.empty() && excluded[slot]) continue;
      const Scored s{score(descriptors_.data() + slot * kDescriptorBytes), slot};
      if (heap.size() < k) {
        heap.push(s);
      } else if (ranks_before(s, heap.top())) {
        heap.pop();
        heap.push(s);
      }
    }
    std::vector<SearchHit> hits;
    hits.reserve(heap.size());
    while (!heap.empty()) {
      hits.push_back(SearchHit{ids_[heap.top().slot], heap.top().distance});
      heap.pop();
    }
    return hits;
  };

  std::vector<std::vector<SearchHit>> lists(threads);
  if (threads == 1) {
    lists[0] = scan_range(0, n);
  } else {
    std::vector<std::thread> workers;
    workers.reserve(threads - 1);
    const size_t chunk = (n + threads - 1) / threads;
    for (size_t t = 1; t < threads; ++t) {
      const size_t begin = std::min(n, t * chunk), end = std::min(n, begin + chunk);
      workers.emplace_back([&, t, begin, end] { lists[t] = scan_range(begin, end); });
    }
    lists[0] = scan_range(0, std::min(n, chunk));  // the caller's thread takes a share
    for (auto& w : workers) w.join();
  }
  return MergeTopK(std::move(lists), k);
}

std::vector<SearchHit> FlatIndex::SearchModel(const uint8_t* query,
                                              const SearchOptions& options) const {
  return Scan(options, kMinModelsPerThreadModel,
              [query](const uint8_t* model) { return lfd::ModelDistance(query, model); });
}

std::vector<SearchHit> ShardIndex::SearchModels(const std::vector<const uint8_t*>& queries,
                                                const SearchOptions& options) const {
  if (queries.size() == 1) return SearchModel(queries[0], options);
  std::vector<std::vector<SearchHit>> lists;
  lists.reserve(queries.size());
  for (const uint8_t* q : queries) lists.push_back(SearchModel(q, options));
  return MergeTopK(std::move(lists), options.k);
}

std::vector<SearchHit> FlatIndex::SearchModels(const std::vector<const uint8_t*>& queries,
                                               const SearchOptions& options) const {
  if (queries.empty()) return {};
  if (queries.size() == 1) return SearchModel(queries[0], options);
  return Scan(options, kMinModelsPerThreadModel / queries.size() + 1,
              [&queries](const uint8_t* model) {
                uint32_t best = lfd::ModelDistance(queries[0], model);
                for (size_t i = 1; i < queries.size(); ++i) {
                  best = std::min(best, lfd::ModelDistance(queries[i], model));
                }
                return best;
              });
}

std::vector<SearchHit> FlatIndex::SearchSketch(const uint8_t* sketch, int count,
                                               const SearchOptions& options) const {
  if (count <= 0) return {};
  const size_t min_per_thread = kMinRecordsPerThreadSketch / static_cast<size_t>(count) + 1;
  return Scan(options, min_per_thread, [sketch, count](const uint8_t* model) {
    return lfd::SketchDistance(sketch, count, model);
  });
}

}  // namespace lightbone::index
