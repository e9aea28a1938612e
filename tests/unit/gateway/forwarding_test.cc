// What the gateway asks of the descriptor service and sends to the shards for the
// query-side options: a gateway with query_orientations = 3 and query_erosion = 2 (rough
// queries only, the default fold angle) over a real descriptor service and one real shard (RocksDB in a temporary folder), the shard
// reached through a recording ShardClient that keeps a copy of every ShardSearchRequest
// before forwarding it unchanged. Real meshes: CGAL samples.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/lfd/layout.h"
#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/service/server.h"
#include "gtest/gtest.h"
#include "lightbone/v1/gateway.grpc.pb.h"
#include "services/descriptor/service.h"
#include "services/gateway/fanout.h"
#include "services/gateway/service.h"
#include "services/shard/handlers.h"
#include "services/shard/service.h"
#include "tests/util/test_data.h"

namespace lightbone::gateway {
namespace {

namespace fs = std::filesystem;

// Forwards every call to `inner`, keeping the search requests.
class RecordingShardClient : public ShardClient {
 public:
  explicit RecordingShardClient(std::unique_ptr<ShardClient> inner) : inner_(std::move(inner)) {}
  const std::string& address() const override { return inner_->address(); }
  void Put(const v1::PutRequest& r, absl::Time d, Done<v1::PutResponse> done) override {
    inner_->Put(r, d, std::move(done));
  }
  void Get(const v1::GetRequest& r, absl::Time d, Done<v1::GetResponse> done) override {
    inner_->Get(r, d, std::move(done));
  }
  void Delete(const v1::DeleteRequest& r, absl::Time d, Done<v1::DeleteResponse> done) override {
    inner_->Delete(r, d, std::move(done));
  }
  void Search(const v1::ShardSearchRequest& r, absl::Time d,
              Done<v1::ShardSearchResponse> done) override {
    {
      std::lock_guard<std::mutex> lock(mu_);
      searches_.push_back(r);
    }
    inner_->Search(r, d, std::move(done));
  }
  void List(const v1::ListRequest& r, absl::Time d, Done<v1::ListResponse> done) override {
    inner_->List(r, d, std::move(done));
  }
  void Stats(const v1::ShardStatsRequest& r, absl::Time d, Done<v1::ShardStatsResponse> done) override {
    inner_->Stats(r, d, std::move(done));
  }
  v1::ShardSearchRequest Last() {
    std::lock_guard<std::mutex> lock(mu_);
    return searches_.empty() ? v1::ShardSearchRequest() : searches_.back();
  }

 private:
  std::unique_ptr<ShardClient> inner_;
  std::mutex mu_;
  std::vector<v1::ShardSearchRequest> searches_;
};

service::ServerOptions Options(const std::string& name) {
  service::ServerOptions options;
  options.name = name;
  options.address = "127.0.0.1:0";
  return options;
}

v1::SearchRequest MeshQuery(const std::string& data, const std::string& filename) {
  v1::SearchRequest request;
  request.mutable_mesh()->set_data(data);
  request.mutable_mesh()->set_filename(filename);
  request.set_k(5);
  return request;
}

TEST(GatewayForwarding, QueryOrientationsAndExhaustiveReachTheShard) {
  for (const char* name : {"pig.off", "cow.off", "elephant.off"}) {
    ASSERT_TRUE(testing::Exists(testing::CgalMesh(name)))
        << testing::MissingDataHint(testing::CgalMesh(name));
  }
  descriptor::DescriptorServiceImpl descriptor(1);
  auto ds = service::StartServer(Options("descriptor"), {&descriptor});
  ASSERT_TRUE(ds.ok()) << ds.status();
  const std::string descriptor_address = "127.0.0.1:" + std::to_string(ds->port);

  const std::string dir = ::testing::TempDir() + "/lightbone_forwarding_test_" +
                          std::to_string(::getpid());
  fs::remove_all(dir);
  auto state = shard::OpenShard(dir);
  ASSERT_TRUE(state.ok()) << state.status();
  shard::ShardServiceImpl shard_service(state->get());
  auto ss = service::StartServer(Options("shard"), {&shard_service});
  ASSERT_TRUE(ss.ok()) << ss.status();
  const std::string shard_address = "127.0.0.1:" + std::to_string(ss->port);
  auto recording = std::make_unique<RecordingShardClient>(
      NewGrpcShardClient(shard_address, MakeChannel(shard_address, 64 << 20)));
  RecordingShardClient* recorder = recording.get();
  std::vector<std::unique_ptr<ShardClient>> clients;
  clients.push_back(std::move(recording));

  GatewayOptions options;
  options.descriptor_address = descriptor_address;
  options.shard_timeout = absl::Seconds(20);
  options.query_orientations = 3;
  options.query_erosion = 2;
  GatewayServiceImpl gateway(options, MakeChannel(descriptor_address, 64 << 20), std::move(clients));
  auto gs = service::StartServer(Options("gateway"), {&gateway});
  ASSERT_TRUE(gs.ok()) << gs.status();
  auto stub = v1::GatewayService::NewStub(gs->server->InProcessChannel(grpc::ChannelArguments()));
  auto call = [&](const v1::SearchRequest& request, v1::SearchResponse* response) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    return stub->Search(&ctx, request, response);
  };

  for (const char* name : {"pig.off", "cow.off", "elephant.off"}) {
    v1::IngestRequest request;
    request.mutable_mesh()->set_data(testing::ReadFileBytes(testing::CgalMesh(name)));
    request.mutable_mesh()->set_filename(name);
    v1::IngestResponse response;
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    ASSERT_TRUE(stub->Ingest(&ctx, request, &response).ok()) << name;
  }

  // A rotated, scaled copy of the pig: the shard gets the stored-style descriptor plus 2
  // turned ones (the pig's surface is smooth: no eroded one), and exhaustive as asked;
  // the pig comes first.
  auto pig = mesh::LoadMeshFile(testing::CgalMesh("pig.off"));
  ASSERT_TRUE(pig.ok()) << pig.status();
  mesh::TriangleMesh posed = *pig;
  const float c = std::cos(0.7f), s = std::sin(0.7f);
  mesh::Transform({3 * c, -3 * s, 0, 3 * s, 3 * c, 0, 0, 0, 3}, {5, -2, 1}, &posed);
  v1::SearchRequest query = MeshQuery(mesh::ToOffString(posed), "posed.off");
  query.set_exhaustive(true);
  v1::SearchResponse answer;
  grpc::Status status = call(query, &answer);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_GT(answer.hits_size(), 0);
  EXPECT_EQ(answer.hits(0).id(), "pig");
  EXPECT_FALSE(answer.query_eroded());
  EXPECT_LT(answer.query_fold_degrees(), 15);
  v1::ShardSearchRequest sent = recorder->Last();
  EXPECT_EQ(sent.lfd().data().size(), lfd::kDescriptorBytes);
  ASSERT_EQ(sent.extra_lfd_size(), 2);
  for (const auto& extra : sent.extra_lfd()) {
    EXPECT_EQ(extra.data().size(), lfd::kDescriptorBytes);
    EXPECT_NE(extra.data(), sent.lfd().data());
  }
  EXPECT_TRUE(sent.exhaustive());

  // Not exhaustive unless asked.
  query.set_exhaustive(false);
  ASSERT_TRUE(call(query, &answer).ok());
  EXPECT_FALSE(recorder->Last().exhaustive());
  EXPECT_EQ(recorder->Last().extra_lfd_size(), 2);

  // The same copy with the paper's vertex noise is rough: the eroded descriptor follows
  // the turned ones, and the pig still comes first.
  auto noisy = mesh::JitterVertices(posed, 7);
  ASSERT_TRUE(noisy.ok()) << noisy.status();
  v1::SearchRequest rough = MeshQuery(mesh::ToOffString(*noisy), "noisy.off");
  ASSERT_TRUE(call(rough, &answer).ok());
  ASSERT_GT(answer.hits_size(), 0);
  EXPECT_EQ(answer.hits(0).id(), "pig");
  EXPECT_TRUE(answer.query_eroded());
  EXPECT_GT(answer.query_fold_degrees(), 15);
  sent = recorder->Last();
  ASSERT_EQ(sent.extra_lfd_size(), 3);
  for (const auto& extra : sent.extra_lfd()) EXPECT_NE(extra.data(), sent.lfd().data());

  // A stored model as the query: its stored descriptor only (no mesh to turn).
  v1::SearchRequest by_id;
  by_id.set_model_id("pig");
  by_id.set_k(5);
  by_id.set_exhaustive(true);
  ASSERT_TRUE(call(by_id, &answer).ok());
  EXPECT_EQ(recorder->Last().extra_lfd_size(), 0);
  EXPECT_TRUE(recorder->Last().exhaustive());

  const auto now = std::chrono::system_clock::now();
  gs->server->Shutdown(now);
  ss->server->Shutdown(now);
  ds->server->Shutdown(now);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lightbone::gateway
