// The shard service on real LightField descriptors: CGAL sample meshes described with
// common/lfd, stored through the RPCs with their original files, then found again after a
// restart — by their own descriptor and by a rotated, scaled, moved copy's.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "common/lfd/descriptor.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"
#include "common/service/server.h"
#include "lightbone/v1/shard.grpc.pb.h"
#include "services/shard/handlers.h"
#include "services/shard/service.h"
#include "tests/util/test_data.h"

namespace lightbone::shard {
namespace {

namespace fs = std::filesystem;

const std::vector<std::string> kMeshes = {"pig.off",      "cow.off",  "camel.off",
                                          "elephant.off", "bull.off", "hand.off"};

std::string Describe(const mesh::TriangleMesh& m) {
  auto renderer = render::ThreadRenderer();
  EXPECT_TRUE(renderer.ok()) << renderer.status();
  if (!renderer.ok()) return {};
  auto d = lfd::ExtractDescriptor(m, *renderer);
  EXPECT_TRUE(d.ok()) << d.status();
  return d.ok() ? std::string(d->begin(), d->end()) : std::string();
}

class Shard {
 public:
  explicit Shard(const std::string& dir) {
    auto state = OpenShard(dir);
    EXPECT_TRUE(state.ok()) << state.status();
    state_ = std::move(*state);
    service_ = std::make_unique<ShardServiceImpl>(state_.get());
    service::ServerOptions options;
    options.name = "shard-real-test";
    auto started = service::StartServer(options, {service_.get()});
    EXPECT_TRUE(started.ok()) << started.status();
    server_ = std::move(started->server);
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(-1);
    stub = v1::ShardService::NewStub(server_->InProcessChannel(args));
  }
  ~Shard() {
    stub.reset();
    server_->Shutdown(std::chrono::system_clock::now());
  }
  const ShardState& state() const { return *state_; }
  std::unique_ptr<v1::ShardService::Stub> stub;

 private:
  std::unique_ptr<ShardState> state_;
  std::unique_ptr<ShardServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
};

TEST(ShardRealDescriptorsTest, StoredMeshesAreFoundAgainAfterRestart) {
  const fs::path dir =
      fs::temp_directory_path() / ("lightbone_shard_real_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::vector<std::string> descriptors;
  {
    Shard shard(dir.string());
    for (const auto& name : kMeshes) {
      const std::string path = testing::CgalMesh(name);
      ASSERT_TRUE(testing::Exists(path)) << testing::MissingDataHint(path);
      auto m = mesh::LoadMeshFile(path);
      ASSERT_TRUE(m.ok()) << m.status();
      descriptors.push_back(Describe(*m));
      ASSERT_EQ(descriptors.back().size(), lfd::kDescriptorBytes);
      v1::PutRequest put;
      put.mutable_meta()->set_id("cgal#" + name);
      put.mutable_meta()->set_name(name);
      put.mutable_meta()->set_filename(name);
      put.mutable_meta()->set_vertex_count(m->vertices.size());
      put.set_original(testing::ReadFileBytes(path));
      put.mutable_lfd()->set_data(descriptors.back());
      put.mutable_lfd()->set_version(lfd::kDescriptorVersion);
      grpc::ClientContext ctx;
      v1::PutResponse resp;
      const grpc::Status s = shard.stub->Put(&ctx, put, &resp);
      ASSERT_TRUE(s.ok()) << name << ": " << s.error_message();
    }
  }

  {
    Shard shard(dir.string());
    EXPECT_EQ(shard.state().rebuild.loaded, kMeshes.size());
    // Each model's own descriptor finds it first, at distance 0.
    for (size_t i = 0; i < kMeshes.size(); ++i) {
      v1::ShardSearchRequest req;
      req.mutable_lfd()->set_data(descriptors[i]);
      req.mutable_lfd()->set_version(lfd::kDescriptorVersion);
      req.set_k(3);
      grpc::ClientContext ctx;
      v1::ShardSearchResponse resp;
      ASSERT_TRUE(shard.stub->Search(&ctx, req, &resp).ok());
      ASSERT_EQ(resp.hits_size(), 3);
      EXPECT_EQ(resp.hits(0).id(), "cgal#" + kMeshes[i]);
      EXPECT_EQ(resp.hits(0).name(), kMeshes[i]);
      EXPECT_EQ(resp.hits(0).distance(), 0);
      EXPECT_GT(resp.hits(1).distance(), 0);
    }
    // A copy turned 90 degrees about z, scaled by 3 and moved is described anew: not
    // bit-identical, but its nearest stored model is the original.
    for (size_t i : {size_t{0}, size_t{2}, size_t{4}}) {
      auto m = mesh::LoadMeshFile(testing::CgalMesh(kMeshes[i]));
      ASSERT_TRUE(m.ok());
      mesh::Transform({0, -3, 0, 3, 0, 0, 0, 0, 3}, {5, -2, 7}, &*m);
      v1::ShardSearchRequest req;
      req.mutable_lfd()->set_data(Describe(*m));
      req.mutable_lfd()->set_version(lfd::kDescriptorVersion);
      req.set_k(2);
      grpc::ClientContext ctx;
      v1::ShardSearchResponse resp;
      ASSERT_TRUE(shard.stub->Search(&ctx, req, &resp).ok());
      ASSERT_EQ(resp.hits_size(), 2);
      EXPECT_EQ(resp.hits(0).id(), "cgal#" + kMeshes[i]);
      EXPECT_LT(resp.hits(0).distance(), resp.hits(1).distance());
    }
    // The original file comes back byte for byte.
    v1::GetRequest get;
    get.set_id("cgal#pig.off");
    get.set_want_original(true);
    grpc::ClientContext ctx;
    v1::GetResponse got;
    ASSERT_TRUE(shard.stub->Get(&ctx, get, &got).ok());
    EXPECT_EQ(got.original(), testing::ReadFileBytes(testing::CgalMesh("pig.off")));
  }  // the shard (and its RocksDB) closes before its folder goes
  std::error_code ec;
  fs::remove_all(dir, ec);
}

}  // namespace
}  // namespace lightbone::shard
