// lightbone-shape: RBF implicit surfaces, skeletons (RBF, DCG), curvature, silhouettes and
// prong features of meshes (see protos/lightbone/v1/shape.proto). Stateless.
#include <cstdio>
#include <string>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "common/service/server.h"
#include "services/shape/service.h"

ABSL_FLAG(std::string, addr, "127.0.0.1:50151", "host:port to listen on.");

int main(int argc, char** argv) {
  lightbone::service::BlockTerminationSignals();
  absl::SetProgramUsageMessage(
      "Lightbone shape service: RBF implicit surfaces, skeletons, curvature, silhouettes, "
      "prongs.\nUsage: lightbone-shape [--addr=HOST:PORT] [--threads=N] [--max_message_mb=M]");
  absl::ParseCommandLine(argc, argv);
  lightbone::shape::ShapeServiceImpl service;
  const auto options =
      lightbone::service::ServerOptionsFromFlags("lightbone-shape", absl::GetFlag(FLAGS_addr));
  const absl::Status status = lightbone::service::ServeUntilSignal(options, {&service});
  if (!status.ok()) {
    std::fprintf(stderr, "lightbone-shape: %s\n", std::string(status.message()).c_str());
    return 1;
  }
  return 0;
}
