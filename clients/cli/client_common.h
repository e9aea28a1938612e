// Pieces every `lightbone` command shares: the global options, error printing, file I/O and
// gRPC channels with Lightbone's message-size limits. Command groups live in their own files
// (main.cc: the catalogue; shape_commands.cc, reconstruct_commands.cc: the other services)
// and register their subcommands on the one CLI::App.
#pragma once

#include <grpcpp/grpcpp.h>

#include <chrono>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/status.h"
#include "absl/status/statusor.h"

namespace CLI {
class App;
}

namespace lightbone::cli {

inline constexpr int kMaxMessageBytes = 512 << 20;

struct Globals {
  std::string gateway = "localhost:50051";
  // Addresses of the services the gateway does not front; empty: derived from the gateway's
  // address (same host, the local stack's port layout) or $LIGHTBONE_SHAPE/$LIGHTBONE_RECONSTRUCT.
  std::string shape;
  std::string reconstruct;
  double timeout = 0;  // seconds; 0: each command's default
  bool json = false;
};

using Clock = std::chrono::steady_clock;

std::string CodeName(grpc::StatusCode code);
std::string Describe(const grpc::Status& status);
// Print "lightbone: error: ..." on stderr and return the process exit code 1.
int Fail(const std::string& message);
int Fail(const grpc::Status& status, const std::string& what);
double MsSince(Clock::time_point start);

absl::StatusOr<std::string> ReadFile(const std::string& path);
absl::Status WriteFile(const std::string& path, const std::string& data);
// Makes sure `path` can be written before any long call whose result goes there: creates
// its parent folders and tries to open it (a file that did not exist is removed again).
// Empty paths are fine (no output asked for).
absl::Status PrepareOutput(const std::string& path);

std::shared_ptr<grpc::Channel> Channel(const std::string& address);
// A client context whose deadline is --timeout, or default_seconds when it is unset.
std::unique_ptr<grpc::ClientContext> CallContext(const Globals& globals, double default_seconds);

// The address of a service at `offset` from the gateway's port on the gateway's host (the
// local stack's layout, deploy/local/stack.sh), unless `explicit_address` is set.
inline constexpr int kShapePortOffset = 100;
inline constexpr int kReconstructPortOffset = 101;
std::string ServiceAddress(const Globals& globals, const std::string& explicit_address, int offset);

// A subcommand and what runs it once the command line is parsed (returns the exit code).
struct Command {
  CLI::App* sub = nullptr;
  std::function<int()> run;
};

// Subcommand groups defined outside main.cc. Each adds its subcommands to `app` and appends
// them to `commands`; their `run` reads `globals`, which is complete once parsing is done.
void AddShapeCommands(CLI::App& app, Globals& globals, std::vector<Command>& commands);
void AddReconstructCommands(CLI::App& app, Globals& globals, std::vector<Command>& commands);

}  // namespace lightbone::cli
