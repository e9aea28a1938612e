#include "common/service/server.h"

#include <grpcpp/ext/proto_server_reflection_plugin.h>
#include <grpcpp/health_check_service_interface.h>
#include <signal.h>

#include <cstdio>
#include <mutex>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/time/clock.h"
#include "absl/time/time.h"
#include "nlohmann/json.hpp"

ABSL_FLAG(int, max_message_mb, 64,
          "Largest request or reply message in MiB; larger ones get RESOURCE_EXHAUSTED.");
ABSL_FLAG(int, threads, 0,
          "Most calls served at once (0: gRPC's default); one more thread polls for calls.");
ABSL_FLAG(int, grace_ms, 5000, "How long in-flight calls may finish after SIGTERM.");

namespace lightbone::service {
namespace {

std::mutex& LogMutex() {
  static std::mutex mu;
  return mu;
}

void WriteLine(const std::string& line) {
  std::lock_guard<std::mutex> lock(LogMutex());
  std::fputs(line.c_str(), stderr);
  std::fputc('\n', stderr);
  std::fflush(stderr);
}

std::string Now() { return absl::FormatTime("%Y-%m-%dT%H:%M:%E3SZ", absl::Now(), absl::UTCTimeZone()); }

std::string Quote(std::string_view s) { return nlohmann::json(std::string(s)).dump(); }

}  // namespace

ServerOptions ServerOptionsFromFlags(std::string name, std::string address) {
  ServerOptions o;
  o.name = std::move(name);
  o.address = std::move(address);
  o.max_message_bytes = std::max(1, absl::GetFlag(FLAGS_max_message_mb)) << 20;
  o.max_threads = absl::GetFlag(FLAGS_threads);
  o.grace = std::chrono::milliseconds(std::max(0, absl::GetFlag(FLAGS_grace_ms)));
  return o;
}

absl::StatusOr<StartedServer> StartServer(const ServerOptions& options,
                                          const std::vector<grpc::Service*>& services) {
  grpc::EnableDefaultHealthCheckService(true);
  grpc::reflection::InitProtoReflectionServerBuilderPlugin();
  grpc::ServerBuilder builder;
  StartedServer started;
  builder.AddListeningPort(options.address, grpc::InsecureServerCredentials(), &started.port);
  builder.SetMaxReceiveMessageSize(options.max_message_bytes);
  builder.SetMaxSendMessageSize(options.max_message_bytes);
  if (options.max_threads > 0) {
    // The synchronous server's threads poll for calls and then serve them, so the quota
    // needs one thread beyond the calls served at once (with a quota of exactly 1 the
    // only thread polls and every call is refused as "Server Threadpool Exhausted").
    builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::NUM_CQS, 1);
    builder.SetSyncServerOption(grpc::ServerBuilder::SyncServerOption::MIN_POLLERS, 1);
    grpc::ResourceQuota quota(options.name);
    quota.SetMaxThreads(options.max_threads + 1);
    builder.SetResourceQuota(quota);
  }
  for (grpc::Service* s : services) builder.RegisterService(s);
  started.server = builder.BuildAndStart();
  if (!started.server || started.port == 0) {
    return absl::UnavailableError(
        absl::StrCat(options.name, ": cannot listen on ", options.address,
                     " (address in use or invalid?)"));
  }
  if (auto* health = started.server->GetHealthCheckService()) {
    health->SetServingStatus(true);
  }
  return started;
}

void BlockTerminationSignals() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGTERM);
  sigaddset(&set, SIGINT);
  pthread_sigmask(SIG_BLOCK, &set, nullptr);
}

absl::Status ServeUntilSignal(const ServerOptions& options,
                              const std::vector<grpc::Service*>& services) {
  BlockTerminationSignals();
  auto started = StartServer(options, services);
  if (!started.ok()) return started.status();
  grpc::Server* server = started->server.get();
  LogEvent(options.name, "listening",
           absl::StrCat(options.address, " (port ", started->port, ")"));

  std::thread waiter([&] {
    sigset_t set;
    sigemptyset(&set);
    sigaddset(&set, SIGTERM);
    sigaddset(&set, SIGINT);
    int sig = 0;
    sigwait(&set, &sig);
    LogEvent(options.name, "shutdown", absl::StrCat("signal ", sig, ", draining for ",
                                                    options.grace.count(), " ms"));
    if (auto* health = server->GetHealthCheckService()) health->SetServingStatus(false);
    server->Shutdown(std::chrono::system_clock::now() + options.grace);
  });
  server->Wait();
  waiter.join();
  LogEvent(options.name, "stopped", "");
  return absl::OkStatus();
}

RequestLog::RequestLog(std::string_view service, std::string_view method,
                       grpc::ServerContext* ctx)
    : service_(service), method_(method), start_(std::chrono::steady_clock::now()) {
  if (ctx != nullptr) peer_ = ctx->peer();
}

void RequestLog::Add(std::string_view key, std::string_view value) {
  absl::StrAppend(&extra_, ",", Quote(key), ":", Quote(value));
}

void RequestLog::Add(std::string_view key, double value) {
  absl::StrAppend(&extra_, ",", Quote(key), ":", absl::StrFormat("%.6g", value));
}

grpc::Status RequestLog::Done(const grpc::Status& status) {
  code_ = status.error_code();
  message_ = status.error_message();
  return status;
}

RequestLog::~RequestLog() {
  const double ms = std::chrono::duration<double, std::milli>(
                        std::chrono::steady_clock::now() - start_).count();
  std::string line = absl::StrCat(
      "{\"ts\":", Quote(Now()), ",\"svc\":", Quote(service_), ",\"method\":", Quote(method_),
      ",\"peer\":", Quote(peer_), ",\"code\":", code_, ",\"ms\":", absl::StrFormat("%.3f", ms));
  if (code_ != 0 && !message_.empty()) absl::StrAppend(&line, ",\"error\":", Quote(message_));
  absl::StrAppend(&line, extra_, "}");
  WriteLine(line);
}

void LogEvent(std::string_view name, std::string_view event, std::string_view detail) {
  WriteLine(absl::StrCat("{\"ts\":", Quote(Now()), ",\"svc\":", Quote(name),
                         ",\"event\":", Quote(event), ",\"detail\":", Quote(detail), "}"));
}

}  // namespace lightbone::service
