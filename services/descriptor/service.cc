#include "services/descriptor/service.h"

#include <algorithm>
#include <atomic>
#include <deque>
#include <functional>
#include <thread>
#include <vector>

#include "absl/status/status.h"
#include "absl/strings/str_cat.h"
#include "absl/synchronization/mutex.h"
#include "absl/synchronization/notification.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "common/service/grpc_status.h"
#include "common/service/server.h"
#include "services/descriptor/handlers.h"

namespace lightbone::descriptor {

// A fixed set of threads draining a FIFO of jobs.
class WorkerPool {
 public:
  explicit WorkerPool(int threads) {
    for (int i = 0; i < threads; ++i) threads_.emplace_back([this] { Run(); });
  }
  ~WorkerPool() {
    {
      absl::MutexLock lock(&mu_);
      stop_ = true;
    }
    for (std::thread& t : threads_) t.join();
  }
  int size() const { return static_cast<int>(threads_.size()); }

  void Submit(std::function<void()> job) {
    absl::MutexLock lock(&mu_);
    jobs_.push_back(std::move(job));
  }

 private:
  void Run() {
    while (true) {
      std::function<void()> job;
      {
        absl::MutexLock lock(&mu_);
        mu_.Await(absl::Condition(
            +[](WorkerPool* p) { return p->stop_ || !p->jobs_.empty(); }, this));
        if (jobs_.empty()) return;  // stopping and drained
        job = std::move(jobs_.front());
        jobs_.pop_front();
      }
      job();
    }
  }

  absl::Mutex mu_;
  std::deque<std::function<void()>> jobs_ ABSL_GUARDED_BY(mu_);
  bool stop_ ABSL_GUARDED_BY(mu_) = false;
  std::vector<std::thread> threads_;
};

namespace {

constexpr char kService[] = "lightbone-descriptor";

// OK while the call is alive; DEADLINE_EXCEEDED or CANCELLED once it is not.
absl::Status CheckAlive(grpc::ServerContext* ctx) {
  const auto deadline = ctx->deadline();
  const bool expired = deadline != std::chrono::system_clock::time_point::max() &&
                       std::chrono::system_clock::now() >= deadline;
  if (expired) return absl::DeadlineExceededError("deadline passed before the work finished");
  if (ctx->IsCancelled()) return absl::CancelledError("the client cancelled the call");
  return absl::OkStatus();
}

// Runs `work` on the pool and waits for it, giving up as soon as the call dies. `work`
// owns copies of what it reads: an abandoned job may still run after the call is gone.
template <typename Response, typename Work>
absl::Status RunOnPool(WorkerPool* pool, std::shared_ptr<std::atomic<int64_t>> skipped,
                       grpc::ServerContext* ctx, Work work, Response* response) {
  absl::Status alive = CheckAlive(ctx);
  if (!alive.ok()) return alive;
  struct Job {
    std::atomic<bool> abandoned{false};
    absl::Notification done;
    absl::Status status;
    Response response;
  };
  auto job = std::make_shared<Job>();
  pool->Submit([job, skipped, work = std::move(work)]() mutable {
    if (job->abandoned.load()) {
      skipped->fetch_add(1);
      job->status = absl::CancelledError("abandoned before it started");
    } else {
      job->status = work(&job->response);
    }
    job->done.Notify();
  });
  while (!job->done.WaitForNotificationWithTimeout(absl::Milliseconds(20))) {
    alive = CheckAlive(ctx);
    if (!alive.ok()) {
      job->abandoned.store(true);
      return alive;
    }
  }
  if (job->status.ok()) response->Swap(&job->response);
  return job->status;
}

}  // namespace

DescriptorServiceImpl::DescriptorServiceImpl(int workers, lfd::ExtractOptions options)
    : options_(options),
      pool_(std::make_unique<WorkerPool>(
          workers > 0 ? workers : std::max(1u, std::thread::hardware_concurrency()))) {}

DescriptorServiceImpl::~DescriptorServiceImpl() = default;

int DescriptorServiceImpl::workers() const { return pool_->size(); }

grpc::Status DescriptorServiceImpl::Extract(grpc::ServerContext* ctx,
                                            const v1::ExtractRequest* request,
                                            v1::ExtractResponse* response) {
  service::RequestLog log(kService, "Extract", ctx);
  log.Add("filename", request->mesh().filename());
  log.Add("bytes", static_cast<double>(request->mesh().data().size()));
  const absl::Status status = RunOnPool(
      pool_.get(), skipped_, ctx,
      [req = *request, options = options_](v1::ExtractResponse* out) {
        return HandleExtract(req, out, options);
      },
      response);
  if (status.ok()) {
    log.Add("faces", static_cast<double>(response->face_count()));
    log.Add("extract_ms", response->extract_ms());
  }
  return log.Done(service::ToGrpcStatus(status));
}

grpc::Status DescriptorServiceImpl::ExtractSketch(grpc::ServerContext* ctx,
                                                  const v1::ExtractSketchRequest* request,
                                                  v1::ExtractSketchResponse* response) {
  service::RequestLog log(kService, "ExtractSketch", ctx);
  log.Add("images", static_cast<double>(request->images_size()));
  const absl::Status status = RunOnPool(
      pool_.get(), skipped_, ctx,
      [req = *request](v1::ExtractSketchResponse* out) {
        return HandleExtractSketch(req, out);
      },
      response);
  return log.Done(service::ToGrpcStatus(status));
}

grpc::Status DescriptorServiceImpl::Thumbnail(grpc::ServerContext* ctx,
                                              const v1::ThumbnailRequest* request,
                                              v1::ThumbnailResponse* response) {
  service::RequestLog log(kService, "Thumbnail", ctx);
  log.Add("filename", request->mesh().filename());
  const absl::Status status = RunOnPool(
      pool_.get(), skipped_, ctx,
      [req = *request](v1::ThumbnailResponse* out) { return HandleThumbnail(req, out); },
      response);
  return log.Done(service::ToGrpcStatus(status));
}

}  // namespace lightbone::descriptor
