#include "services/gateway/service.h"

#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "absl/time/clock.h"
#include "absl/synchronization/notification.h"
#include "common/lfd/layout.h"
#include "common/skeleton/signature.h"
#include "common/service/grpc_status.h"
#include "common/service/server.h"
#include "common/service/status_macros.h"
#include "services/gateway/routing.h"

namespace lightbone::gateway {
namespace {

constexpr char kService[] = "lightbone-gateway";
constexpr uint32_t kDefaultK = 10;
constexpr uint32_t kDefaultListLimit = 1000;
constexpr uint32_t kMaxListLimit = 10000;
constexpr uint32_t kDefaultRerankDepth = 50;
constexpr uint32_t kMaxRerankDepth = 1000;
constexpr double kMaxSkeletonWeight = 10;

// The caller's deadline (InfiniteFuture when it set none).
absl::Time CallerDeadline(const grpc::ServerContext* ctx) {
  const auto deadline = ctx->deadline();
  if (deadline == std::chrono::system_clock::time_point::max()) return absl::InfiniteFuture();
  return absl::FromChrono(deadline);
}

double MsSince(absl::Time start) { return absl::ToDoubleMilliseconds(absl::Now() - start); }

absl::Status Prefixed(std::string_view prefix, const absl::Status& status) {
  if (status.ok()) return status;
  return absl::Status(status.code(), absl::StrCat(std::string(prefix), std::string(status.message())));
}

// A synchronous call to the descriptor service with an absolute deadline.
template <typename Req, typename Resp, typename Method>
absl::Status CallDescriptor(Method method, absl::Time deadline, const Req& request,
                            Resp* response) {
  grpc::ClientContext ctx;
  ctx.set_deadline(absl::ToChronoTime(deadline));
  return Prefixed("descriptor service: ", service::ToAbslStatus(method(&ctx, request, response)));
}

// One asynchronous ExtractSkeleton call (RBF, no exports, no quality measures), started at
// construction so that it runs while the descriptor is extracted. The destructor cancels
// a call still running and waits for it: the call never outlives its buffers.
class SkeletonCall {
 public:
  SkeletonCall(v1::ShapeService::Stub* shape, const v1::MeshFile& mesh, absl::Time deadline)
      : start_(absl::Now()) {
    request_.set_method(v1::SKELETON_METHOD_RBF);
    *request_.mutable_mesh() = mesh;
    request_.set_skip_quality(true);
    request_.set_skip_exports(true);
    ctx_.set_deadline(absl::ToChronoTime(deadline));
    shape->async()->ExtractSkeleton(&ctx_, &request_, &response_, [this](grpc::Status s) {
      status_ = std::move(s);
      done_.Notify();
    });
  }
  SkeletonCall(const SkeletonCall&) = delete;
  SkeletonCall& operator=(const SkeletonCall&) = delete;
  ~SkeletonCall() {
    if (!done_.HasBeenNotified()) ctx_.TryCancel();
    done_.WaitForNotification();
  }
  // Waits; the signature, or why there is none (the shape service's error).
  absl::StatusOr<v1::SkeletonSignature> Wait() {
    done_.WaitForNotification();
    elapsed_ms_ = MsSince(start_);
    if (!status_.ok()) return Prefixed("shape service: ", service::ToAbslStatus(status_));
    if (!response_.has_signature()) {
      return absl::FailedPreconditionError("shape service: the skeleton has no length");
    }
    return response_.signature();
  }
  double elapsed_ms() const { return elapsed_ms_; }

 private:
  grpc::ClientContext ctx_;
  v1::ExtractSkeletonRequest request_;
  v1::ExtractSkeletonResponse response_;
  grpc::Status status_;
  absl::Notification done_;
  absl::Time start_;
  double elapsed_ms_ = 0;
};

// One asynchronous standard health check, started at construction; Serving() waits for
// it. A null stub (no such service) is never serving.
class HealthProbe {
 public:
  HealthProbe(grpc::health::v1::Health::Stub* stub, absl::Time deadline) {
    if (stub == nullptr) {
      done_.Notify();
      return;
    }
    ctx_.set_deadline(absl::ToChronoTime(deadline));
    stub->async()->Check(&ctx_, &request_, &response_, [this](grpc::Status s) {
      status_ = std::move(s);
      done_.Notify();
    });
    started_ = true;
  }
  HealthProbe(const HealthProbe&) = delete;
  HealthProbe& operator=(const HealthProbe&) = delete;
  ~HealthProbe() { done_.WaitForNotification(); }
  bool Serving() {
    done_.WaitForNotification();
    return started_ && status_.ok() &&
           response_.status() == grpc::health::v1::HealthCheckResponse::SERVING;
  }

 private:
  grpc::ClientContext ctx_;
  grpc::health::v1::HealthCheckRequest request_;
  grpc::health::v1::HealthCheckResponse response_;
  grpc::Status status_;
  absl::Notification done_;
  bool started_ = false;
};

}  // namespace

GatewayServiceImpl::GatewayServiceImpl(GatewayOptions options,
                                       std::shared_ptr<grpc::Channel> descriptor,
                                       std::vector<std::unique_ptr<ShardClient>> shards,
                                       std::shared_ptr<grpc::Channel> shape)
    : options_(std::move(options)),
      descriptor_(v1::DescriptorService::NewStub(descriptor)),
      descriptor_health_(grpc::health::v1::Health::NewStub(descriptor)),
      shape_(shape != nullptr ? v1::ShapeService::NewStub(shape) : nullptr),
      shape_health_(shape != nullptr ? grpc::health::v1::Health::NewStub(shape) : nullptr),
      shards_(std::move(shards)) {
  for (const auto& shard : shards_) addresses_.push_back(shard->address());
}

uint32_t GatewayServiceImpl::Owner(const std::string& id) const {
  return ShardForId(id, static_cast<uint32_t>(shards_.size()));
}

std::string GatewayServiceImpl::ShardName(uint32_t shard) const {
  return absl::StrCat("shard ", shard, " (", addresses_[shard], ")");
}

absl::Status GatewayServiceImpl::AboutShard(uint32_t shard, const absl::Status& status) const {
  return Prefixed(absl::StrCat(ShardName(shard), ": "), status);
}

absl::Time GatewayServiceImpl::ShardDeadline(absl::Time caller, absl::Duration timeout) const {
  return std::min(caller, absl::Now() + timeout);
}

// ---------------------------------------------------------------------------- Ingest

absl::Status GatewayServiceImpl::DoIngest(absl::Time deadline, const v1::IngestRequest& request,
                                          v1::IngestResponse* response) {
  std::string id = request.id();
  if (id.empty()) {
    LB_ASSIGN_OR_RETURN(id, IdFromFilename(request.mesh().filename()));
  }
  LB_RETURN_IF_ERROR(ValidateModelId(id));
  if (request.mesh().data().empty()) {
    return absl::InvalidArgumentError(absl::StrCat("model '", id, "': the mesh file is empty"));
  }
  const uint32_t owner = Owner(id);
  ShardClient* shard = shards_[owner].get();

  // Refuse a duplicate before paying for its extraction (the shard's Put re-checks). A
  // stored model whose descriptor is of another version is no duplicate: no shard can
  // index it (they skip it at start-up), so it is described again and replaced; this is
  // how a catalogue moves to a new descriptor version.
  bool replace_stale = false;
  if (!request.overwrite()) {
    v1::GetRequest get;
    get.set_id(id);
    get.set_want_descriptor(true);
    auto existing = CallOne<v1::GetResponse>([&](Done<v1::GetResponse> done) {
      shard->Get(get, ShardDeadline(deadline, options_.shard_timeout), std::move(done));
    });
    if (existing.ok()) {
      if (existing->lfd().version() == lfd::kDescriptorVersion) {
        return absl::AlreadyExistsError(absl::StrCat("model '", id, "' already exists on ",
                                                     ShardName(owner),
                                                     "; set overwrite to replace it"));
      }
      replace_stale = true;
    } else if (!absl::IsNotFound(existing.status())) {
      return AboutShard(owner, existing.status());
    }
  }

  // The skeleton runs beside the descriptor; its failure does not fail the ingest.
  std::unique_ptr<SkeletonCall> skeleton_call;
  if (shape_ != nullptr && !request.skip_skeleton()) {
    skeleton_call = std::make_unique<SkeletonCall>(
        shape_.get(), request.mesh(), std::min(deadline, absl::Now() + options_.skeleton_timeout));
  }
  v1::ExtractRequest extract;
  *extract.mutable_mesh() = request.mesh();
  extract.set_want_thumbnail(true);
  v1::ExtractResponse described;
  LB_RETURN_IF_ERROR(CallDescriptor(
      [this](grpc::ClientContext* c, const v1::ExtractRequest& q, v1::ExtractResponse* r) {
        return descriptor_->Extract(c, q, r);
      },
      std::min(deadline, absl::Now() + options_.describe_timeout), extract, &described));

  v1::PutRequest put;
  v1::ModelMeta* meta = put.mutable_meta();
  meta->set_id(id);
  meta->set_name(request.name().empty() ? id : request.name());
  meta->set_filename(request.mesh().filename());
  meta->set_file_size(request.mesh().data().size());
  meta->set_vertex_count(described.vertex_count());
  meta->set_face_count(described.face_count());
  for (const std::string& tag : request.tags()) meta->add_tags(tag);
  meta->set_ingested_unix_ms(absl::ToUnixMillis(absl::Now()));
  meta->set_shard(owner);
  put.set_original(request.mesh().data());
  *put.mutable_lfd() = std::move(*described.mutable_lfd());
  put.set_thumbnail_png(std::move(*described.mutable_thumbnail_png()));
  put.set_overwrite(request.overwrite() || replace_stale);
  if (skeleton_call != nullptr) {
    absl::StatusOr<v1::SkeletonSignature> sig = skeleton_call->Wait();
    response->set_skeleton_ms(skeleton_call->elapsed_ms());
    if (sig.ok()) {
      *meta->mutable_skeleton() = *std::move(sig);
      response->set_skeleton_stored(true);
    } else {
      response->set_skeleton_error(std::string(sig.status().message()));
    }
  }

  const absl::Time store_start = absl::Now();
  auto stored = CallOne<v1::PutResponse>([&](Done<v1::PutResponse> done) {
    shard->Put(put, ShardDeadline(deadline, options_.shard_timeout), std::move(done));
  });
  if (!stored.ok()) return AboutShard(owner, stored.status());
  response->set_id(id);
  response->set_shard(owner);
  response->set_replaced(stored->replaced());
  response->set_vertex_count(described.vertex_count());
  response->set_face_count(described.face_count());
  response->set_extract_ms(described.extract_ms());
  response->set_store_ms(MsSince(store_start));
  return absl::OkStatus();
}

// ---------------------------------------------------------------------------- Search

absl::Status GatewayServiceImpl::Describe(absl::Time deadline, const v1::SearchRequest& request,
                                          v1::ShardSearchRequest* shard_request,
                                          v1::SearchResponse* response,
                                          v1::SkeletonSignature* query_skeleton,
                                          std::string* skeleton_note) {
  const absl::Time describe_deadline = std::min(deadline, absl::Now() + options_.describe_timeout);
  switch (request.query_case()) {
    case v1::SearchRequest::kMesh: {
      std::unique_ptr<SkeletonCall> skeleton_call;
      if (query_skeleton != nullptr) {
        if (shape_ == nullptr) {
          return absl::FailedPreconditionError(
              "skeleton_weight > 0 with a mesh query needs a shape service: start "
              "lightbone-gateway with --shape=HOST:PORT");
        }
        skeleton_call = std::make_unique<SkeletonCall>(
            shape_.get(), request.mesh(),
            std::min(deadline, absl::Now() + options_.skeleton_timeout));
      }
      v1::ExtractRequest extract;
      *extract.mutable_mesh() = request.mesh();
      if (options_.query_orientations > 1) {
        extract.set_query_orientations(options_.query_orientations);
      }
      extract.set_query_erosion(options_.query_erosion);
      extract.set_query_erosion_min_fold_degrees(options_.query_erosion_min_fold_degrees);
      v1::ExtractResponse described;
      LB_RETURN_IF_ERROR(CallDescriptor(
          [this](grpc::ClientContext* c, const v1::ExtractRequest& q, v1::ExtractResponse* r) {
            return descriptor_->Extract(c, q, r);
          },
          describe_deadline, extract, &described));
      *shard_request->mutable_lfd() = std::move(*described.mutable_lfd());
      for (v1::LightFieldDescriptor& extra : *described.mutable_extra_lfd()) {
        *shard_request->add_extra_lfd() = std::move(extra);
      }
      response->set_query_eroded(described.eroded());
      response->set_query_fold_degrees(described.fold_degrees());
      if (skeleton_call != nullptr) {
        absl::StatusOr<v1::SkeletonSignature> sig = skeleton_call->Wait();
        if (sig.ok()) {
          *query_skeleton = *std::move(sig);
        } else {
          *skeleton_note = absl::StrCat("not re-ranked: the query has no skeleton (",
                                        sig.status().message(), ")");
        }
      }
      return absl::OkStatus();
    }
    case v1::SearchRequest::kSketch: {
      if (query_skeleton != nullptr) {
        return absl::InvalidArgumentError(
            "skeleton_weight must be 0 for a sketch query: a drawing has no skeleton");
      }
      v1::ExtractSketchRequest extract;
      for (const std::string& image : request.sketch().images()) extract.add_images(image);
      v1::ExtractSketchResponse described;
      LB_RETURN_IF_ERROR(CallDescriptor(
          [this](grpc::ClientContext* c, const v1::ExtractSketchRequest& q,
                 v1::ExtractSketchResponse* r) { return descriptor_->ExtractSketch(c, q, r); },
          describe_deadline, extract, &described));
      *shard_request->mutable_sketch() = std::move(*described.mutable_sketch());
      return absl::OkStatus();
    }
    case v1::SearchRequest::kModelId: {
      const std::string& id = request.model_id();
      LB_RETURN_IF_ERROR(ValidateModelId(id));
      const uint32_t owner = Owner(id);
      v1::GetRequest get;
      get.set_id(id);
      get.set_want_descriptor(true);
      auto got = CallOne<v1::GetResponse>([&](Done<v1::GetResponse> done) {
        shards_[owner]->Get(get, ShardDeadline(deadline, options_.shard_timeout),
                            std::move(done));
      });
      if (!got.ok()) {
        if (absl::IsNotFound(got.status())) {
          return absl::NotFoundError(absl::StrCat("no model with id '", id, "'"));
        }
        return AboutShard(owner, got.status());
      }
      *shard_request->mutable_lfd() = std::move(*got->mutable_lfd());
      shard_request->add_exclude_ids(id);
      if (query_skeleton != nullptr) {
        if (got->meta().has_skeleton()) {
          *query_skeleton = got->meta().skeleton();
        } else {
          *skeleton_note = absl::StrCat("not re-ranked: model '", id,
                                        "' was stored without a skeleton signature");
        }
      }
      return absl::OkStatus();
    }
    case v1::SearchRequest::QUERY_NOT_SET:
      break;
  }
  return absl::InvalidArgumentError("search needs a query: mesh, sketch or model_id");
}

absl::Status GatewayServiceImpl::DoSearch(grpc::ServerContext* ctx, absl::Time deadline,
                                          const v1::SearchRequest& request,
                                          v1::SearchResponse* response) {
  const uint32_t k = request.k() == 0 ? kDefaultK : request.k();
  if (k > options_.max_k) {
    return absl::InvalidArgumentError(
        absl::StrCat("k = ", k, " is too large; at most ", options_.max_k));
  }
  const double weight = request.skeleton_weight();
  if (!(weight >= 0 && weight <= kMaxSkeletonWeight)) {
    return absl::InvalidArgumentError(absl::StrCat("skeleton_weight = ", weight,
                                                   " is outside [0, ", kMaxSkeletonWeight, "]"));
  }
  if (request.rerank_depth() > kMaxRerankDepth) {
    return absl::InvalidArgumentError(absl::StrCat("rerank_depth = ", request.rerank_depth(),
                                                   " is too large; at most ", kMaxRerankDepth));
  }
  const absl::Time describe_start = absl::Now();
  v1::ShardSearchRequest shard_request;
  v1::SkeletonSignature query_skeleton;
  std::string skeleton_note;
  LB_RETURN_IF_ERROR(Describe(deadline, request, &shard_request, response,
                              weight > 0 ? &query_skeleton : nullptr, &skeleton_note));
  const bool rerank = weight > 0 && query_skeleton.values_size() > 0;
  // A re-ranked search asks the shards for at least its depth of hits, with signatures.
  const uint32_t depth = request.rerank_depth() == 0 ? std::max(k, kDefaultRerankDepth)
                                                     : request.rerank_depth();
  const uint32_t fetch = rerank ? std::max(k, depth) : k;
  shard_request.set_k(fetch);
  shard_request.set_want_skeleton(rerank);
  shard_request.set_exhaustive(request.exhaustive());
  response->set_describe_ms(MsSince(describe_start));
  if (ctx != nullptr && ctx->IsCancelled()) {
    return absl::CancelledError("the client cancelled the search");
  }

  const absl::Duration timeout = request.shard_timeout_ms() > 0
                                     ? absl::Milliseconds(request.shard_timeout_ms())
                                     : options_.shard_timeout;
  const absl::Time shard_deadline = ShardDeadline(deadline, timeout);
  const absl::Time search_start = absl::Now();
  auto answers = CallAll<v1::ShardSearchResponse>(
      shards_.size(), [&](size_t i, Done<v1::ShardSearchResponse> done) {
        shards_[i]->Search(shard_request, shard_deadline, std::move(done));
      });
  MergedSearch merged = MergeShardSearches(answers, addresses_, fetch);
  const bool reranked =
      rerank && Rerank(query_skeleton, weight, depth, k, &merged.hits, &skeleton_note);
  response->set_skeleton_reranked(reranked);
  response->set_skeleton_note(std::move(skeleton_note));
  response->set_search_ms(MsSince(search_start));

  if (!merged.failures.empty()) {
    const v1::ShardFailure& first = merged.failures.front();
    const absl::Status first_error = AboutShard(
        first.shard(), absl::Status(static_cast<absl::StatusCode>(first.code()), first.message()));
    if (!request.allow_partial()) return first_error;
    if (merged.answered == 0) {
      return absl::UnavailableError(absl::StrCat("no shard answered; first failure: ",
                                                 std::string(first_error.message())));
    }
  }

  if (request.want_thumbnails() && !merged.hits.empty()) {
    const absl::Time thumb_deadline = ShardDeadline(deadline, timeout);
    auto thumbs = CallAll<v1::GetResponse>(
        merged.hits.size(), [&](size_t i, Done<v1::GetResponse> done) {
          v1::GetRequest get;
          get.set_id(merged.hits[i].id());
          get.set_want_thumbnail(true);
          shards_[Owner(merged.hits[i].id())]->Get(get, thumb_deadline, std::move(done));
        });
    // A missing thumbnail does not fail the search: the hit is still right.
    for (size_t i = 0; i < thumbs.size(); ++i) {
      if (thumbs[i].ok()) merged.hits[i].set_thumbnail_png(std::move(*thumbs[i]->mutable_thumbnail_png()));
    }
  }

  for (v1::Hit& hit : merged.hits) *response->add_hits() = std::move(hit);
  for (v1::ShardFailure& failure : merged.failures) *response->add_failures() = std::move(failure);
  response->set_partial(!merged.failures.empty());
  response->set_shards_answered(merged.answered);
  response->set_shards_total(static_cast<uint32_t>(shards_.size()));
  return absl::OkStatus();
}

bool GatewayServiceImpl::Rerank(const v1::SkeletonSignature& query, double weight,
                                uint32_t depth, uint32_t k, std::vector<v1::Hit>* hits,
                                std::string* note) const {
  const auto decode = [](const v1::SkeletonSignature& s) {
    return skeleton::DecodeSignature(absl::MakeConstSpan(s.values().data(), s.values_size()),
                                     s.version());
  };
  const size_t head = std::min<size_t>(depth, hits->size());
  std::vector<std::optional<skeleton::SkeletonSignature>> sigs(hits->size());
  std::vector<skeleton::RankCandidate> candidates(hits->size());
  size_t with_signature = 0;
  for (size_t i = 0; i < hits->size(); ++i) {
    v1::Hit& hit = (*hits)[i];
    candidates[i].lfd = hit.distance();
    if (i < head && hit.has_skeleton()) {
      if (absl::StatusOr<skeleton::SkeletonSignature> s = decode(hit.skeleton()); s.ok()) {
        sigs[i] = *s;
        candidates[i].signature = &*sigs[i];
        ++with_signature;
      }
    }
    hit.clear_skeleton();
  }
  absl::StatusOr<skeleton::SkeletonSignature> q = decode(query);
  if (!q.ok()) {
    *note = absl::StrCat("not re-ranked: the query's signature is unusable (",
                         q.status().message(), ")");
    if (hits->size() > k) hits->resize(k);
    return false;
  }
  skeleton::CombinedRankOptions options;
  options.weight = weight;
  options.scalar_share = options_.skeleton_scalar_share;
  const std::vector<skeleton::CombinedDistance> combined =
      skeleton::RerankDistances(*q, candidates, head, options);
  for (size_t i = 0; i < hits->size(); ++i) {
    v1::Hit& hit = (*hits)[i];
    hit.set_lightfield_distance(hit.distance());
    if (i < head) hit.set_skeleton_distance(combined[i].skeleton);
    hit.set_distance(combined[i].combined);
  }
  // The head by combined distance (ties by id, as every answer); the rest already ascend.
  std::stable_sort(hits->begin(), hits->begin() + head, [](const v1::Hit& a, const v1::Hit& b) {
    return a.distance() != b.distance() ? a.distance() < b.distance() : a.id() < b.id();
  });
  *note = absl::StrCat("re-ranked the LightField top ", head, " (", with_signature,
                       " with a skeleton signature)");
  if (hits->size() > k) hits->resize(k);
  return true;
}

// ----------------------------------------------------------- GetModel, Delete, List

absl::Status GatewayServiceImpl::DoGetModel(absl::Time deadline,
                                            const v1::GetModelRequest& request,
                                            v1::GetModelResponse* response) {
  LB_RETURN_IF_ERROR(ValidateModelId(request.id()));
  const uint32_t owner = Owner(request.id());
  v1::GetRequest get;
  get.set_id(request.id());
  get.set_want_original(request.want_original());
  get.set_want_thumbnail(request.want_thumbnail());
  get.set_want_descriptor(request.want_descriptor());
  auto got = CallOne<v1::GetResponse>([&](Done<v1::GetResponse> done) {
    shards_[owner]->Get(get, ShardDeadline(deadline, options_.shard_timeout), std::move(done));
  });
  if (!got.ok()) {
    if (absl::IsNotFound(got.status())) {
      return absl::NotFoundError(absl::StrCat("no model with id '", request.id(), "'"));
    }
    return AboutShard(owner, got.status());
  }
  *response->mutable_meta() = std::move(*got->mutable_meta());
  response->mutable_meta()->set_shard(owner);
  response->set_original(std::move(*got->mutable_original()));
  response->set_thumbnail_png(std::move(*got->mutable_thumbnail_png()));
  if (got->has_lfd()) *response->mutable_lfd() = std::move(*got->mutable_lfd());
  return absl::OkStatus();
}

absl::Status GatewayServiceImpl::DoDelete(absl::Time deadline,
                                          const v1::DeleteModelRequest& request) {
  LB_RETURN_IF_ERROR(ValidateModelId(request.id()));
  const uint32_t owner = Owner(request.id());
  v1::DeleteRequest del;
  del.set_id(request.id());
  auto deleted = CallOne<v1::DeleteResponse>([&](Done<v1::DeleteResponse> done) {
    shards_[owner]->Delete(del, ShardDeadline(deadline, options_.shard_timeout), std::move(done));
  });
  if (!deleted.ok()) {
    if (absl::IsNotFound(deleted.status())) {
      return absl::NotFoundError(absl::StrCat("no model with id '", request.id(), "'"));
    }
    return AboutShard(owner, deleted.status());
  }
  return absl::OkStatus();
}

absl::Status GatewayServiceImpl::DoListModels(absl::Time deadline,
                                              const v1::ListModelsRequest& request,
                                              v1::ListModelsResponse* response) {
  const uint32_t limit = request.limit() == 0 ? kDefaultListLimit : request.limit();
  if (limit > kMaxListLimit) {
    return absl::InvalidArgumentError(
        absl::StrCat("limit ", limit, " is too large; at most ", kMaxListLimit));
  }
  const uint32_t shard_count = static_cast<uint32_t>(shards_.size());
  LB_ASSIGN_OR_RETURN(PageToken position, DecodePageToken(request.page_token(), shard_count));
  // Walk the shards in order, each in id order, until the page is full.
  while (position.shard < shard_count) {
    const uint32_t remaining = limit - static_cast<uint32_t>(response->models_size());
    if (remaining == 0) break;
    v1::ListRequest list;
    list.set_start_after(position.start_after);
    list.set_limit(remaining);
    auto page = CallOne<v1::ListResponse>([&](Done<v1::ListResponse> done) {
      shards_[position.shard]->List(list, ShardDeadline(deadline, options_.shard_timeout),
                                    std::move(done));
    });
    if (!page.ok()) return AboutShard(position.shard, page.status());
    for (v1::ModelMeta& meta : *page->mutable_models()) {
      meta.set_shard(position.shard);
      position.start_after = meta.id();
      *response->add_models() = std::move(meta);
    }
    if (!page->more()) {
      ++position.shard;
      position.start_after.clear();
    } else if (page->models_size() == 0) {
      return absl::InternalError(
          absl::StrCat(ShardName(position.shard), " said more models follow but sent none"));
    }
  }
  if (position.shard < shard_count) response->set_next_page_token(EncodePageToken(position));
  return absl::OkStatus();
}

void GatewayServiceImpl::DoClusterStatus(absl::Time deadline,
                                         v1::ClusterStatusResponse* response) {
  const absl::Time status_deadline = ShardDeadline(deadline, options_.status_timeout);
  // The descriptor's (and the shape service's) health checks run while the shards answer.
  HealthProbe descriptor_probe(descriptor_health_.get(), status_deadline);
  HealthProbe shape_probe(shape_health_.get(), status_deadline);
  auto stats = CallAll<v1::ShardStatsResponse>(
      shards_.size(), [&](size_t i, Done<v1::ShardStatsResponse> done) {
        shards_[i]->Stats(v1::ShardStatsRequest(), status_deadline, std::move(done));
      });
  uint64_t total = 0;
  for (size_t i = 0; i < stats.size(); ++i) {
    v1::ShardStatus* status = response->add_shards();
    status->set_shard(static_cast<uint32_t>(i));
    status->set_address(addresses_[i]);
    if (stats[i].ok()) {
      status->set_up(true);
      status->set_model_count(stats[i]->model_count());
      status->set_index_bytes(stats[i]->index_bytes());
      status->set_disk_bytes(stats[i]->disk_bytes());
      total += stats[i]->model_count();
    } else {
      status->set_up(false);
      status->set_error(absl::StrCat(absl::StatusCodeToString(stats[i].status().code()), ": ",
                                     std::string(stats[i].status().message())));
    }
  }
  response->set_shape_address(options_.shape_address);
  response->set_shape_up(shape_probe.Serving());
  response->set_model_count(total);
  response->set_descriptor_address(options_.descriptor_address);
  response->set_descriptor_up(descriptor_probe.Serving());
}

// ------------------------------------------------------------------------ gRPC shell

grpc::Status GatewayServiceImpl::Ingest(grpc::ServerContext* ctx,
                                        const v1::IngestRequest* request,
                                        v1::IngestResponse* response) {
  service::RequestLog log(kService, "Ingest", ctx);
  log.Add("filename", request->mesh().filename());
  const absl::Status status = DoIngest(CallerDeadline(ctx), *request, response);
  if (status.ok()) {
    log.Add("id", response->id());
    log.Add("shard", response->shard());
    log.Add("extract_ms", response->extract_ms());
    log.Add("store_ms", response->store_ms());
    if (response->skeleton_ms() > 0) log.Add("skeleton_ms", response->skeleton_ms());
  }
  return log.Done(service::ToGrpcStatus(status));
}

grpc::Status GatewayServiceImpl::Search(grpc::ServerContext* ctx,
                                        const v1::SearchRequest* request,
                                        v1::SearchResponse* response) {
  service::RequestLog log(kService, "Search", ctx);
  const absl::Status status = DoSearch(ctx, CallerDeadline(ctx), *request, response);
  if (status.ok()) {
    log.Add("hits", response->hits_size());
    log.Add("answered", response->shards_answered());
    log.Add("describe_ms", response->describe_ms());
    if (request->query_case() == v1::SearchRequest::kMesh) log.Add("eroded", response->query_eroded());
    log.Add("search_ms", response->search_ms());
    if (request->skeleton_weight() > 0) log.Add("skeleton_reranked", response->skeleton_reranked());
  }
  return log.Done(service::ToGrpcStatus(status));
}

grpc::Status GatewayServiceImpl::GetModel(grpc::ServerContext* ctx,
                                          const v1::GetModelRequest* request,
                                          v1::GetModelResponse* response) {
  service::RequestLog log(kService, "GetModel", ctx);
  log.Add("id", request->id());
  return log.Done(service::ToGrpcStatus(DoGetModel(CallerDeadline(ctx), *request, response)));
}

grpc::Status GatewayServiceImpl::ListModels(grpc::ServerContext* ctx,
                                            const v1::ListModelsRequest* request,
                                            v1::ListModelsResponse* response) {
  service::RequestLog log(kService, "ListModels", ctx);
  return log.Done(service::ToGrpcStatus(DoListModels(CallerDeadline(ctx), *request, response)));
}

grpc::Status GatewayServiceImpl::Delete(grpc::ServerContext* ctx,
                                        const v1::DeleteModelRequest* request,
                                        v1::DeleteModelResponse* response) {
  service::RequestLog log(kService, "Delete", ctx);
  log.Add("id", request->id());
  return log.Done(service::ToGrpcStatus(DoDelete(CallerDeadline(ctx), *request)));
}

grpc::Status GatewayServiceImpl::ClusterStatus(grpc::ServerContext* ctx,
                                               const v1::ClusterStatusRequest* request,
                                               v1::ClusterStatusResponse* response) {
  service::RequestLog log(kService, "ClusterStatus", ctx);
  DoClusterStatus(CallerDeadline(ctx), response);
  return log.Done(grpc::Status::OK);
}

}  // namespace lightbone::gateway
