// File: id_table.h
//
// Memory accounting of the id bookkeeping both indexes keep: a slot -> id array and an
// id -> slot flat_hash_map holding a second copy of each id.
#ifndef LIGHTBONE_COMMON_INDEX_ID_TABLE_H_
#define LIGHTBONE_COMMON_INDEX_ID_TABLE_H_

#include <cstddef>
#include <string>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"

namespace lightbone::index {

// Heap bytes of a string beyond its inline (small-string) buffer.
inline size_t StringHeapBytes(const std::string& s) {
  return s.capacity() > std::string().capacity() ? s.capacity() + 1 : 0;
}

// Bytes held by `ids` and `slots`: the array, each id's heap twice (the map holds a
// copy), and the map's buckets (one (key, value) slot plus one control byte each).
inline size_t IdTableBytes(const std::vector<std::string>& ids,
                           const absl::flat_hash_map<std::string, size_t>& slots) {
  size_t bytes = ids.capacity() * sizeof(std::string);
  for (const auto& id : ids) bytes += 2 * StringHeapBytes(id);
  bytes += slots.capacity() * (sizeof(std::pair<const std::string, size_t>) + 1);
  return bytes;
}

}  // namespace lightbone::index

#endif  // LIGHTBONE_COMMON_INDEX_ID_TABLE_H_
