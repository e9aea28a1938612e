// File: routing.h
//
// Where a model lives, and the small pure rules of the gateway's API: id validation and
// derivation, and the ListModels page token. No gRPC here; unit-tested on its own.
//
// Placement: ShardForId(id, n) = JumpConsistentHash(Fnv1a64(id), n).
//  - FNV-1a (Fowler, Noll, Vo), 64-bit, over the id's UTF-8 bytes: a fixed, published
//    function, so a model maps to the same shard on every build, machine and version.
//    std::hash and absl::Hash are deliberately not used: their values may change between
//    library versions and (absl) between runs, which would silently misroute stored data.
//  - Jump consistent hash (Lamping & Veach, "A Fast, Minimal Memory, Consistent Hash
//    Algorithm", 2014): maps a 64-bit key to one of n buckets evenly, and when n grows
//    to n+1 only ~1/(n+1) of the keys move, all of them to the new bucket n. Shards are
//    numbered by their position in the gateway's --shards list, so shards are only ever
//    appended to that list, never reordered.
#ifndef LIGHTBONE_SERVICES_GATEWAY_ROUTING_H_
#define LIGHTBONE_SERVICES_GATEWAY_ROUTING_H_

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace lightbone::gateway {

inline constexpr size_t kMaxIdBytes = 512;

// 64-bit FNV-1a: offset basis 0xcbf29ce484222325, prime 0x100000001b3.
uint64_t Fnv1a64(std::string_view bytes);

// Lamping & Veach's jump consistent hash: a bucket in [0, buckets). Precondition:
// buckets >= 1.
int32_t JumpConsistentHash(uint64_t key, int32_t buckets);

// The shard owning `id` among `shards` (>= 1) shards.
uint32_t ShardForId(std::string_view id, uint32_t shards);

// OK for a non-empty id of at most kMaxIdBytes bytes with no control characters
// (bytes < 0x20 and 0x7f). InvalidArgument names the problem.
absl::Status ValidateModelId(std::string_view id);

// The id a file gets when the client gives none: its name without directories and
// without the last extension ("dir/chair.obj" -> "chair"). InvalidArgument when nothing
// is left.
absl::StatusOr<std::string> IdFromFilename(std::string_view filename);

// ListModels paging: the token "<shard>:<last id returned>" resumes after that id on that
// shard; "<shard>:" starts that shard from its beginning.
struct PageToken {
  uint32_t shard = 0;
  std::string start_after;
};
std::string EncodePageToken(const PageToken& token);
// Empty -> shard 0 from the beginning. InvalidArgument for malformed tokens or a shard
// number >= `shards`.
absl::StatusOr<PageToken> DecodePageToken(std::string_view token, uint32_t shards);

}  // namespace lightbone::gateway

#endif  // LIGHTBONE_SERVICES_GATEWAY_ROUTING_H_
