// File: handlers.cc
//
// Request validation and the mapping between the shard's wire messages and the index
// library. Ordering of a write: the synced store write first (the acknowledgement's
// promise), the in-memory index second, both under the id's stripe lock; a search reads
// the index only, so it never waits on a disk sync.
#include "services/shard/handlers.h"

#include <chrono>
#include <filesystem>
#include <functional>
#include <system_error>

#include "absl/strings/str_cat.h"
#include "common/lfd/layout.h"
#include "common/skeleton/signature.h"
#include "common/service/status_macros.h"

namespace lightbone::shard {
namespace {

using lfd::kDescriptorBytes;
using lfd::kDescriptorVersion;
using lfd::kImageStride;

absl::Status ValidateDescriptor(const v1::LightFieldDescriptor& lfd) {
  if (lfd.data().size() != kDescriptorBytes) {
    return absl::InvalidArgumentError(absl::StrCat(
        "descriptor has ", lfd.data().size(), " bytes, expected ", kDescriptorBytes, " (",
        lfd::kLightFields, " light fields x ", lfd::kViews, " views x ", kImageStride, " bytes)"));
  }
  if (lfd.version() != kDescriptorVersion) {
    return absl::InvalidArgumentError(absl::StrCat(
        "descriptor version ", lfd.version(), ", this shard serves version ", kDescriptorVersion));
  }
  return absl::OkStatus();
}

absl::Status ValidateSketch(const v1::SketchDescriptor& sketch) {
  if (sketch.image_count() < 1 || sketch.image_count() > kMaxSketchImages) {
    return absl::InvalidArgumentError(absl::StrCat("sketch has ", sketch.image_count(),
                                                   " images, expected 1..", kMaxSketchImages));
  }
  const size_t want = size_t{sketch.image_count()} * kImageStride;
  if (sketch.data().size() != want) {
    return absl::InvalidArgumentError(
        absl::StrCat("sketch data has ", sketch.data().size(), " bytes, expected ", want, " (",
                     sketch.image_count(), " images x ", kImageStride, " bytes)"));
  }
  if (sketch.version() != kDescriptorVersion) {
    return absl::InvalidArgumentError(absl::StrCat(
        "sketch version ", sketch.version(), ", this shard serves version ", kDescriptorVersion));
  }
  return absl::OkStatus();
}

absl::Status ParseMeta(const std::string& id, const std::string& bytes, v1::ModelMeta* meta) {
  if (!meta->ParseFromString(bytes)) {
    return absl::DataLossError(absl::StrCat("stored metadata of '", id, "' is unreadable"));
  }
  return absl::OkStatus();
}

const uint8_t* Bytes(const std::string& s) { return reinterpret_cast<const uint8_t*>(s.data()); }

}  // namespace

std::mutex& ShardState::StripeFor(const std::string& id) {
  return stripes_[std::hash<std::string>{}(id) % stripes_.size()];
}

absl::Status ValidateId(const std::string& id) {
  if (id.empty()) return absl::InvalidArgumentError("model id is empty");
  if (id.size() > kMaxIdBytes) {
    return absl::InvalidArgumentError(
        absl::StrCat("model id has ", id.size(), " bytes, at most ", kMaxIdBytes));
  }
  return absl::OkStatus();
}

absl::StatusOr<IndexKind> ParseIndexKind(const std::string& name) {
  if (name == "flat") return IndexKind::kFlat;
  if (name == "cascade") return IndexKind::kCascade;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown index kind \"", name, "\" (expected flat or cascade)"));
}

absl::StatusOr<std::unique_ptr<ShardState>> OpenShard(const std::string& data_dir,
                                                      IndexKind kind) {
  const auto start = std::chrono::steady_clock::now();
  if (data_dir.empty()) return absl::InvalidArgumentError("data dir is empty");
  std::error_code ec;
  std::filesystem::create_directories(data_dir, ec);
  if (ec) {
    return absl::InternalError(
        absl::StrCat("cannot create data dir ", data_dir, ": ", ec.message()));
  }
  auto state = std::make_unique<ShardState>();
  if (kind == IndexKind::kCascade) {
    state->index = std::make_unique<index::CascadeIndex>();
  } else {
    state->index = std::make_unique<index::FlatIndex>();
  }
  LB_ASSIGN_OR_RETURN(state->store, index::ShardStore::Open(data_dir));
  LB_ASSIGN_OR_RETURN(state->rebuild,
                      index::RebuildIndex(*state->store, kDescriptorVersion, state->index.get()));
  state->startup_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  return state;
}

absl::Status HandlePut(ShardState* state, const v1::PutRequest& request,
                       v1::PutResponse* response) {
  const std::string& id = request.meta().id();
  LB_RETURN_IF_ERROR(ValidateId(id));
  if (!request.has_lfd()) return absl::InvalidArgumentError("put of '" + id + "' has no lfd");
  LB_RETURN_IF_ERROR(ValidateDescriptor(request.lfd()));
  if (request.meta().has_skeleton()) {
    const v1::SkeletonSignature& sig = request.meta().skeleton();
    absl::StatusOr<skeleton::SkeletonSignature> decoded = skeleton::DecodeSignature(
        absl::MakeConstSpan(sig.values().data(), sig.values_size()), sig.version());
    if (!decoded.ok()) {
      return absl::InvalidArgumentError(absl::StrCat("put of '", id, "': ", decoded.status().message()));
    }
  }
  if (request.thumbnail_png().size() > kMaxThumbnailBytes) {
    return absl::InvalidArgumentError(absl::StrCat("thumbnail has ", request.thumbnail_png().size(),
                                                   " bytes, at most ", kMaxThumbnailBytes));
  }
  index::ModelRecord record;
  record.id = id;
  record.meta = request.meta().SerializeAsString();
  record.original = request.original();
  record.descriptor = request.lfd().data();
  record.descriptor_version = request.lfd().version();
  record.thumbnail = request.thumbnail_png();

  std::lock_guard<std::mutex> lock(state->StripeFor(id));
  bool replaced = false;
  LB_RETURN_IF_ERROR(state->store->Put(record, request.overwrite(), &replaced));
  state->index->Add(id, Bytes(record.descriptor));
  response->set_replaced(replaced);
  return absl::OkStatus();
}

absl::Status HandleGet(ShardState* state, const v1::GetRequest& request,
                       v1::GetResponse* response) {
  LB_RETURN_IF_ERROR(ValidateId(request.id()));
  index::ReadParts parts;
  parts.original = request.want_original();
  parts.descriptor = request.want_descriptor();
  parts.thumbnail = request.want_thumbnail();
  LB_ASSIGN_OR_RETURN(index::ModelRecord record, state->store->Get(request.id(), parts));
  LB_RETURN_IF_ERROR(ParseMeta(record.id, record.meta, response->mutable_meta()));
  if (parts.original) response->set_original(std::move(record.original));
  if (parts.descriptor) {
    response->mutable_lfd()->set_data(std::move(record.descriptor));
    response->mutable_lfd()->set_version(record.descriptor_version);
  }
  if (parts.thumbnail) response->set_thumbnail_png(std::move(record.thumbnail));
  return absl::OkStatus();
}

absl::Status HandleDelete(ShardState* state, const v1::DeleteRequest& request,
                          v1::DeleteResponse* response) {
  LB_RETURN_IF_ERROR(ValidateId(request.id()));
  std::lock_guard<std::mutex> lock(state->StripeFor(request.id()));
  LB_RETURN_IF_ERROR(state->store->Delete(request.id()));
  state->index->Remove(request.id());
  return absl::OkStatus();
}

absl::Status HandleSearch(ShardState* state, const v1::ShardSearchRequest& request,
                          v1::ShardSearchResponse* response) {
  if (request.k() < 1 || request.k() > kMaxK) {
    return absl::InvalidArgumentError(absl::StrCat("k is ", request.k(), ", expected 1..", kMaxK));
  }
  if (static_cast<size_t>(request.exclude_ids_size()) > kMaxExcludeIds) {
    return absl::InvalidArgumentError(
        absl::StrCat("", request.exclude_ids_size(), " exclude_ids, at most ", kMaxExcludeIds));
  }
  if (request.extra_lfd_size() > kMaxExtraLfd) {
    return absl::InvalidArgumentError(absl::StrCat(
        "", request.extra_lfd_size(), " extra_lfd descriptors, at most ", kMaxExtraLfd));
  }
  if (request.extra_lfd_size() > 0 && request.query_case() != v1::ShardSearchRequest::kLfd) {
    return absl::InvalidArgumentError("extra_lfd is only allowed with an lfd query");
  }
  index::SearchOptions options;
  options.k = request.k();
  options.threads = state->search_threads;
  options.exhaustive = request.exhaustive();
  for (const auto& id : request.exclude_ids()) {
    if (id.size() > kMaxIdBytes) {
      return absl::InvalidArgumentError(
          absl::StrCat("exclude id has ", id.size(), " bytes, at most ", kMaxIdBytes));
    }
    options.exclude_ids.insert(id);
  }

  const auto start = std::chrono::steady_clock::now();
  const size_t scanned = state->index->size();
  std::vector<index::SearchHit> hits;
  switch (request.query_case()) {
    case v1::ShardSearchRequest::kLfd:
    {
      LB_RETURN_IF_ERROR(ValidateDescriptor(request.lfd()));
      std::vector<const uint8_t*> queries = {Bytes(request.lfd().data())};
      for (int i = 0; i < request.extra_lfd_size(); ++i) {
        absl::Status valid = ValidateDescriptor(request.extra_lfd(i));
        if (!valid.ok()) {
          return absl::InvalidArgumentError(
              absl::StrCat("extra_lfd ", i, ": ", valid.message()));
        }
        queries.push_back(Bytes(request.extra_lfd(i).data()));
      }
      hits = state->index->SearchModels(queries, options);
      break;
    }
    case v1::ShardSearchRequest::kSketch:
      LB_RETURN_IF_ERROR(ValidateSketch(request.sketch()));
      hits = state->index->SearchSketch(Bytes(request.sketch().data()),
                                       static_cast<int>(request.sketch().image_count()), options);
      break;
    default:
      return absl::InvalidArgumentError("search has no query: set lfd or sketch");
  }
  const double search_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();

  // Names come from the stored metadata, so the gateway needs no second round trip. A
  // model deleted since the scan keeps its hit, without a name.
  std::vector<std::string> ids;
  ids.reserve(hits.size());
  for (const auto& hit : hits) ids.push_back(hit.id);
  const auto metas = state->store->GetMetas(ids);
  for (size_t i = 0; i < hits.size(); ++i) {
    v1::Hit* out = response->add_hits();
    v1::ModelMeta meta;
    if (metas[i].has_value() && meta.ParseFromString(*metas[i])) {
      out->set_name(meta.name());
      if (request.want_skeleton() && meta.has_skeleton()) *out->mutable_skeleton() = std::move(*meta.mutable_skeleton());
    }
    out->set_id(std::move(hits[i].id));
    out->set_distance(hits[i].distance);
  }
  response->set_scanned(scanned);
  response->set_search_ms(search_ms);
  return absl::OkStatus();
}

absl::Status HandleList(ShardState* state, const v1::ListRequest& request,
                        v1::ListResponse* response) {
  size_t limit = request.limit() == 0 ? kDefaultListLimit : request.limit();
  if (limit > kMaxListLimit) {
    return absl::InvalidArgumentError(
        absl::StrCat("limit is ", request.limit(), ", expected 0..", kMaxListLimit));
  }
  if (request.start_after().size() > kMaxIdBytes) {
    return absl::InvalidArgumentError(absl::StrCat("start_after has ", request.start_after().size(),
                                                   " bytes, at most ", kMaxIdBytes));
  }
  bool more = false;
  LB_ASSIGN_OR_RETURN(auto page, state->store->ListMeta(request.start_after(), limit, &more));
  for (const auto& [id, meta] : page) {
    LB_RETURN_IF_ERROR(ParseMeta(id, meta, response->add_models()));
  }
  response->set_more(more);
  return absl::OkStatus();
}

absl::Status HandleStats(ShardState* state, const v1::ShardStatsRequest& request,
                         v1::ShardStatsResponse* response) {
  response->set_model_count(state->index->size());
  response->set_index_bytes(state->index->MemoryBytes());
  response->set_disk_bytes(state->store->ApproximateDiskBytes());
  response->set_startup_ms(state->startup_ms);
  return absl::OkStatus();
}

}  // namespace lightbone::shard
