// lightbone-gateway: Lightbone's public API (protos/lightbone/v1/gateway.proto). Stateless:
// any number may run behind a gRPC load balancer. Shard i is the i-th address of --shards;
// only ever append to that list (see routing.h).
#include <cstdio>
#include <string>
#include <vector>

#include "absl/flags/flag.h"
#include "absl/flags/parse.h"
#include "absl/flags/usage.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_split.h"
#include "absl/strings/strip.h"
#include "absl/time/time.h"
#include "common/service/server.h"
#include "services/gateway/fanout.h"
#include "services/gateway/service.h"

ABSL_FLAG(std::string, addr, "127.0.0.1:50051", "host:port to listen on.");
ABSL_FLAG(std::string, descriptor, "127.0.0.1:50052", "Descriptor service host:port.");
ABSL_FLAG(std::string, shards, "",
          "Comma-separated shard host:port list; the position in the list is the shard "
          "number (required; append only).");
ABSL_FLAG(int, shard_timeout_ms, 5000, "Default deadline of each shard call, milliseconds.");
ABSL_FLAG(int, query_orientations, 1,
          "Mesh queries are described in this many camera orientations (1..16); each model "
          "scores the smallest distance over them. 1 = the stored descriptor only.");
ABSL_FLAG(int, query_erosion, 3,
          "Mesh queries with a rough surface (see --query_erosion_min_fold) are also described "
          "with their silhouettes eroded by this many pixels (0..16; 0 = never); each model "
          "scores the smallest distance over the descriptors. Helps queries with noisy "
          "surfaces (BENCHMARKS.md \"Robustness\").");
ABSL_FLAG(double, query_erosion_min_fold, 15,
          "A mesh query is rough, and gets the eroded descriptor, when a quarter of its edge "
          "length folds by more than this many degrees between neighbouring triangles "
          "(0..180; 0 = every query is).");
ABSL_FLAG(std::string, shape, "",
          "Shape service host:port (optional). With it each ingested model's skeleton "
          "signature is stored, and searches may re-rank by LightField + skeleton "
          "(SearchRequest.skeleton_weight).");
ABSL_FLAG(int, skeleton_timeout_ms, 30000,
          "Deadline of each skeleton extraction through --shape, milliseconds (an ingest whose "
          "skeleton runs out of time is stored without a signature).");
ABSL_FLAG(int, describe_timeout_ms, 120000,
          "Deadline of each descriptor-service call (extraction), milliseconds.");

int main(int argc, char** argv) {
  lightbone::service::BlockTerminationSignals();
  absl::SetProgramUsageMessage(
      "Lightbone gateway: routes, fans out and merges.\nUsage: lightbone-gateway "
      "--shards=HOST:PORT[,HOST:PORT...] [--addr=HOST:PORT] [--descriptor=HOST:PORT]");
  absl::ParseCommandLine(argc, argv);

  std::vector<std::string> shard_addresses;
  for (absl::string_view part : absl::StrSplit(absl::GetFlag(FLAGS_shards), ',')) {
    part = absl::StripAsciiWhitespace(part);
    if (!part.empty()) shard_addresses.emplace_back(part);
  }
  if (shard_addresses.empty()) {
    std::fprintf(stderr, "lightbone-gateway: --shards is required (comma-separated host:port)\n");
    return 2;
  }
  if (absl::GetFlag(FLAGS_shard_timeout_ms) <= 0 || absl::GetFlag(FLAGS_describe_timeout_ms) <= 0 ||
      absl::GetFlag(FLAGS_skeleton_timeout_ms) <= 0) {
    std::fprintf(stderr, "lightbone-gateway: timeouts must be positive\n");
    return 2;
  }

  if (absl::GetFlag(FLAGS_query_orientations) < 1 || absl::GetFlag(FLAGS_query_orientations) > 16) {
    std::fprintf(stderr, "lightbone-gateway: --query_orientations must be in [1, 16]\n");
    return 2;
  }

  const double min_fold = absl::GetFlag(FLAGS_query_erosion_min_fold);
  if (!(min_fold >= 0 && min_fold <= 180)) {
    std::fprintf(stderr, "lightbone-gateway: --query_erosion_min_fold must be in [0, 180]\n");
    return 2;
  }
  if (absl::GetFlag(FLAGS_query_erosion) < 0 || absl::GetFlag(FLAGS_query_erosion) > 16) {
    std::fprintf(stderr, "lightbone-gateway: --query_erosion must be in [0, 16]\n");
    return 2;
  }

  const auto options =
      lightbone::service::ServerOptionsFromFlags("lightbone-gateway", absl::GetFlag(FLAGS_addr));
  lightbone::gateway::GatewayOptions gateway_options;
  gateway_options.descriptor_address = absl::GetFlag(FLAGS_descriptor);
  gateway_options.shard_timeout = absl::Milliseconds(absl::GetFlag(FLAGS_shard_timeout_ms));
  gateway_options.describe_timeout = absl::Milliseconds(absl::GetFlag(FLAGS_describe_timeout_ms));
  gateway_options.query_orientations =
      static_cast<uint32_t>(absl::GetFlag(FLAGS_query_orientations));
  gateway_options.query_erosion = static_cast<uint32_t>(absl::GetFlag(FLAGS_query_erosion));
  gateway_options.query_erosion_min_fold_degrees = static_cast<float>(min_fold);
  gateway_options.shape_address = absl::GetFlag(FLAGS_shape);
  gateway_options.skeleton_timeout = absl::Milliseconds(absl::GetFlag(FLAGS_skeleton_timeout_ms));

  std::vector<std::unique_ptr<lightbone::gateway::ShardClient>> shards;
  for (const std::string& address : shard_addresses) {
    shards.push_back(lightbone::gateway::NewGrpcShardClient(
        address, lightbone::gateway::MakeChannel(address, options.max_message_bytes)));
  }
  lightbone::gateway::GatewayServiceImpl service(
      gateway_options,
      lightbone::gateway::MakeChannel(gateway_options.descriptor_address,
                                      options.max_message_bytes),
      std::move(shards),
      gateway_options.shape_address.empty()
          ? nullptr
          : lightbone::gateway::MakeChannel(gateway_options.shape_address,
                                            options.max_message_bytes));
  lightbone::service::LogEvent(
      "lightbone-gateway", "config",
      absl::StrCat("descriptor=", gateway_options.descriptor_address,
                   " shards=", absl::GetFlag(FLAGS_shards), " shape=",
                   gateway_options.shape_address.empty() ? "(none)" : gateway_options.shape_address,
                   " query_orientations=", gateway_options.query_orientations,
                   " query_erosion=", gateway_options.query_erosion, " query_erosion_min_fold=",
                   gateway_options.query_erosion_min_fold_degrees));
  const absl::Status status = lightbone::service::ServeUntilSignal(options, {&service});
  if (!status.ok()) {
    std::fprintf(stderr, "lightbone-gateway: %s\n", std::string(status.message()).c_str());
    return 1;
  }
  return 0;
}
