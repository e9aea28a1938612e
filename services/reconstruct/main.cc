// lightbone-reconstruct: scan reconstruction, simplification and progressive meshes (see
// protos/lightbone/v1/reconstruct.proto and docs/RECONSTRUCT.md). Stateless; CPU-bound.
#include <cstdio>
#include <string>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "common/service/server.h"
#include "services/reconstruct/handlers.h"
#include "services/reconstruct/service.h"

ABSL_FLAG(std::string, addr, "127.0.0.1:50152", "host:port to listen on.");

int main(int argc, char** argv) {
  lightbone::service::BlockTerminationSignals();
  absl::SetProgramUsageMessage(
      "Lightbone reconstruction service: scans -> mesh, simplification, progressive meshes.\n"
      "Usage: lightbone-reconstruct [--addr=HOST:PORT] [--threads=N] [--max_message_mb=N]");
  absl::ParseCommandLine(argc, argv);
  lightbone::reconstruct_service::ReconstructServiceImpl service;
  const auto options = lightbone::service::ServerOptionsFromFlags("lightbone-reconstruct",
                                                                  absl::GetFlag(FLAGS_addr));
  lightbone::service::LogEvent(
      "lightbone-reconstruct", "config",
      lightbone::reconstruct_service::HaveReconstruction() ? "reconstruction=yes"
                                                           : "reconstruction=no (Reconstruct is UNIMPLEMENTED)");
  const absl::Status status = lightbone::service::ServeUntilSignal(options, {&service});
  if (!status.ok()) {
    std::fprintf(stderr, "lightbone-reconstruct: %s\n", std::string(status.message()).c_str());
    return 1;
  }
  return 0;
}
