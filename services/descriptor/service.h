// File: service.h
//
// The gRPC shell of the descriptor service. Extraction renders with OSMesa, one context
// per thread, so the heavy work runs on a fixed pool of `workers` threads (their
// thread_local renderers are the only contexts ever created) while gRPC's threads only
// wait. A call whose deadline passes or that the client cancels stops waiting at once
// with DEADLINE_EXCEEDED or CANCELLED; if its job has not started yet it is skipped.
#ifndef LIGHTBONE_SERVICES_DESCRIPTOR_SERVICE_H_
#define LIGHTBONE_SERVICES_DESCRIPTOR_SERVICE_H_

#include <atomic>
#include <cstdint>
#include <memory>

#include "common/lfd/descriptor.h"
#include "lightbone/v1/descriptor.grpc.pb.h"

namespace lightbone::descriptor {

class WorkerPool;

class DescriptorServiceImpl final : public v1::DescriptorService::Service {
 public:
  // `workers` <= 0 means the hardware concurrency.
  // `options` applies to every Extract (e.g. which rasterizer draws the silhouettes).
  explicit DescriptorServiceImpl(int workers, lfd::ExtractOptions options = {});
  ~DescriptorServiceImpl() override;

  int workers() const;
  // Jobs dropped unstarted because their call had died while they waited (for tests and
  // logs).
  int64_t skipped_jobs() const { return skipped_->load(); }

  grpc::Status Extract(grpc::ServerContext* ctx, const v1::ExtractRequest* request,
                       v1::ExtractResponse* response) override;
  grpc::Status ExtractSketch(grpc::ServerContext* ctx, const v1::ExtractSketchRequest* request,
                             v1::ExtractSketchResponse* response) override;
  grpc::Status Thumbnail(grpc::ServerContext* ctx, const v1::ThumbnailRequest* request,
                         v1::ThumbnailResponse* response) override;

 private:
  lfd::ExtractOptions options_;
  std::unique_ptr<WorkerPool> pool_;
  std::shared_ptr<std::atomic<int64_t>> skipped_ = std::make_shared<std::atomic<int64_t>>(0);
};

}  // namespace lightbone::descriptor

#endif  // LIGHTBONE_SERVICES_DESCRIPTOR_SERVICE_H_
