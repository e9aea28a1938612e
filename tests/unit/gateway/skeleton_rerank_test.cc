// The skeleton signature through a real in-process cluster: a descriptor service, two
// shards (RocksDB in temporary folders), a shape service and two gateways, one with the
// shape service (--shape) and one without, each a gRPC server on 127.0.0.1:0. CGAL meshes
// are ingested once through the first gateway; searches re-ranked by LightField +
// skeleton (SearchRequest.skeleton_weight) are checked against the formula of
// common/skeleton/signature.h and against the plain LightField answers.
#include <grpcpp/grpcpp.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include "common/service/server.h"
#include "gtest/gtest.h"
#include "lightbone/v1/gateway.grpc.pb.h"
#include "lightbone/v1/shard.grpc.pb.h"
#include "services/descriptor/service.h"
#include "services/gateway/fanout.h"
#include "services/gateway/service.h"
#include "services/shape/service.h"
#include "services/shard/handlers.h"
#include "services/shard/service.h"
#include "tests/util/test_data.h"

namespace lightbone::gateway {
namespace {

namespace fs = std::filesystem;

constexpr double kWeight = 0.3;

// id -> CGAL mesh; "pig-bare" is the pig again, ingested without a skeleton.
const std::vector<std::pair<std::string, std::string>>& Models() {
  static const auto* models = new std::vector<std::pair<std::string, std::string>>{
      {"pig", "pig.off"},     {"cow", "cow.off"},   {"elephant", "elephant.off"},
      {"eight", "eight.off"}, {"hand", "hand.off"}, {"camel", "camel.off"},
      {"pig-bare", "pig.off"}};
  return *models;
}

service::ServerOptions Options(const std::string& name) {
  service::ServerOptions options;
  options.name = name;
  options.address = "127.0.0.1:0";
  return options;
}

struct Shard {
  std::unique_ptr<shard::ShardState> state;
  std::unique_ptr<shard::ShardServiceImpl> service;
  std::unique_ptr<grpc::Server> server;
  std::string address;
};

struct Cluster {
  std::string dir;
  std::unique_ptr<descriptor::DescriptorServiceImpl> descriptor;
  std::unique_ptr<grpc::Server> descriptor_server;
  std::unique_ptr<shape::ShapeServiceImpl> shape;
  std::unique_ptr<grpc::Server> shape_server;
  std::vector<Shard> shards;
  // [0] with the shape service, [1] without.
  std::unique_ptr<GatewayServiceImpl> gateway[2];
  std::unique_ptr<grpc::Server> gateway_server[2];
  std::unique_ptr<v1::GatewayService::Stub> stub[2];
  std::map<std::string, v1::IngestResponse> ingested;
};

Cluster* cluster = nullptr;

class SkeletonRerankTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    for (const auto& [id, file] : Models()) {
      ASSERT_TRUE(testing::Exists(testing::CgalMesh(file)))
          << testing::MissingDataHint(testing::CgalMesh(file));
    }
    cluster = new Cluster;
    cluster->descriptor = std::make_unique<descriptor::DescriptorServiceImpl>(2);
    auto d = service::StartServer(Options("descriptor"), {cluster->descriptor.get()});
    ASSERT_TRUE(d.ok()) << d.status();
    cluster->descriptor_server = std::move(d->server);
    const std::string descriptor_address = "127.0.0.1:" + std::to_string(d->port);
    cluster->shape = std::make_unique<shape::ShapeServiceImpl>();
    auto s = service::StartServer(Options("shape"), {cluster->shape.get()});
    ASSERT_TRUE(s.ok()) << s.status();
    cluster->shape_server = std::move(s->server);
    const std::string shape_address = "127.0.0.1:" + std::to_string(s->port);

    cluster->dir = ::testing::TempDir() + "/lightbone_skeleton_rerank_" + std::to_string(::getpid());
    fs::remove_all(cluster->dir);
    for (int i = 0; i < 2; ++i) {
      Shard& shard = cluster->shards.emplace_back();
      auto state = shard::OpenShard(cluster->dir + "/shard" + std::to_string(i));
      ASSERT_TRUE(state.ok()) << state.status();
      shard.state = std::move(state).value();
      shard.service = std::make_unique<shard::ShardServiceImpl>(shard.state.get());
      auto started = service::StartServer(Options("shard"), {shard.service.get()});
      ASSERT_TRUE(started.ok()) << started.status();
      shard.server = std::move(started->server);
      shard.address = "127.0.0.1:" + std::to_string(started->port);
    }
    for (int g = 0; g < 2; ++g) {
      std::vector<std::unique_ptr<ShardClient>> clients;
      for (const Shard& shard : cluster->shards) {
        clients.push_back(NewGrpcShardClient(shard.address, MakeChannel(shard.address, 64 << 20)));
      }
      GatewayOptions options;
      options.descriptor_address = descriptor_address;
      options.shard_timeout = absl::Seconds(20);
      if (g == 0) options.shape_address = shape_address;
      cluster->gateway[g] = std::make_unique<GatewayServiceImpl>(
          options, MakeChannel(descriptor_address, 64 << 20), std::move(clients),
          g == 0 ? MakeChannel(shape_address, 64 << 20) : nullptr);
      auto started = service::StartServer(Options("gateway"), {cluster->gateway[g].get()});
      ASSERT_TRUE(started.ok()) << started.status();
      cluster->gateway_server[g] = std::move(started->server);
      grpc::ChannelArguments args;
      args.SetMaxReceiveMessageSize(64 << 20);
      cluster->stub[g] =
          v1::GatewayService::NewStub(cluster->gateway_server[g]->InProcessChannel(args));
    }
    for (const auto& [id, file] : Models()) {
      v1::IngestRequest request;
      request.mutable_mesh()->set_data(testing::ReadFileBytes(testing::CgalMesh(file)));
      request.mutable_mesh()->set_filename(file);
      request.set_id(id);
      request.set_skip_skeleton(id == "pig-bare");
      v1::IngestResponse response;
      grpc::ClientContext ctx;
      ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
      const grpc::Status status = cluster->stub[0]->Ingest(&ctx, request, &response);
      ASSERT_TRUE(status.ok()) << id << ": " << status.error_message();
      cluster->ingested[id] = response;
    }
  }

  static void TearDownTestSuite() {
    if (cluster == nullptr) return;
    const auto now = std::chrono::system_clock::now();
    for (auto& server : cluster->gateway_server)
      if (server) server->Shutdown(now);
    for (Shard& s : cluster->shards)
      if (s.server) s.server->Shutdown(now);
    if (cluster->shape_server) cluster->shape_server->Shutdown(now);
    if (cluster->descriptor_server) cluster->descriptor_server->Shutdown(now);
    const std::string dir = cluster->dir;
    delete cluster;
    cluster = nullptr;
    fs::remove_all(dir);
  }

  static grpc::Status Search(int gateway, const v1::SearchRequest& request,
                             v1::SearchResponse* response) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + std::chrono::seconds(120));
    return cluster->stub[gateway]->Search(&ctx, request, response);
  }

  static v1::SearchRequest ById(const std::string& id, double weight, uint32_t depth = 0) {
    v1::SearchRequest request;
    request.set_model_id(id);
    request.set_k(100);
    request.set_skeleton_weight(weight);
    request.set_rerank_depth(depth);
    return request;
  }
};

TEST_F(SkeletonRerankTest, IngestStoresTheSignatureBesideTheDescriptor) {
  for (const auto& [id, file] : Models()) {
    const v1::IngestResponse& r = cluster->ingested.at(id);
    v1::GetModelRequest get;
    get.set_id(id);
    v1::GetModelResponse model;
    grpc::ClientContext ctx;
    ASSERT_TRUE(cluster->stub[0]->GetModel(&ctx, get, &model).ok());
    if (id == "pig-bare") {
      EXPECT_FALSE(r.skeleton_stored());
      EXPECT_TRUE(r.skeleton_error().empty()) << "skipped, not failed";
      EXPECT_EQ(r.skeleton_ms(), 0);
      EXPECT_FALSE(model.meta().has_skeleton());
      continue;
    }
    EXPECT_TRUE(r.skeleton_stored()) << id << ": " << r.skeleton_error();
    EXPECT_GT(r.skeleton_ms(), 0) << id;
    ASSERT_TRUE(model.meta().has_skeleton()) << id;
    EXPECT_EQ(model.meta().skeleton().values_size(), 21) << id;
    EXPECT_EQ(model.meta().skeleton().version(), 1u);
    EXPECT_EQ(model.meta().skeleton().method(), "rbf");
    double bins = 0;
    for (int k = 0; k < 16; ++k) bins += model.meta().skeleton().values(k);
    EXPECT_NEAR(bins, 1.0, 1e-4) << id;
  }
  // The eight's signature counts its two cycles, the elephant's its three.
  v1::GetModelRequest get;
  v1::GetModelResponse eight, elephant;
  get.set_id("eight");
  grpc::ClientContext c1, c2;
  ASSERT_TRUE(cluster->stub[0]->GetModel(&c1, get, &eight).ok());
  get.set_id("elephant");
  ASSERT_TRUE(cluster->stub[0]->GetModel(&c2, get, &elephant).ok());
  EXPECT_NEAR(eight.meta().skeleton().values(18), std::log1p(2.0), 1e-5);
  EXPECT_NEAR(elephant.meta().skeleton().values(18), std::log1p(3.0), 1e-5);
}

TEST_F(SkeletonRerankTest, ReRankedDistancesFollowTheCombinedFormula) {
  v1::SearchResponse plain, mixed;
  ASSERT_TRUE(Search(0, ById("cow", 0), &plain).ok());
  const grpc::Status status = Search(0, ById("cow", kWeight), &mixed);
  ASSERT_TRUE(status.ok()) << status.error_message();
  EXPECT_FALSE(plain.skeleton_reranked());
  ASSERT_TRUE(mixed.skeleton_reranked()) << mixed.skeleton_note();
  EXPECT_NE(mixed.skeleton_note().find("5 with a skeleton signature"), std::string::npos)
      << mixed.skeleton_note();
  // A permutation of the same hits (every other model; the query is excluded).
  ASSERT_EQ(mixed.hits_size(), static_cast<int>(Models().size()) - 1);
  ASSERT_EQ(plain.hits_size(), mixed.hits_size());
  std::map<std::string, double> lfd;
  for (const v1::Hit& h : plain.hits()) lfd[h.id()] = h.distance();
  std::vector<double> lfd_values;
  for (const v1::Hit& h : mixed.hits()) {
    ASSERT_TRUE(lfd.count(h.id())) << h.id();
    EXPECT_DOUBLE_EQ(h.lightfield_distance(), lfd[h.id()]) << h.id();
    EXPECT_FALSE(h.has_skeleton()) << "signatures are not sent to clients";
    lfd_values.push_back(h.lightfield_distance());
  }
  std::nth_element(lfd_values.begin(), lfd_values.begin() + lfd_values.size() / 2, lfd_values.end());
  const double median = lfd_values[lfd_values.size() / 2];
  for (int i = 0; i < mixed.hits_size(); ++i) {
    const v1::Hit& h = mixed.hits(i);
    ASSERT_GT(median, 0);
    EXPECT_NEAR(h.distance(), h.lightfield_distance() / median + kWeight * h.skeleton_distance(), 1e-9)
        << h.id();
    if (i > 0) {
      EXPECT_LE(mixed.hits(i - 1).distance(), h.distance());
    }
    if (h.id() == "pig-bare") {
      EXPECT_DOUBLE_EQ(h.skeleton_distance(), 1.0) << "no signature: the median";
    } else {
      EXPECT_GE(h.skeleton_distance(), 0.0);
    }
  }
}

TEST_F(SkeletonRerankTest, AMeshQueryGetsItsSkeletonThroughTheShapeService) {
  v1::SearchRequest request;
  request.mutable_mesh()->set_data(testing::ReadFileBytes(testing::CgalMesh("elephant.off")));
  request.mutable_mesh()->set_filename("elephant.off");
  request.set_k(3);
  request.set_skeleton_weight(kWeight);
  v1::SearchResponse response;
  const grpc::Status status = Search(0, request, &response);
  ASSERT_TRUE(status.ok()) << status.error_message();
  ASSERT_TRUE(response.skeleton_reranked()) << response.skeleton_note();
  ASSERT_EQ(response.hits_size(), 3);
  // The stored elephant: the same descriptor and the same skeleton (the extraction is
  // deterministic), so both parts of its distance are zero.
  EXPECT_EQ(response.hits(0).id(), "elephant");
  EXPECT_NEAR(response.hits(0).lightfield_distance(), 0.0, 1e-9);
  EXPECT_NEAR(response.hits(0).skeleton_distance(), 0.0, 1e-9);
  // Without a shape service the gateway cannot describe a mesh query's skeleton.
  v1::SearchResponse refused;
  const grpc::Status no_shape = Search(1, request, &refused);
  EXPECT_EQ(no_shape.error_code(), grpc::StatusCode::FAILED_PRECONDITION);
  EXPECT_NE(no_shape.error_message().find("--shape"), std::string::npos) << no_shape.error_message();
  // A query by id needs no shape service: the stored signature is the query's.
  v1::SearchResponse by_id;
  ASSERT_TRUE(Search(1, ById("elephant", kWeight), &by_id).ok());
  EXPECT_TRUE(by_id.skeleton_reranked());
}

TEST_F(SkeletonRerankTest, AShallowReRankKeepsTheRestInLightFieldOrder) {
  v1::SearchResponse plain, mixed;
  ASSERT_TRUE(Search(0, ById("hand", 0), &plain).ok());
  ASSERT_TRUE(Search(0, ById("hand", kWeight, 3), &mixed).ok());
  ASSERT_TRUE(mixed.skeleton_reranked());
  EXPECT_NE(mixed.skeleton_note().find("top 3"), std::string::npos) << mixed.skeleton_note();
  ASSERT_EQ(plain.hits_size(), mixed.hits_size());
  std::set<std::string> head_plain, head_mixed;
  for (int i = 0; i < 3; ++i) {
    head_plain.insert(plain.hits(i).id());
    head_mixed.insert(mixed.hits(i).id());
  }
  EXPECT_EQ(head_plain, head_mixed) << "only the top 3 are re-ordered";
  for (int i = 3; i < mixed.hits_size(); ++i) {
    EXPECT_EQ(mixed.hits(i).id(), plain.hits(i).id());
    EXPECT_LT(mixed.hits(i - 1).distance(), mixed.hits(i).distance());
  }
}

TEST_F(SkeletonRerankTest, QueriesWithoutASkeletonAreAnsweredByLightFieldAndSaySo) {
  v1::SearchResponse plain, bare;
  ASSERT_TRUE(Search(0, ById("pig-bare", 0), &plain).ok());
  ASSERT_TRUE(Search(0, ById("pig-bare", kWeight), &bare).ok());
  EXPECT_FALSE(bare.skeleton_reranked());
  EXPECT_NE(bare.skeleton_note().find("without a skeleton signature"), std::string::npos)
      << bare.skeleton_note();
  ASSERT_EQ(plain.hits_size(), bare.hits_size());
  for (int i = 0; i < plain.hits_size(); ++i) {
    EXPECT_EQ(plain.hits(i).id(), bare.hits(i).id());
    EXPECT_DOUBLE_EQ(plain.hits(i).distance(), bare.hits(i).distance());
  }
}

TEST_F(SkeletonRerankTest, ClusterStatusReportsTheShapeService) {
  v1::ClusterStatusResponse with, without;
  grpc::ClientContext c0, c1;
  ASSERT_TRUE(cluster->stub[0]->ClusterStatus(&c0, v1::ClusterStatusRequest(), &with).ok());
  ASSERT_TRUE(cluster->stub[1]->ClusterStatus(&c1, v1::ClusterStatusRequest(), &without).ok());
  EXPECT_FALSE(with.shape_address().empty());
  EXPECT_TRUE(with.shape_up());
  EXPECT_TRUE(without.shape_address().empty());
  EXPECT_FALSE(without.shape_up());
  EXPECT_EQ(with.model_count(), Models().size());
}

TEST_F(SkeletonRerankTest, BadReRankRequestsAreRefusedWithAReason) {
  struct Case {
    v1::SearchRequest request;
    grpc::StatusCode code;
    std::string words;
  };
  std::vector<Case> cases;
  cases.push_back({ById("cow", -0.1), grpc::StatusCode::INVALID_ARGUMENT, "skeleton_weight"});
  cases.push_back({ById("cow", std::nan("")), grpc::StatusCode::INVALID_ARGUMENT, "skeleton_weight"});
  cases.push_back({ById("cow", 11), grpc::StatusCode::INVALID_ARGUMENT, "skeleton_weight"});
  cases.push_back({ById("cow", kWeight, 5000), grpc::StatusCode::INVALID_ARGUMENT, "rerank_depth"});
  cases.push_back({ById("no-such-model", kWeight), grpc::StatusCode::NOT_FOUND, "no-such-model"});
  v1::SearchRequest sketch;
  sketch.mutable_sketch()->add_images("not even a png");
  sketch.set_skeleton_weight(kWeight);
  cases.push_back({sketch, grpc::StatusCode::INVALID_ARGUMENT, "sketch"});
  for (const Case& c : cases) {
    v1::SearchResponse response;
    const grpc::Status status = Search(0, c.request, &response);
    EXPECT_EQ(status.error_code(), c.code) << status.error_message();
    EXPECT_NE(status.error_message().find(c.words), std::string::npos) << status.error_message();
  }
}

TEST_F(SkeletonRerankTest, AShardRefusesAMalformedSignature) {
  auto stub = v1::ShardService::NewStub(
      grpc::CreateChannel(cluster->shards[0].address, grpc::InsecureChannelCredentials()));
  // A valid descriptor copied from a stored model.
  v1::GetModelRequest get;
  get.set_id("cow");
  get.set_want_descriptor(true);
  v1::GetModelResponse cow;
  grpc::ClientContext c0;
  ASSERT_TRUE(cluster->stub[0]->GetModel(&c0, get, &cow).ok());
  for (int variant = 0; variant < 3; ++variant) {
    v1::PutRequest put;
    put.mutable_meta()->set_id("bad-signature");
    *put.mutable_lfd() = cow.lfd();
    v1::SkeletonSignature* sig = put.mutable_meta()->mutable_skeleton();
    *sig = cow.meta().skeleton();
    if (variant == 0) sig->set_version(7);
    if (variant == 1) sig->mutable_values()->RemoveLast();
    if (variant == 2) sig->set_values(3, std::nanf(""));
    v1::PutResponse response;
    grpc::ClientContext ctx;
    const grpc::Status status = stub->Put(&ctx, put, &response);
    EXPECT_EQ(status.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << variant;
    EXPECT_NE(status.error_message().find("skeleton signature"), std::string::npos)
        << status.error_message();
  }
  v1::GetRequest check;
  check.set_id("bad-signature");
  v1::GetResponse none;
  grpc::ClientContext ctx;
  EXPECT_EQ(stub->Get(&ctx, check, &none).error_code(), grpc::StatusCode::NOT_FOUND)
      << "nothing was written";
}

}  // namespace
}  // namespace lightbone::gateway
