// The gateway over a real in-process cluster: three shard services (lightbone_shard_service
// on temporary RocksDB folders) and a descriptor service, each a gRPC server on
// 127.0.0.1:0, and the gateway service called through its in-process channel. Real meshes
// (CGAL samples and furniture OBJs) are ingested once per test process.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/lfd/layout.h"
#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/service/server.h"
#include "gtest/gtest.h"
#include "lightbone/v1/gateway.grpc.pb.h"
#include "services/descriptor/service.h"
#include "services/gateway/fanout.h"
#include "services/gateway/routing.h"
#include "services/gateway/service.h"
#include "services/shard/handlers.h"
#include "services/shard/service.h"
#include "tests/util/test_data.h"

namespace lightbone::gateway {
namespace {

namespace fs = std::filesystem;
using Clock = std::chrono::steady_clock;

constexpr int kShards = 3;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

struct Model {
  std::string id;    // empty: derived by the gateway from the file name
  std::string path;
};

std::vector<Model> Models() {
  const std::string f = testing::FurnitureRoot() + "/Scopia/scopia/";
  return {{"cube", testing::CgalMesh("cube.off")},
          {"pig", testing::CgalMesh("pig.off")},
          {"elephant", testing::CgalMesh("elephant.off")},
          {"", testing::CgalMesh("cow.off")},  // id derived: "cow"
          {"chair", f + "chair/chair.obj"},
          {"cup", f + "cup/cup.obj"},
          {"round-table", f + "round-table/round-table.obj"}};
}

struct ShardProcess {
  std::string dir;
  std::unique_ptr<shard::ShardState> state;
  std::unique_ptr<shard::ShardServiceImpl> service;
  std::unique_ptr<grpc::Server> server;
  std::string address;
};

struct Cluster {
  std::unique_ptr<descriptor::DescriptorServiceImpl> descriptor;
  std::unique_ptr<grpc::Server> descriptor_server;
  std::vector<ShardProcess> shards;
  std::unique_ptr<GatewayServiceImpl> gateway;
  std::unique_ptr<grpc::Server> gateway_server;
  std::unique_ptr<v1::GatewayService::Stub> stub;
  std::vector<double> ingest_ms;
};

Cluster* cluster = nullptr;

service::ServerOptions Options(const std::string& name) {
  service::ServerOptions options;
  options.name = name;
  options.address = "127.0.0.1:0";
  return options;
}

class ClusterTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (const Model& m : Models()) {
      ASSERT_TRUE(testing::Exists(m.path)) << testing::MissingDataHint(m.path);
    }
    cluster = new Cluster;
    cluster->descriptor = std::make_unique<descriptor::DescriptorServiceImpl>(2);
    auto started = service::StartServer(Options("descriptor"), {cluster->descriptor.get()});
    ASSERT_TRUE(started.ok()) << started.status();
    cluster->descriptor_server = std::move(started->server);
    const std::string descriptor_address = "127.0.0.1:" + std::to_string(started->port);

    std::vector<std::unique_ptr<ShardClient>> clients;
    const std::string base = ::testing::TempDir() + "/lightbone_cluster_test_" +
                             std::to_string(::getpid());
    for (int i = 0; i < kShards; ++i) {
      ShardProcess& shard = cluster->shards.emplace_back();
      shard.dir = base + "/shard" + std::to_string(i);
      fs::remove_all(shard.dir);
      auto state = shard::OpenShard(shard.dir);
      ASSERT_TRUE(state.ok()) << state.status();
      shard.state = std::move(state).value();
      shard.service = std::make_unique<shard::ShardServiceImpl>(shard.state.get());
      auto s = service::StartServer(Options("shard"), {shard.service.get()});
      ASSERT_TRUE(s.ok()) << s.status();
      shard.server = std::move(s->server);
      shard.address = "127.0.0.1:" + std::to_string(s->port);
      clients.push_back(NewGrpcShardClient(shard.address, MakeChannel(shard.address, 64 << 20)));
    }
    GatewayOptions options;
    options.descriptor_address = descriptor_address;
    options.shard_timeout = absl::Seconds(10);
    cluster->gateway = std::make_unique<GatewayServiceImpl>(
        options, MakeChannel(descriptor_address, 64 << 20), std::move(clients));
    auto g = service::StartServer(Options("gateway"), {cluster->gateway.get()});
    ASSERT_TRUE(g.ok()) << g.status();
    cluster->gateway_server = std::move(g->server);
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(64 << 20);
    args.SetMaxSendMessageSize(64 << 20);
    cluster->stub = v1::GatewayService::NewStub(cluster->gateway_server->InProcessChannel(args));

    for (const Model& m : Models()) {
      v1::IngestRequest request;
      request.mutable_mesh()->set_data(testing::ReadFileBytes(m.path));
      request.mutable_mesh()->set_filename(fs::path(m.path).filename().string());
      request.set_id(m.id);
      request.add_tags("test");
      v1::IngestResponse response;
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
      const auto start = Clock::now();
      const grpc::Status status = cluster->stub->Ingest(&ctx, request, &response);
      cluster->ingest_ms.push_back(MsSince(start));
      ASSERT_TRUE(status.ok()) << m.path << ": " << status.error_message();
      const std::string expected_id = m.id.empty() ? "cow" : m.id;
      EXPECT_EQ(response.id(), expected_id);
      EXPECT_EQ(response.shard(), ShardForId(expected_id, kShards));
      EXPECT_GT(response.face_count(), 0u);
    }
    double total = 0;
    for (double ms : cluster->ingest_ms) total += ms;
    std::printf("[ timing ] ingest: %zu models, mean %.1f ms per ingest (wall, in-process)\n",
                cluster->ingest_ms.size(), total / cluster->ingest_ms.size());
  }

  static void TearDownTestSuite() {
    if (cluster == nullptr) return;
    const auto now = std::chrono::system_clock::now();
    if (cluster->gateway_server) cluster->gateway_server->Shutdown(now);
    for (ShardProcess& s : cluster->shards) {
      if (s.server) s.server->Shutdown(now);
    }
    if (cluster->descriptor_server) cluster->descriptor_server->Shutdown(now);
    std::string dir = cluster->shards.empty() ? "" : fs::path(cluster->shards[0].dir).parent_path().string();
    delete cluster;
    cluster = nullptr;
    if (!dir.empty()) fs::remove_all(dir);
  }

  static grpc::Status Search(const v1::SearchRequest& request, v1::SearchResponse* response) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(60));
    return cluster->stub->Search(&ctx, request, response);
  }

  static v1::SearchRequest MeshQuery(const std::string& path, uint32_t k) {
    v1::SearchRequest request;
    request.mutable_mesh()->set_data(testing::ReadFileBytes(path));
    request.mutable_mesh()->set_filename(fs::path(path).filename().string());
    request.set_k(k);
    request.set_allow_partial(true);
    return request;
  }
};

TEST_F(ClusterTest, SearchByIngestedMeshFindsItselfFirst) {
  const size_t n = Models().size();
  std::vector<double> query_ms;
  for (const Model& m : Models()) {
    const std::string id = m.id.empty() ? "cow" : m.id;
    v1::SearchResponse response;
    const auto start = Clock::now();
    const grpc::Status status = Search(MeshQuery(m.path, 20), &response);
    query_ms.push_back(MsSince(start));
    ASSERT_TRUE(status.ok()) << status.error_message();
    ASSERT_EQ(response.hits_size(), static_cast<int>(n)) << "k > catalogue returns all";
    EXPECT_EQ(response.hits(0).id(), id);
    // The same bytes give the same descriptor, so the distance to itself is exactly 0.
    EXPECT_EQ(response.hits(0).distance(), 0.0) << id;
    EXPECT_GT(response.hits(1).distance(), 0.0) << id;
    for (int i = 1; i < response.hits_size(); ++i) {
      EXPECT_LE(response.hits(i - 1).distance(), response.hits(i).distance());
    }
    EXPECT_FALSE(response.partial());
    EXPECT_EQ(response.shards_answered(), static_cast<uint32_t>(kShards));
    EXPECT_EQ(response.shards_total(), static_cast<uint32_t>(kShards));
    EXPECT_EQ(response.failures_size(), 0);
  }
  double total = 0;
  for (double ms : query_ms) total += ms;
  std::printf("[ timing ] search by mesh: mean %.1f ms per query (describe + fan-out)\n",
              total / query_ms.size());
}

TEST_F(ClusterTest, SearchByModelIdExcludesItself) {
  std::vector<double> query_ms;
  for (const Model& m : Models()) {
    const std::string id = m.id.empty() ? "cow" : m.id;
    v1::SearchRequest request;
    request.set_model_id(id);
    request.set_k(100);
    v1::SearchResponse response;
    const auto start = Clock::now();
    const grpc::Status status = Search(request, &response);
    query_ms.push_back(MsSince(start));
    ASSERT_TRUE(status.ok()) << status.error_message();
    EXPECT_EQ(response.hits_size(), static_cast<int>(Models().size()) - 1);
    for (const v1::Hit& hit : response.hits()) EXPECT_NE(hit.id(), id);
  }
  double total = 0;
  for (double ms : query_ms) total += ms;
  std::printf("[ timing ] search by model_id: mean %.2f ms per query (Get + fan-out)\n",
              total / query_ms.size());
}

TEST_F(ClusterTest, RotatedScaledCopyFindsItsOriginal) {
  for (const char* name : {"pig", "elephant"}) {
    auto mesh = mesh::LoadMeshFile(testing::CgalMesh(std::string(name) + ".off"));
    ASSERT_TRUE(mesh.ok()) << mesh.status();
    // A random rotation (axis-angle from a seeded generator), a uniform scale and a shift.
    std::mt19937 rng(std::hash<std::string>{}(name) & 0xffff);
    std::normal_distribution<float> normal;
    std::array<float, 3> axis = {normal(rng), normal(rng), normal(rng)};
    const float len = std::sqrt(axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2]);
    for (float& a : axis) a /= len;
    const float angle = std::uniform_real_distribution<float>(0.5f, 2.5f)(rng);
    const float c = std::cos(angle), s = std::sin(angle), t = 1 - c;
    const float x = axis[0], y = axis[1], z = axis[2];
    const float scale = 3.7f;
    std::array<float, 9> linear = {t * x * x + c,     t * x * y - s * z, t * x * z + s * y,
                                   t * x * y + s * z, t * y * y + c,     t * y * z - s * x,
                                   t * x * z - s * y, t * y * z + s * x, t * z * z + c};
    for (float& v : linear) v *= scale;
    mesh::Transform(linear, {4.f, -2.f, 9.f}, &*mesh);
    v1::SearchRequest request;
    request.mutable_mesh()->set_data(mesh::ToOffString(*mesh));
    request.mutable_mesh()->set_filename("rotated.off");
    request.set_k(3);
    v1::SearchResponse response;
    const grpc::Status status = Search(request, &response);
    ASSERT_TRUE(status.ok()) << status.error_message();
    ASSERT_GE(response.hits_size(), 2);
    EXPECT_EQ(response.hits(0).id(), name) << "rotated by " << angle << " rad";
  }
}

TEST_F(ClusterTest, ThumbnailsOfTopHits) {
  v1::SearchRequest request = MeshQuery(testing::CgalMesh("cube.off"), 3);
  request.set_want_thumbnails(true);
  v1::SearchResponse response;
  ASSERT_TRUE(Search(request, &response).ok());
  ASSERT_EQ(response.hits_size(), 3);
  for (const v1::Hit& hit : response.hits()) {
    ASSERT_GT(hit.thumbnail_png().size(), 8u) << hit.id();
    EXPECT_EQ(hit.thumbnail_png().substr(1, 3), "PNG") << hit.id();
  }
}

TEST_F(ClusterTest, GetModelListAndStatus) {
  v1::GetModelRequest get;
  get.set_id("pig");
  get.set_want_original(true);
  get.set_want_thumbnail(true);
  get.set_want_descriptor(true);
  v1::GetModelResponse model;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(cluster->stub->GetModel(&ctx, get, &model).ok());
  }
  EXPECT_EQ(model.meta().id(), "pig");
  EXPECT_EQ(model.meta().name(), "pig");  // name defaults to the id
  EXPECT_EQ(model.meta().filename(), "pig.off");
  EXPECT_EQ(model.original(), testing::ReadFileBytes(testing::CgalMesh("pig.off")));
  EXPECT_EQ(model.meta().file_size(), model.original().size());
  EXPECT_EQ(model.meta().shard(), ShardForId("pig", kShards));
  ASSERT_EQ(model.meta().tags_size(), 1);
  EXPECT_EQ(model.meta().tags(0), "test");
  EXPECT_EQ(model.lfd().data().size(), 4800u);
  EXPECT_FALSE(model.thumbnail_png().empty());

  // Pages of 2 walk every model exactly once, shard by shard.
  std::vector<std::string> listed;
  std::string token;
  int pages = 0;
  do {
    v1::ListModelsRequest list;
    list.set_limit(2);
    list.set_page_token(token);
    v1::ListModelsResponse page;
    grpc::ClientContext ctx;
    const grpc::Status status = cluster->stub->ListModels(&ctx, list, &page);
    ASSERT_TRUE(status.ok()) << status.error_message();
    ASSERT_LE(page.models_size(), 2);
    for (const v1::ModelMeta& m : page.models()) {
      listed.push_back(m.id());
      EXPECT_EQ(m.shard(), ShardForId(m.id(), kShards)) << m.id();
    }
    token = page.next_page_token();
    ASSERT_LT(++pages, 20) << "paging does not end";
  } while (!token.empty());
  std::sort(listed.begin(), listed.end());
  std::vector<std::string> expected;
  for (const Model& m : Models()) expected.push_back(m.id.empty() ? "cow" : m.id);
  std::sort(expected.begin(), expected.end());
  EXPECT_EQ(listed, expected);

  v1::ClusterStatusResponse status;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(cluster->stub->ClusterStatus(&ctx, v1::ClusterStatusRequest(), &status).ok());
  }
  EXPECT_EQ(status.model_count(), Models().size());
  EXPECT_TRUE(status.descriptor_up());
  ASSERT_EQ(status.shards_size(), kShards);
  for (const v1::ShardStatus& s : status.shards()) {
    EXPECT_TRUE(s.up()) << s.error();
    EXPECT_EQ(s.address(), cluster->shards[s.shard()].address);
  }
}

TEST_F(ClusterTest, DuplicateOverwriteAndDelete) {
  const std::string path = testing::CgalMesh("cube.off");
  v1::IngestRequest request;
  request.mutable_mesh()->set_data(testing::ReadFileBytes(path));
  request.mutable_mesh()->set_filename("cube.off");
  request.set_id("cube");
  v1::IngestResponse response;
  {
    grpc::ClientContext ctx;
    const grpc::Status status = cluster->stub->Ingest(&ctx, request, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::ALREADY_EXISTS);
    EXPECT_NE(status.error_message().find("cube"), std::string::npos) << status.error_message();
  }
  request.set_overwrite(true);
  request.set_name("Cube");
  {
    grpc::ClientContext ctx;
    const grpc::Status status = cluster->stub->Ingest(&ctx, request, &response);
    ASSERT_TRUE(status.ok()) << status.error_message();
    EXPECT_TRUE(response.replaced());
  }
  // A temporary model: stored, found, deleted, gone.
  request.set_id("cube-copy");
  request.set_overwrite(false);
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(cluster->stub->Ingest(&ctx, request, &response).ok());
  }
  v1::DeleteModelRequest del;
  del.set_id("cube-copy");
  v1::DeleteModelResponse deleted;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(cluster->stub->Delete(&ctx, del, &deleted).ok());
  }
  {
    grpc::ClientContext ctx;
    EXPECT_EQ(cluster->stub->Delete(&ctx, del, &deleted).error_code(),
              grpc::StatusCode::NOT_FOUND);
  }
  v1::SearchRequest search;
  search.set_model_id("cube");
  search.set_k(50);
  v1::SearchResponse found;
  ASSERT_TRUE(Search(search, &found).ok());
  for (const v1::Hit& hit : found.hits()) EXPECT_NE(hit.id(), "cube-copy");
}

// A model stored with a descriptor of an older version (as a catalogue written before a
// descriptor change): no shard indexes it, so ingesting it again without overwrite is no
// duplicate: it is described anew, replaced, and found; then it is a duplicate again.
TEST_F(ClusterTest, StaleDescriptorVersionIsReplacedWithoutOverwrite) {
  const std::string id = "stale-cube";
  const uint32_t owner = ShardForId(id, kShards);
  index::ModelRecord stale;
  stale.id = id;
  v1::ModelMeta meta;
  meta.set_id(id);
  stale.meta = meta.SerializeAsString();
  stale.descriptor.assign(lfd::kDescriptorBytes, '\0');
  stale.descriptor_version = lfd::kDescriptorVersion - 1;
  ASSERT_TRUE(cluster->shards[owner].state->store->Put(stale, false, nullptr).ok());

  v1::IngestRequest request;
  request.mutable_mesh()->set_data(testing::ReadFileBytes(testing::CgalMesh("cube.off")));
  request.mutable_mesh()->set_filename("cube.off");
  request.set_id(id);
  v1::IngestResponse response;
  {
    grpc::ClientContext ctx;
    const grpc::Status status = cluster->stub->Ingest(&ctx, request, &response);
    ASSERT_TRUE(status.ok()) << status.error_message();
    EXPECT_TRUE(response.replaced());
  }
  v1::SearchRequest search;
  search.set_model_id("cube");
  search.set_k(50);
  v1::SearchResponse found;
  ASSERT_TRUE(Search(search, &found).ok());
  bool hit = false;
  for (const v1::Hit& h : found.hits()) hit = hit || h.id() == id;
  EXPECT_TRUE(hit) << "the re-described model is indexed";
  {
    grpc::ClientContext ctx;
    EXPECT_EQ(cluster->stub->Ingest(&ctx, request, &response).error_code(),
              grpc::StatusCode::ALREADY_EXISTS);
  }
  v1::DeleteModelRequest del;
  del.set_id(id);
  v1::DeleteModelResponse deleted;
  grpc::ClientContext ctx;
  EXPECT_TRUE(cluster->stub->Delete(&ctx, del, &deleted).ok());
}

TEST_F(ClusterTest, BadInputsNameTheProblem) {
  struct Case {
    const char* what;
    v1::SearchRequest request;
    grpc::StatusCode code;
  };
  std::vector<Case> cases;
  {
    v1::SearchRequest r;
    r.mutable_mesh()->set_data("this is not a mesh at all \x01\x02\x03");
    r.mutable_mesh()->set_filename("garbage.off");
    cases.push_back({"garbage mesh", r, grpc::StatusCode::INVALID_ARGUMENT});
  }
  {
    v1::SearchRequest r;
    r.mutable_mesh()->set_filename("empty.obj");
    cases.push_back({"empty mesh", r, grpc::StatusCode::INVALID_ARGUMENT});
  }
  {
    v1::SearchRequest r;
    r.set_model_id("no-such-model");
    cases.push_back({"unknown id", r, grpc::StatusCode::NOT_FOUND});
  }
  {
    v1::SearchRequest r;
    r.set_model_id("pig");
    r.set_k(10001);
    cases.push_back({"k too big", r, grpc::StatusCode::INVALID_ARGUMENT});
  }
  {
    v1::SearchRequest r;
    cases.push_back({"no query", r, grpc::StatusCode::INVALID_ARGUMENT});
  }
  {
    v1::SearchRequest r;
    r.mutable_sketch();
    cases.push_back({"sketch without images", r, grpc::StatusCode::INVALID_ARGUMENT});
  }
  for (const Case& c : cases) {
    v1::SearchResponse response;
    const grpc::Status status = Search(c.request, &response);
    EXPECT_EQ(status.error_code(), c.code) << c.what << ": " << status.error_message();
    EXPECT_FALSE(status.error_message().empty()) << c.what;
  }
  // Ingest of garbage and of an empty file, and an unusable id.
  v1::IngestRequest ingest;
  ingest.mutable_mesh()->set_data("solid nonsense\nendsolid");
  ingest.mutable_mesh()->set_filename("bad.stl");
  v1::IngestResponse response;
  {
    grpc::ClientContext ctx;
    const grpc::Status status = cluster->stub->Ingest(&ctx, ingest, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
  }
  ingest.mutable_mesh()->clear_data();
  {
    grpc::ClientContext ctx;
    const grpc::Status status = cluster->stub->Ingest(&ctx, ingest, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
    EXPECT_NE(status.error_message().find("empty"), std::string::npos) << status.error_message();
  }
  ingest.mutable_mesh()->set_data(testing::ReadFileBytes(testing::CgalMesh("cube.off")));
  ingest.set_id(std::string("bad\nid"));
  {
    grpc::ClientContext ctx;
    const grpc::Status status = cluster->stub->Ingest(&ctx, ingest, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << status.error_message();
  }
  v1::GetModelRequest get;
  get.set_id("no-such-model");
  v1::GetModelResponse got;
  {
    grpc::ClientContext ctx;
    const grpc::Status status = cluster->stub->GetModel(&ctx, get, &got);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::NOT_FOUND);
    EXPECT_NE(status.error_message().find("no-such-model"), std::string::npos);
  }
  v1::ListModelsRequest list;
  list.set_page_token("99:x");
  v1::ListModelsResponse listed;
  {
    grpc::ClientContext ctx;
    EXPECT_EQ(cluster->stub->ListModels(&ctx, list, &listed).error_code(),
              grpc::StatusCode::INVALID_ARGUMENT);
  }
}

// Runs last in the file: it stops a shard for the rest of this process.
TEST_F(ClusterTest, ZStoppedShardGivesPartialAnswerOrError) {
  const uint32_t victim = ShardForId("pig", kShards);
  cluster->shards[victim].server->Shutdown(std::chrono::system_clock::now());

  v1::SearchRequest request;
  request.set_model_id("elephant");
  if (ShardForId("elephant", kShards) == victim) request.set_model_id("chair");
  request.set_k(20);
  request.set_allow_partial(true);
  request.set_shard_timeout_ms(2000);
  if (ShardForId(request.model_id(), kShards) == victim) GTEST_SKIP() << "query owner stopped";
  v1::SearchResponse response;
  const grpc::Status status = Search(request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_TRUE(response.partial());
  EXPECT_EQ(response.shards_answered(), static_cast<uint32_t>(kShards - 1));
  EXPECT_EQ(response.shards_total(), static_cast<uint32_t>(kShards));
  ASSERT_EQ(response.failures_size(), 1);
  EXPECT_EQ(response.failures(0).shard(), victim);
  EXPECT_EQ(response.failures(0).address(), cluster->shards[victim].address);
  EXPECT_FALSE(response.failures(0).message().empty());
  for (const v1::Hit& hit : response.hits()) {
    EXPECT_NE(ShardForId(hit.id(), kShards), victim) << hit.id() << " from the stopped shard";
  }

  request.set_allow_partial(false);
  v1::SearchResponse strict;
  const grpc::Status failed = Search(request, &strict);
  EXPECT_EQ(failed.error_code(), grpc::StatusCode::UNAVAILABLE) << failed.error_message();
  EXPECT_NE(failed.error_message().find("shard " + std::to_string(victim)), std::string::npos)
      << failed.error_message();

  // Models owned by the stopped shard report it; the status shows it down.
  v1::GetModelRequest get;
  get.set_id("pig");
  v1::GetModelResponse got;
  {
    grpc::ClientContext ctx;
    EXPECT_EQ(cluster->stub->GetModel(&ctx, get, &got).error_code(),
              grpc::StatusCode::UNAVAILABLE);
  }
  v1::ClusterStatusResponse status_response;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(cluster->stub->ClusterStatus(&ctx, {}, &status_response).ok());
  }
  EXPECT_FALSE(status_response.shards(victim).up());
  EXPECT_FALSE(status_response.shards(victim).error().empty());
}

}  // namespace
}  // namespace lightbone::gateway
