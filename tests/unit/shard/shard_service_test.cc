// The shard service end to end in one process: a real gRPC server (service::StartServer)
// over a real RocksDB in a temporary folder, called through a generated stub on the
// server's in-process channel. Covers every RPC, bad requests, and restart.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "common/index/store.h"
#include "common/lfd/layout.h"
#include "common/lfd/match.h"
#include "common/service/server.h"
#include "lightbone/v1/shard.grpc.pb.h"
#include "services/shard/handlers.h"
#include "services/shard/service.h"

namespace lightbone::shard {
namespace {

namespace fs = std::filesystem;
using lfd::kDescriptorBytes;
using lfd::kImageStride;

std::string RandomDescriptor(std::mt19937* rng) {
  std::string d(kDescriptorBytes, '\0');
  for (int rec = 0; rec < lfd::kImages; ++rec) {
    for (int c = 0; c < lfd::kCoefficients; ++c) {
      d[rec * kImageStride + c] = static_cast<char>((*rng)() & 0xff);
    }
  }
  return d;
}

v1::PutRequest MakePut(const std::string& id, const std::string& descriptor) {
  v1::PutRequest req;
  req.mutable_meta()->set_id(id);
  req.mutable_meta()->set_name("name of " + id);
  req.mutable_meta()->set_filename(id + ".off");
  req.mutable_meta()->add_tags("test");
  req.set_original("OFF\n3 1 0\n0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n# " + id);
  req.mutable_lfd()->set_data(descriptor);
  req.mutable_lfd()->set_version(lfd::kDescriptorVersion);
  req.set_thumbnail_png("\x89PNG thumbnail of " + id);
  return req;
}

class ShardServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lightbone_shard_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    Start();
  }
  void TearDown() override {
    Stop();
    fs::remove_all(dir_);
  }

  void Start() {
    auto state = OpenShard((dir_ / "db").string());
    ASSERT_TRUE(state.ok()) << state.status();
    state_ = std::move(*state);
    state_->search_threads = 2;
    service_ = std::make_unique<ShardServiceImpl>(state_.get());
    service::ServerOptions options;
    options.name = "shard-test";
    options.address = "127.0.0.1:0";
    options.grace = std::chrono::milliseconds(100);
    auto started = service::StartServer(options, {service_.get()});
    ASSERT_TRUE(started.ok()) << started.status();
    server_ = std::move(started->server);
    grpc::ChannelArguments args;
    args.SetMaxReceiveMessageSize(-1);
    stub_ = v1::ShardService::NewStub(server_->InProcessChannel(args));
  }

  // Destroys the server, the service and the store, as a process exit would.
  void Stop() {
    stub_.reset();
    if (server_) server_->Shutdown(std::chrono::system_clock::now());
    server_.reset();
    service_.reset();
    state_.reset();
  }

  grpc::Status Put(const v1::PutRequest& req, v1::PutResponse* resp = nullptr) {
    grpc::ClientContext ctx;
    v1::PutResponse ignored;
    return stub_->Put(&ctx, req, resp ? resp : &ignored);
  }
  grpc::Status Search(const v1::ShardSearchRequest& req, v1::ShardSearchResponse* resp) {
    grpc::ClientContext ctx;
    return stub_->Search(&ctx, req, resp);
  }
  grpc::Status Get(const std::string& id, v1::GetResponse* resp, bool all = true) {
    grpc::ClientContext ctx;
    v1::GetRequest req;
    req.set_id(id);
    req.set_want_original(all);
    req.set_want_descriptor(all);
    req.set_want_thumbnail(all);
    return stub_->Get(&ctx, req, resp);
  }
  v1::ShardStatsResponse Stats() {
    grpc::ClientContext ctx;
    v1::ShardStatsResponse resp;
    EXPECT_TRUE(stub_->Stats(&ctx, v1::ShardStatsRequest(), &resp).ok());
    return resp;
  }
  static v1::ShardSearchRequest ModelQuery(const std::string& descriptor, uint32_t k) {
    v1::ShardSearchRequest req;
    req.mutable_lfd()->set_data(descriptor);
    req.mutable_lfd()->set_version(lfd::kDescriptorVersion);
    req.set_k(k);
    return req;
  }

  fs::path dir_;
  std::unique_ptr<ShardState> state_;
  std::unique_ptr<ShardServiceImpl> service_;
  std::unique_ptr<grpc::Server> server_;
  std::unique_ptr<v1::ShardService::Stub> stub_;
};

TEST_F(ShardServiceTest, PutThenGetReturnsEveryPart) {
  std::mt19937 rng(1);
  const v1::PutRequest put = MakePut("Scopia#bed1", RandomDescriptor(&rng));
  v1::PutResponse put_resp;
  ASSERT_TRUE(Put(put, &put_resp).ok());
  EXPECT_FALSE(put_resp.replaced());

  v1::GetResponse got;
  ASSERT_TRUE(Get("Scopia#bed1", &got).ok());
  EXPECT_EQ(got.meta().SerializeAsString(), put.meta().SerializeAsString());
  EXPECT_EQ(got.original(), put.original());
  EXPECT_EQ(got.lfd().data(), put.lfd().data());
  EXPECT_EQ(got.lfd().version(), lfd::kDescriptorVersion);
  EXPECT_EQ(got.thumbnail_png(), put.thumbnail_png());

  v1::GetResponse meta_only;
  ASSERT_TRUE(Get("Scopia#bed1", &meta_only, /*all=*/false).ok());
  EXPECT_EQ(meta_only.meta().name(), "name of Scopia#bed1");
  EXPECT_TRUE(meta_only.original().empty());
  EXPECT_FALSE(meta_only.has_lfd());
  EXPECT_TRUE(meta_only.thumbnail_png().empty());
}

TEST_F(ShardServiceTest, PutOfExistingIdNeedsOverwrite) {
  std::mt19937 rng(2);
  ASSERT_TRUE(Put(MakePut("chair", RandomDescriptor(&rng))).ok());
  v1::PutRequest again = MakePut("chair", RandomDescriptor(&rng));
  grpc::Status s = Put(again);
  EXPECT_EQ(s.error_code(), grpc::StatusCode::ALREADY_EXISTS) << s.error_message();

  again.set_overwrite(true);
  v1::PutResponse resp;
  ASSERT_TRUE(Put(again, &resp).ok());
  EXPECT_TRUE(resp.replaced());
  // The index follows the overwrite: the new descriptor is found at distance 0, and the
  // shard still holds one model.
  v1::ShardSearchResponse found;
  ASSERT_TRUE(Search(ModelQuery(again.lfd().data(), 5), &found).ok());
  ASSERT_EQ(found.hits_size(), 1);
  EXPECT_EQ(found.hits(0).id(), "chair");
  EXPECT_EQ(found.hits(0).distance(), 0);
  EXPECT_EQ(Stats().model_count(), 1u);
}

TEST_F(ShardServiceTest, UnknownIdsAreNotFound) {
  v1::GetResponse got;
  EXPECT_EQ(Get("ghost", &got).error_code(), grpc::StatusCode::NOT_FOUND);
  grpc::ClientContext ctx;
  v1::DeleteRequest del;
  del.set_id("ghost");
  v1::DeleteResponse del_resp;
  EXPECT_EQ(stub_->Delete(&ctx, del, &del_resp).error_code(), grpc::StatusCode::NOT_FOUND);
}

TEST_F(ShardServiceTest, SearchOnEmptyShardIsOkWithoutHits) {
  std::mt19937 rng(3);
  v1::ShardSearchResponse resp;
  ASSERT_TRUE(Search(ModelQuery(RandomDescriptor(&rng), 10), &resp).ok());
  EXPECT_EQ(resp.hits_size(), 0);
  EXPECT_EQ(resp.scanned(), 0u);
}

TEST_F(ShardServiceTest, SearchRanksLikeModelDistanceAndNamesHits) {
  std::mt19937 rng(4);
  std::vector<std::string> descriptors;
  for (int i = 0; i < 80; ++i) {
    descriptors.push_back(RandomDescriptor(&rng));
    ASSERT_TRUE(Put(MakePut("m" + std::to_string(i), descriptors.back())).ok());
  }
  const std::string& query = descriptors[17];
  v1::ShardSearchResponse resp;
  ASSERT_TRUE(Search(ModelQuery(query, 10), &resp).ok());
  EXPECT_EQ(resp.scanned(), 80u);
  ASSERT_EQ(resp.hits_size(), 10);
  EXPECT_EQ(resp.hits(0).id(), "m17");
  EXPECT_EQ(resp.hits(0).distance(), 0);
  EXPECT_EQ(resp.hits(0).name(), "name of m17");

  // The reference ranking, by hand.
  std::vector<std::pair<uint32_t, std::string>> want;
  for (int i = 0; i < 80; ++i) {
    want.emplace_back(lfd::ModelDistance(reinterpret_cast<const uint8_t*>(query.data()),
                                         reinterpret_cast<const uint8_t*>(descriptors[i].data())),
                      "m" + std::to_string(i));
  }
  std::sort(want.begin(), want.end());
  for (int r = 0; r < 10; ++r) {
    EXPECT_EQ(resp.hits(r).id(), want[r].second) << "rank " << r;
    EXPECT_EQ(resp.hits(r).distance(), want[r].first) << "rank " << r;
  }

  // The query model itself excluded.
  v1::ShardSearchRequest excl = ModelQuery(query, 3);
  excl.add_exclude_ids("m17");
  ASSERT_TRUE(Search(excl, &resp).ok());
  ASSERT_EQ(resp.hits_size(), 3);
  EXPECT_EQ(resp.hits(0).id(), want[1].second);
}

// Over the wire: extra_lfd makes a model's distance the minimum over all the query
// descriptors, exhaustive=true gives the same exact answer, and malformed extras are
// InvalidArgument naming the bad one.
TEST_F(ShardServiceTest, ExtraOrientationsAndExhaustiveOverTheWire) {
  std::mt19937 rng(31);
  std::vector<std::string> ds;
  for (int i = 0; i < 40; ++i) {
    ds.push_back(RandomDescriptor(&rng));
    ASSERT_TRUE(Put(MakePut("m" + std::to_string(i), ds.back())).ok());
  }
  const std::string q0 = RandomDescriptor(&rng);
  auto req = ModelQuery(q0, 40);
  v1::LightFieldDescriptor* extra = req.add_extra_lfd();
  extra->set_data(ds[17]);
  extra->set_version(lfd::kDescriptorVersion);
  v1::ShardSearchResponse resp;
  ASSERT_TRUE(Search(req, &resp).ok());
  ASSERT_EQ(resp.hits_size(), 40);
  EXPECT_EQ(resp.hits(0).id(), "m17");
  EXPECT_EQ(resp.hits(0).distance(), 0u);
  for (const auto& hit : resp.hits()) {
    const std::string& m = ds[std::stoi(hit.id().substr(1))];
    const auto* mb = reinterpret_cast<const uint8_t*>(m.data());
    EXPECT_EQ(hit.distance(),
              std::min(lfd::ModelDistance(reinterpret_cast<const uint8_t*>(q0.data()), mb),
                       lfd::ModelDistance(reinterpret_cast<const uint8_t*>(ds[17].data()), mb)));
  }
  for (int i = 1; i < resp.hits_size(); ++i) {
    EXPECT_LE(resp.hits(i - 1).distance(), resp.hits(i).distance());
  }
  req.set_exhaustive(true);
  v1::ShardSearchResponse full;
  ASSERT_TRUE(Search(req, &full).ok());
  ASSERT_EQ(full.hits_size(), resp.hits_size());
  for (int i = 0; i < full.hits_size(); ++i) {
    EXPECT_EQ(full.hits(i).id(), resp.hits(i).id());
    EXPECT_EQ(full.hits(i).distance(), resp.hits(i).distance());
  }
  extra->set_version(lfd::kDescriptorVersion + 1);
  grpc::Status bad = Search(req, &full);
  EXPECT_EQ(bad.error_code(), grpc::StatusCode::INVALID_ARGUMENT);
  EXPECT_NE(bad.error_message().find("extra_lfd 0"), std::string::npos) << bad.error_message();
  extra->set_version(lfd::kDescriptorVersion);
  for (int i = 0; i < kMaxExtraLfd; ++i) *req.add_extra_lfd() = *extra;
  EXPECT_EQ(Search(req, &full).error_code(), grpc::StatusCode::INVALID_ARGUMENT);
}

TEST_F(ShardServiceTest, SketchSearchFindsTheModelItsDrawingsCameFrom) {
  std::mt19937 rng(5);
  std::vector<std::string> descriptors;
  for (int i = 0; i < 40; ++i) {
    descriptors.push_back(RandomDescriptor(&rng));
    ASSERT_TRUE(Put(MakePut("s" + std::to_string(i), descriptors.back())).ok());
  }
  v1::ShardSearchRequest req;
  req.set_k(5);
  req.mutable_sketch()->set_image_count(3);
  req.mutable_sketch()->set_version(lfd::kDescriptorVersion);
  std::string data;
  for (int rec : {3, 50, 99}) data += descriptors[22].substr(rec * kImageStride, kImageStride);
  req.mutable_sketch()->set_data(data);
  v1::ShardSearchResponse resp;
  ASSERT_TRUE(Search(req, &resp).ok());
  ASSERT_EQ(resp.hits_size(), 5);
  EXPECT_EQ(resp.hits(0).id(), "s22");
  EXPECT_EQ(resp.hits(0).distance(), 0);
  EXPECT_GT(resp.hits(1).distance(), 0);
}

TEST_F(ShardServiceTest, DeleteRemovesFromStoreAndIndex) {
  std::mt19937 rng(6);
  const std::string a = RandomDescriptor(&rng), b = RandomDescriptor(&rng);
  ASSERT_TRUE(Put(MakePut("a", a)).ok());
  ASSERT_TRUE(Put(MakePut("b", b)).ok());
  grpc::ClientContext ctx;
  v1::DeleteRequest del;
  del.set_id("a");
  v1::DeleteResponse del_resp;
  ASSERT_TRUE(stub_->Delete(&ctx, del, &del_resp).ok());
  v1::GetResponse got;
  EXPECT_EQ(Get("a", &got).error_code(), grpc::StatusCode::NOT_FOUND);
  v1::ShardSearchResponse resp;
  ASSERT_TRUE(Search(ModelQuery(a, 10), &resp).ok());
  ASSERT_EQ(resp.hits_size(), 1);
  EXPECT_EQ(resp.hits(0).id(), "b");
  EXPECT_EQ(Stats().model_count(), 1u);
}

TEST_F(ShardServiceTest, ListPagesThroughAllModelsInIdOrder) {
  std::mt19937 rng(7);
  for (int i = 0; i < 23; ++i) {
    char id[8];
    std::snprintf(id, sizeof(id), "k%02d", i);
    ASSERT_TRUE(Put(MakePut(id, RandomDescriptor(&rng))).ok());
  }
  std::vector<std::string> ids;
  v1::ListRequest req;
  req.set_limit(10);
  for (int page = 0; page < 10; ++page) {
    grpc::ClientContext ctx;
    v1::ListResponse resp;
    ASSERT_TRUE(stub_->List(&ctx, req, &resp).ok());
    for (const auto& m : resp.models()) {
      ids.push_back(m.id());
      EXPECT_EQ(m.name(), "name of " + m.id());
    }
    if (!resp.more()) break;
    req.set_start_after(resp.models(resp.models_size() - 1).id());
  }
  ASSERT_EQ(ids.size(), 23u);
  EXPECT_TRUE(std::is_sorted(ids.begin(), ids.end()));
  EXPECT_EQ(ids.front(), "k00");
  EXPECT_EQ(ids.back(), "k22");
  // limit 0 means the default page (all 23 here).
  grpc::ClientContext ctx;
  v1::ListResponse all;
  ASSERT_TRUE(stub_->List(&ctx, v1::ListRequest(), &all).ok());
  EXPECT_EQ(all.models_size(), 23);
  EXPECT_FALSE(all.more());
}

TEST_F(ShardServiceTest, StatsCountModelsAndBytes) {
  std::mt19937 rng(8);
  for (int i = 0; i < 12; ++i)
    ASSERT_TRUE(Put(MakePut("t" + std::to_string(i), RandomDescriptor(&rng))).ok());
  const auto stats = Stats();
  EXPECT_EQ(stats.model_count(), 12u);
  EXPECT_GE(stats.index_bytes(), 12 * kDescriptorBytes);
  EXPECT_GT(stats.disk_bytes(), 12 * kDescriptorBytes);  // at least the WAL holds them
  EXPECT_GT(stats.startup_ms(), 0);
}

void ExpectInvalid(const grpc::Status& s, const std::string& must_mention) {
  EXPECT_EQ(s.error_code(), grpc::StatusCode::INVALID_ARGUMENT) << s.error_message();
  EXPECT_NE(s.error_message().find(must_mention), std::string::npos)
      << "'" << s.error_message() << "' does not mention '" << must_mention << "'";
}

TEST_F(ShardServiceTest, BadPutsAreInvalidArgument) {
  std::mt19937 rng(9);
  const std::string good = RandomDescriptor(&rng);

  v1::PutRequest short_lfd = MakePut("x", good.substr(0, 4799));
  ExpectInvalid(Put(short_lfd), "4799 bytes, expected 4800");
  v1::PutRequest long_lfd = MakePut("x", good + "!");
  ExpectInvalid(Put(long_lfd), "4801 bytes");
  v1::PutRequest no_lfd = MakePut("x", good);
  no_lfd.clear_lfd();
  ExpectInvalid(Put(no_lfd), "lfd");
  v1::PutRequest old_version = MakePut("x", good);
  old_version.mutable_lfd()->set_version(lfd::kDescriptorVersion + 1);
  ExpectInvalid(Put(old_version), "version");
  ExpectInvalid(Put(MakePut("", good)), "empty");
  ExpectInvalid(Put(MakePut(std::string(513, 'i'), good)), "513 bytes, at most 512");
  v1::PutRequest big_thumb = MakePut("x", good);
  big_thumb.set_thumbnail_png(std::string((4 << 20) + 1, 't'));
  ExpectInvalid(Put(big_thumb), "thumbnail");

  // None of them stored anything; a 512-byte id is fine.
  EXPECT_EQ(Stats().model_count(), 0u);
  EXPECT_TRUE(Put(MakePut(std::string(512, 'i'), good)).ok());
}

TEST_F(ShardServiceTest, BadSearchesAreInvalidArgument) {
  std::mt19937 rng(10);
  const std::string good = RandomDescriptor(&rng);
  ASSERT_TRUE(Put(MakePut("m", good)).ok());
  v1::ShardSearchResponse resp;
  ExpectInvalid(Search(ModelQuery(good, 0), &resp), "k is 0");
  ExpectInvalid(Search(ModelQuery(good, 10001), &resp), "1..10000");
  ExpectInvalid(Search(ModelQuery(good.substr(0, 100), 5), &resp), "100 bytes");
  v1::ShardSearchRequest no_query;
  no_query.set_k(5);
  ExpectInvalid(Search(no_query, &resp), "no query");

  v1::ShardSearchRequest sketch;
  sketch.set_k(5);
  sketch.mutable_sketch()->set_version(lfd::kDescriptorVersion);
  sketch.mutable_sketch()->set_image_count(2);
  sketch.mutable_sketch()->set_data(std::string(kImageStride, '\0'));
  ExpectInvalid(Search(sketch, &resp), "48 bytes, expected 96");
  sketch.mutable_sketch()->set_image_count(0);
  sketch.mutable_sketch()->set_data("");
  ExpectInvalid(Search(sketch, &resp), "0 images");
  sketch.mutable_sketch()->set_image_count(17);
  sketch.mutable_sketch()->set_data(std::string(17 * kImageStride, '\0'));
  ExpectInvalid(Search(sketch, &resp), "17 images");

  // The largest k is fine and returns what there is.
  ASSERT_TRUE(Search(ModelQuery(good, 10000), &resp).ok());
  EXPECT_EQ(resp.hits_size(), 1);
}

TEST_F(ShardServiceTest, BadGetDeleteListAreInvalidArgument) {
  v1::GetResponse got;
  ExpectInvalid(Get("", &got), "empty");
  ExpectInvalid(Get(std::string(600, 'g'), &got), "600 bytes");
  {
    grpc::ClientContext ctx;
    v1::DeleteResponse resp;
    ExpectInvalid(stub_->Delete(&ctx, v1::DeleteRequest(), &resp), "empty");
  }
  {
    grpc::ClientContext ctx;
    v1::ListRequest req;
    req.set_limit(10001);
    v1::ListResponse resp;
    ExpectInvalid(stub_->List(&ctx, req, &resp), "limit");
  }
}

TEST_F(ShardServiceTest, RestartRebuildsTheIndexFromTheStore) {
  std::mt19937 rng(11);
  std::vector<std::string> descriptors;
  for (int i = 0; i < 30; ++i) {
    descriptors.push_back(RandomDescriptor(&rng));
    ASSERT_TRUE(Put(MakePut("r" + std::to_string(i), descriptors.back())).ok());
  }
  {
    grpc::ClientContext ctx;
    v1::DeleteRequest del;
    del.set_id("r5");
    v1::DeleteResponse resp;
    ASSERT_TRUE(stub_->Delete(&ctx, del, &resp).ok());
  }
  Stop();
  Start();
  EXPECT_EQ(state_->rebuild.loaded, 29u);
  EXPECT_EQ(state_->rebuild.skipped, 0u);
  const auto stats = Stats();
  EXPECT_EQ(stats.model_count(), 29u);
  EXPECT_GT(stats.startup_ms(), 0);
  for (int i : {0, 4, 6, 29}) {
    v1::ShardSearchResponse resp;
    ASSERT_TRUE(Search(ModelQuery(descriptors[i], 1), &resp).ok());
    ASSERT_EQ(resp.hits_size(), 1);
    EXPECT_EQ(resp.hits(0).id(), "r" + std::to_string(i));
    EXPECT_EQ(resp.hits(0).distance(), 0);
  }
  v1::ShardSearchResponse resp;
  ASSERT_TRUE(Search(ModelQuery(descriptors[5], 30), &resp).ok());
  EXPECT_EQ(resp.hits_size(), 29);
  for (const auto& h : resp.hits()) EXPECT_NE(h.id(), "r5");
}

TEST_F(ShardServiceTest, RestartSkipsDescriptorsOfAnotherVersion) {
  std::mt19937 rng(12);
  const std::string current = RandomDescriptor(&rng);
  ASSERT_TRUE(Put(MakePut("current", current)).ok());
  Stop();
  {
    // A model stored by a shard of an older feature version.
    auto store = index::ShardStore::Open((dir_ / "db").string());
    ASSERT_TRUE(store.ok()) << store.status();
    index::ModelRecord old;
    old.id = "stale";
    old.meta = MakePut("stale", current).meta().SerializeAsString();
    old.descriptor = current;
    old.descriptor_version = lfd::kDescriptorVersion + 7;
    ASSERT_TRUE((*store)->Put(old, false, nullptr).ok());
  }
  Start();
  EXPECT_EQ(state_->rebuild.loaded, 1u);
  ASSERT_EQ(state_->rebuild.skipped, 1u);
  EXPECT_NE(state_->rebuild.skipped_examples[0].find("stale"), std::string::npos);
  v1::ShardSearchResponse resp;
  ASSERT_TRUE(Search(ModelQuery(current, 10), &resp).ok());
  ASSERT_EQ(resp.hits_size(), 1);
  EXPECT_EQ(resp.hits(0).id(), "current");
  // Still stored and readable; re-ingesting it indexes it again.
  v1::GetResponse got;
  ASSERT_TRUE(Get("stale", &got).ok());
  EXPECT_EQ(got.lfd().version(), lfd::kDescriptorVersion + 7);
}

// Descriptor version 3 added the depth bytes; a version-2 descriptor (the same 4,800
// bytes, zero where version 3 keeps depth) would rank wrongly, so a shard refuses it as it
// refused version 1: in Put and Search with a clear InvalidArgument, and at start-up it
// skips a stored one (reported, still readable) until the model is ingested again.
TEST_F(ShardServiceTest, RefusesVersion2Descriptors) {
  static_assert(lfd::kDescriptorVersion == 3, "update the previous version of this test");
  std::mt19937 rng(21);
  const std::string good = RandomDescriptor(&rng);
  const std::string expected = "descriptor version 2, this shard serves version 3";
  v1::PutRequest v2 = MakePut("v2", good);
  v2.mutable_lfd()->set_version(2);
  ExpectInvalid(Put(v2), expected);
  ASSERT_TRUE(Put(MakePut("v3", good)).ok());
  v1::ShardSearchRequest query = ModelQuery(good, 5);
  query.mutable_lfd()->set_version(2);
  v1::ShardSearchResponse resp;
  ExpectInvalid(Search(query, &resp), expected);
  Stop();
  {
    auto store = index::ShardStore::Open((dir_ / "db").string());
    ASSERT_TRUE(store.ok()) << store.status();
    index::ModelRecord old;
    old.id = "stored-v2";
    old.meta = MakePut("stored-v2", good).meta().SerializeAsString();
    old.descriptor = good;
    old.descriptor_version = 2;
    ASSERT_TRUE((*store)->Put(old, false, nullptr).ok());
  }
  Start();
  EXPECT_EQ(state_->rebuild.loaded, 1u);
  ASSERT_EQ(state_->rebuild.skipped, 1u);
  EXPECT_NE(state_->rebuild.skipped_examples[0].find("stored-v2: descriptor version 2, shard "
                                                     "expects 3"),
            std::string::npos)
      << state_->rebuild.skipped_examples[0];
  ASSERT_TRUE(Search(ModelQuery(good, 10), &resp).ok());
  ASSERT_EQ(resp.hits_size(), 1);
  EXPECT_EQ(resp.hits(0).id(), "v3");
  v1::GetResponse got;
  ASSERT_TRUE(Get("stored-v2", &got).ok());
  EXPECT_EQ(got.lfd().version(), 2u);
}

TEST_F(ShardServiceTest, ConcurrentPutsAndSearches) {
  std::mt19937 rng(13);
  const std::string anchor = RandomDescriptor(&rng);
  ASSERT_TRUE(Put(MakePut("anchor", anchor)).ok());
  std::vector<std::string> descriptors;
  for (int i = 0; i < 40; ++i) descriptors.push_back(RandomDescriptor(&rng));

  std::atomic<bool> done{false};
  std::atomic<int> bad{0}, searches{0};
  std::thread searcher([&] {
    while (!done.load()) {
      v1::ShardSearchResponse resp;
      grpc::Status s = Search(ModelQuery(anchor, 2), &resp);
      if (!s.ok() || resp.hits_size() == 0 || resp.hits(0).id() != "anchor") ++bad;
      ++searches;
    }
  });
  std::vector<std::thread> writers;
  for (int w = 0; w < 2; ++w) {
    writers.emplace_back([&, w] {
      for (int i = w; i < 40; i += 2) {
        if (!Put(MakePut("c" + std::to_string(i), descriptors[i])).ok()) ++bad;
      }
    });
  }
  for (auto& t : writers) t.join();
  while (searches.load() < 5) std::this_thread::yield();
  done = true;
  searcher.join();
  EXPECT_EQ(bad.load(), 0);
  EXPECT_EQ(Stats().model_count(), 41u);
  for (int i : {0, 1, 38, 39}) {
    v1::ShardSearchResponse resp;
    ASSERT_TRUE(Search(ModelQuery(descriptors[i], 1), &resp).ok());
    ASSERT_EQ(resp.hits_size(), 1);
    EXPECT_EQ(resp.hits(0).id(), "c" + std::to_string(i));
  }
}

}  // namespace
}  // namespace lightbone::shard
