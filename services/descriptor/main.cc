// lightbone-descriptor: turns meshes and sketches into LightField descriptors and
// thumbnails (see protos/lightbone/v1/descriptor.proto). Stateless; run as many as needed.
#include <cstdio>
#include <string>
#include <thread>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "common/service/server.h"
#include "services/descriptor/service.h"

ABSL_FLAG(std::string, addr, "127.0.0.1:50052", "host:port to listen on.");
ABSL_FLAG(int, workers, 0,
          "Extractions run at once, each with its own OSMesa context (0: one per core).");
ABSL_FLAG(std::string, silhouette_renderer, "raster",
          "Rasterizer of the descriptor's silhouettes: raster (Lightbone's scan converter, "
          "6-10x less CPU) or osmesa (OpenGL through OSMesa); both give the same images up "
          "to edge pixels. Descriptors made either way can be mixed in one catalogue.");

int main(int argc, char** argv) {
  lightbone::service::BlockTerminationSignals();
  absl::SetProgramUsageMessage(
      "Lightbone descriptor service: LightField descriptors, sketch features and "
      "thumbnails.\nUsage: lightbone-descriptor [--addr=HOST:PORT] [--workers=N] [--silhouette_renderer=raster|osmesa]");
  absl::ParseCommandLine(argc, argv);
  const auto renderer =
      lightbone::lfd::ParseSilhouetteRenderer(absl::GetFlag(FLAGS_silhouette_renderer));
  if (!renderer.ok()) {
    std::fprintf(stderr, "lightbone-descriptor: %s\n", std::string(renderer.status().message()).c_str());
    return 2;
  }
  lightbone::lfd::ExtractOptions extract;
  extract.silhouettes = *renderer;
  lightbone::descriptor::DescriptorServiceImpl service(absl::GetFlag(FLAGS_workers), extract);
  const auto options = lightbone::service::ServerOptionsFromFlags("lightbone-descriptor",
                                                                  absl::GetFlag(FLAGS_addr));
  lightbone::service::LogEvent("lightbone-descriptor", "config",
                               absl::StrCat("workers=", service.workers(), " silhouette_renderer=",
                                            absl::GetFlag(FLAGS_silhouette_renderer)));
  const absl::Status status = lightbone::service::ServeUntilSignal(options, {&service});
  if (!status.ok()) {
    std::fprintf(stderr, "lightbone-descriptor: %s\n", std::string(status.message()).c_str());
    return 1;
  }
  return 0;
}
