#include "services/gateway/routing.h"

#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"

namespace lightbone::gateway {

uint64_t Fnv1a64(std::string_view bytes) {
  uint64_t hash = 0xcbf29ce484222325ULL;
  for (unsigned char c : bytes) {
    hash ^= c;
    hash *= 0x100000001b3ULL;
  }
  return hash;
}

int32_t JumpConsistentHash(uint64_t key, int32_t buckets) {
  // The paper's loop: b is the bucket the key is in for b+1 buckets; each step draws a
  // pseudo-random r in (0, 1] from a 64-bit LCG and jumps to the next bucket count at
  // which the key would move, floor((b + 1) / r).
  int64_t b = -1;
  int64_t j = 0;
  while (j < buckets) {
    b = j;
    key = key * 2862933555777941757ULL + 1;
    j = static_cast<int64_t>(static_cast<double>(b + 1) *
                             (static_cast<double>(int64_t{1} << 31) /
                              static_cast<double>((key >> 33) + 1)));
  }
  return static_cast<int32_t>(b);
}

uint32_t ShardForId(std::string_view id, uint32_t shards) {
  return static_cast<uint32_t>(JumpConsistentHash(Fnv1a64(id), static_cast<int32_t>(shards)));
}

absl::Status ValidateModelId(std::string_view id) {
  if (id.empty()) return absl::InvalidArgumentError("model id is empty");
  if (id.size() > kMaxIdBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("model id has ", id.size(), " bytes; at most ", kMaxIdBytes));
  }
  for (size_t i = 0; i < id.size(); ++i) {
    const unsigned char c = static_cast<unsigned char>(id[i]);
    if (c < 0x20 || c == 0x7f) {
      return absl::InvalidArgumentError(
          absl::StrFormat("model id has control character 0x%02x at byte %d", c, i));
    }
  }
  return absl::OkStatus();
}

absl::StatusOr<std::string> IdFromFilename(std::string_view filename) {
  std::string_view name = filename;
  const size_t slash = name.find_last_of("/\\");
  if (slash != std::string_view::npos) name.remove_prefix(slash + 1);
  const size_t dot = name.rfind('.');
  if (dot != std::string_view::npos && dot > 0) name = name.substr(0, dot);
  if (name.empty()) {
    return absl::InvalidArgumentError(absl::StrCat(
        "no model id given and none can be derived from the file name '", std::string(filename), "'"));
  }
  return std::string(name);
}

std::string EncodePageToken(const PageToken& token) {
  return absl::StrCat(token.shard, ":", token.start_after);
}

absl::StatusOr<PageToken> DecodePageToken(std::string_view token, uint32_t shards) {
  PageToken out;
  if (token.empty()) return out;
  const size_t colon = token.find(':');
  if (colon == std::string_view::npos ||
      !absl::SimpleAtoi(absl::string_view(token.data(), colon), &out.shard)) {
    return absl::InvalidArgumentError(absl::StrCat("malformed page token '", std::string(token), "'"));
  }
  if (out.shard >= shards) {
    return absl::InvalidArgumentError(absl::StrCat(
        "page token names shard ", out.shard, " but the cluster has ", shards, " shards"));
  }
  out.start_after = std::string(token.substr(colon + 1));
  return out;
}

}  // namespace lightbone::gateway
