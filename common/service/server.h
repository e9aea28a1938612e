// File: server.h
//
// Shared server plumbing for every Lightbone binary: one place that builds a gRPC server
// with the standard health service, server reflection, message-size and thread limits,
// serves until SIGTERM or SIGINT, then shuts down gracefully; and RequestLog, which writes
// one structured JSON line per request to stderr.
#ifndef LIGHTBONE_COMMON_SERVICE_SERVER_H_
#define LIGHTBONE_COMMON_SERVICE_SERVER_H_

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace lightbone::service {

struct ServerOptions {
  std::string name;                        // binary name, for logs ("lightbone-shard")
  std::string address = "127.0.0.1:0";     // host:port to listen on
  int max_message_bytes = 64 << 20;        // larger requests get RESOURCE_EXHAUSTED
  int max_threads = 0;                     // calls served at once; 0: gRPC's default
  std::chrono::milliseconds grace{5000};   // in-flight calls get this long at shutdown
};

// Options filled from the common flags every server takes: --addr is left to the caller
// (its default differs per binary); --max_message_mb, --threads, --grace_ms.
ServerOptions ServerOptionsFromFlags(std::string name, std::string address);

// A started server and the port it bound (useful with port 0).
struct StartedServer {
  std::unique_ptr<grpc::Server> server;
  int port = 0;
};

// Builds and starts a server for `services` with health (every service's full name
// reported SERVING, plus "") and reflection. Does not block.
absl::StatusOr<StartedServer> StartServer(const ServerOptions& options,
                                          const std::vector<grpc::Service*>& services);

// Starts the server, logs a "listening" line, blocks until SIGTERM or SIGINT, marks the
// server NOT_SERVING, drains in-flight calls for options.grace, and returns.
// Call BlockTerminationSignals() first thing in main, before any thread starts.
absl::Status ServeUntilSignal(const ServerOptions& options,
                              const std::vector<grpc::Service*>& services);

// Blocks SIGTERM/SIGINT in the calling thread (and the threads it later creates), so the
// server's signal-waiting thread is the only one that receives them.
void BlockTerminationSignals();

// One structured log line per request: {"ts":...,"svc":...,"method":...,"peer":...,
// "code":...,"ms":...,<extra fields>}. Construct at the top of a handler, call Done().
class RequestLog {
 public:
  RequestLog(std::string_view service, std::string_view method, grpc::ServerContext* ctx);
  ~RequestLog();
  RequestLog(const RequestLog&) = delete;
  RequestLog& operator=(const RequestLog&) = delete;

  // Adds "key":value to the line (strings are JSON-escaped).
  void Add(std::string_view key, std::string_view value);
  void Add(std::string_view key, double value);
  // Records the outcome; returns `status` so a handler can `return log.Done(s);`.
  grpc::Status Done(const grpc::Status& status);

 private:
  std::string service_, method_, peer_, extra_;
  std::chrono::steady_clock::time_point start_;
  int code_ = -1;
  std::string message_;
};

// Writes a structured event line (for start-up, shutdown, progress) to stderr.
void LogEvent(std::string_view name, std::string_view event, std::string_view detail);

}  // namespace lightbone::service

#endif  // LIGHTBONE_COMMON_SERVICE_SERVER_H_
