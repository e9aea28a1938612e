// ShardStore against a real RocksDB in a fresh temporary folder per test.
#include "common/index/store.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <random>
#include <string>
#include <vector>

#include "common/lfd/layout.h"

namespace lightbone::index {
namespace {

namespace fs = std::filesystem;

class StoreTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lightbone_store_test_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }

  std::unique_ptr<ShardStore> OpenOrDie() {
    auto store = ShardStore::Open(dir_.string());
    EXPECT_TRUE(store.ok()) << store.status();
    return store.ok() ? std::move(*store) : nullptr;
  }

  fs::path dir_;
};

ModelRecord MakeRecord(const std::string& id, uint32_t seed) {
  std::mt19937 rng(seed);
  ModelRecord r;
  r.id = id;
  r.meta = "meta of " + id;
  r.original = "OFF\n" + std::string(1000 + seed % 7000, static_cast<char>('a' + seed % 26));
  r.descriptor.resize(lfd::kDescriptorBytes);
  for (auto& c : r.descriptor) c = static_cast<char>(rng());
  r.descriptor_version = lfd::kDescriptorVersion;
  r.thumbnail = "\x89PNG" + std::string(200 + seed % 300, 'p');
  return r;
}

void ExpectSameRecord(const ModelRecord& want, const ModelRecord& got) {
  EXPECT_EQ(want.id, got.id);
  EXPECT_EQ(want.meta, got.meta);
  EXPECT_EQ(want.original, got.original);
  EXPECT_EQ(want.descriptor, got.descriptor);
  EXPECT_EQ(want.descriptor_version, got.descriptor_version);
  EXPECT_EQ(want.thumbnail, got.thumbnail);
}

constexpr ReadParts kAll{true, true, true};

TEST_F(StoreTest, PutGetRoundTripsEveryPart) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  const ModelRecord rec = MakeRecord("Scopia#bed1", 3);
  bool replaced = true;
  ASSERT_TRUE(store->Put(rec, /*overwrite=*/false, &replaced).ok());
  EXPECT_FALSE(replaced);
  EXPECT_TRUE(store->Contains("Scopia#bed1"));

  auto got = store->Get("Scopia#bed1", kAll);
  ASSERT_TRUE(got.ok()) << got.status();
  ExpectSameRecord(rec, *got);

  // Only meta unless asked.
  auto meta_only = store->Get("Scopia#bed1", ReadParts{});
  ASSERT_TRUE(meta_only.ok());
  EXPECT_EQ(meta_only->meta, rec.meta);
  EXPECT_TRUE(meta_only->original.empty());
  EXPECT_TRUE(meta_only->descriptor.empty());
  EXPECT_TRUE(meta_only->thumbnail.empty());
}

TEST_F(StoreTest, PutExistingWithoutOverwriteIsAlreadyExists) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  const ModelRecord first = MakeRecord("chair", 1);
  ASSERT_TRUE(store->Put(first, false, nullptr).ok());
  const absl::Status s = store->Put(MakeRecord("chair", 2), false, nullptr);
  EXPECT_EQ(s.code(), absl::StatusCode::kAlreadyExists) << s;
  EXPECT_NE(std::string(s.message()).find("chair"), std::string::npos);
  auto got = store->Get("chair", kAll);
  ASSERT_TRUE(got.ok());
  ExpectSameRecord(first, *got);  // untouched
}

TEST_F(StoreTest, OverwriteReplacesEveryPart) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->Put(MakeRecord("table", 1), false, nullptr).ok());
  ModelRecord second = MakeRecord("table", 2);
  second.thumbnail.clear();  // an overwrite without thumbnail leaves none of the old one
  bool replaced = false;
  ASSERT_TRUE(store->Put(second, true, &replaced).ok());
  EXPECT_TRUE(replaced);
  auto got = store->Get("table", kAll);
  ASSERT_TRUE(got.ok());
  ExpectSameRecord(second, *got);
  // Overwrite of a new id is a plain insert.
  ASSERT_TRUE(store->Put(MakeRecord("lamp", 5), true, &replaced).ok());
  EXPECT_FALSE(replaced);
}

TEST_F(StoreTest, GetMetasInRequestOrderWithGaps) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  for (const char* id : {"p", "q", "r"})
    ASSERT_TRUE(store->Put(MakeRecord(id, 1), false, nullptr).ok());
  const auto metas = store->GetMetas({"r", "ghost", "p", "r"});
  ASSERT_EQ(metas.size(), 4u);
  EXPECT_EQ(metas[0], std::optional<std::string>("meta of r"));
  EXPECT_FALSE(metas[1].has_value());
  EXPECT_EQ(metas[2], std::optional<std::string>("meta of p"));
  EXPECT_EQ(metas[3], std::optional<std::string>("meta of r"));
  EXPECT_TRUE(store->GetMetas({}).empty());
}

TEST_F(StoreTest, UnknownIdsAreNotFound) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  EXPECT_EQ(store->Get("ghost", kAll).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->Delete("ghost").code(), absl::StatusCode::kNotFound);
  EXPECT_FALSE(store->Contains("ghost"));
}

TEST_F(StoreTest, DeleteRemovesEveryPart) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  ASSERT_TRUE(store->Put(MakeRecord("a", 1), false, nullptr).ok());
  ASSERT_TRUE(store->Put(MakeRecord("b", 2), false, nullptr).ok());
  ASSERT_TRUE(store->Delete("a").ok());
  EXPECT_FALSE(store->Contains("a"));
  EXPECT_EQ(store->Get("a", kAll).status().code(), absl::StatusCode::kNotFound);
  EXPECT_EQ(store->Delete("a").code(), absl::StatusCode::kNotFound);
  int descriptors = 0;
  ASSERT_TRUE(store
                  ->ForEachDescriptor([&](const std::string& id, uint32_t, std::string_view) {
                    EXPECT_EQ(id, "b");
                    ++descriptors;
                    return absl::OkStatus();
                  })
                  .ok());
  EXPECT_EQ(descriptors, 1);
  // The id can be used again.
  ASSERT_TRUE(store->Put(MakeRecord("a", 9), false, nullptr).ok());
  auto got = store->Get("a", kAll);
  ASSERT_TRUE(got.ok());
  ExpectSameRecord(MakeRecord("a", 9), *got);
}

TEST_F(StoreTest, ForEachDescriptorInIdOrderWithVersion) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  const std::vector<std::string> ids = {"m", "a", "zz", "b#2", "b#10", "A"};
  uint32_t seed = 0;
  for (const auto& id : ids) {
    ModelRecord r = MakeRecord(id, ++seed);
    if (id == "zz") r.descriptor_version = 77;
    ASSERT_TRUE(store->Put(r, false, nullptr).ok());
  }
  std::vector<std::string> seen;
  ASSERT_TRUE(
      store
          ->ForEachDescriptor([&](const std::string& id, uint32_t version, std::string_view bytes) {
            seen.push_back(id);
            EXPECT_EQ(bytes.size(), lfd::kDescriptorBytes);
            EXPECT_EQ(version, id == "zz" ? 77u : lfd::kDescriptorVersion);
            return absl::OkStatus();
          })
          .ok());
  std::vector<std::string> sorted = ids;
  std::sort(sorted.begin(), sorted.end());  // bytewise, as RocksDB's default comparator
  EXPECT_EQ(seen, sorted);

  // An error from the callback stops the scan and is returned.
  int calls = 0;
  absl::Status s = store->ForEachDescriptor([&](const std::string&, uint32_t, std::string_view) {
    return ++calls == 2 ? absl::CancelledError("enough") : absl::OkStatus();
  });
  EXPECT_EQ(s.code(), absl::StatusCode::kCancelled);
  EXPECT_EQ(calls, 2);
}

TEST_F(StoreTest, ListMetaPages) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  for (int i = 0; i < 25; ++i) {
    char id[8];
    std::snprintf(id, sizeof(id), "id%02d", i);
    ASSERT_TRUE(store->Put(MakeRecord(id, i), false, nullptr).ok());
  }
  std::vector<std::string> all;
  std::string after;
  int pages = 0;
  bool more = true;
  while (more) {
    auto page = store->ListMeta(after, 10, &more);
    ASSERT_TRUE(page.ok()) << page.status();
    ++pages;
    for (const auto& [id, meta] : *page) {
      EXPECT_EQ(meta, "meta of " + id);
      all.push_back(id);
    }
    ASSERT_FALSE(page->empty());
    after = page->back().first;
  }
  EXPECT_EQ(pages, 3);
  ASSERT_EQ(all.size(), 25u);
  for (size_t i = 1; i < all.size(); ++i) EXPECT_LT(all[i - 1], all[i]);
  EXPECT_EQ(all.front(), "id00");
  // start_after need not be an existing id.
  auto tail = store->ListMeta("id195", 100, &more);
  ASSERT_TRUE(tail.ok());
  ASSERT_EQ(tail->size(), 5u);  // bytewise "id20" > "id195": id20..id24
  EXPECT_EQ(tail->front().first, "id20");
  EXPECT_FALSE(more);
  auto exact = store->ListMeta("id24", 100, &more);
  ASSERT_TRUE(exact.ok());
  EXPECT_TRUE(exact->empty());
  EXPECT_FALSE(more);
}

TEST_F(StoreTest, ReopenKeepsData) {
  {
    auto store = OpenOrDie();
    ASSERT_NE(store, nullptr);
    for (uint32_t i = 0; i < 20; ++i) {
      ASSERT_TRUE(store->Put(MakeRecord("model" + std::to_string(i), i), false, nullptr).ok());
    }
    ASSERT_TRUE(store->Delete("model7").ok());
    ASSERT_TRUE(store->Put(MakeRecord("model3", 333), true, nullptr).ok());
  }
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  for (uint32_t i = 0; i < 20; ++i) {
    const std::string id = "model" + std::to_string(i);
    auto got = store->Get(id, kAll);
    if (i == 7) {
      EXPECT_EQ(got.status().code(), absl::StatusCode::kNotFound);
      continue;
    }
    ASSERT_TRUE(got.ok()) << id << ": " << got.status();
    ExpectSameRecord(MakeRecord(id, i == 3 ? 333 : i), *got);
  }
  EXPECT_GT(store->ApproximateDiskBytes(), 19u * lfd::kDescriptorBytes);
  // An estimate: RocksDB counts entries minus twice the deletions, so overwrites and
  // deletions not yet compacted make it a little off either way.
  EXPECT_GE(store->ApproximateCount(), 15u);
  EXPECT_LE(store->ApproximateCount(), 23u);
}

TEST_F(StoreTest, SecondOpenOfSameDirIsRefusedClearly) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  auto second = ShardStore::Open(dir_.string());
  ASSERT_FALSE(second.ok());
  EXPECT_EQ(second.status().code(), absl::StatusCode::kUnavailable) << second.status();
  EXPECT_NE(std::string(second.status().message()).find("locked"), std::string::npos)
      << second.status();
}

TEST_F(StoreTest, OpenOfAFileIsAnError) {
  fs::create_directories(dir_.parent_path());
  { std::ofstream(dir_.string()) << "not a database"; }
  auto store = ShardStore::Open(dir_.string());
  EXPECT_FALSE(store.ok());
  EXPECT_NE(std::string(store.status().message()).find(dir_.string()), std::string::npos)
      << store.status();
  fs::remove(dir_);
}

TEST_F(StoreTest, CorruptCurrentFileIsDataLossOrInternal) {
  {
    auto store = OpenOrDie();
    ASSERT_NE(store, nullptr);
  }
  // CURRENT names the manifest; pointing it at garbage makes the DB unopenable.
  { std::ofstream(dir_ / "CURRENT", std::ios::trunc) << "MANIFEST-999999\n"; }
  auto store = ShardStore::Open(dir_.string());
  ASSERT_FALSE(store.ok());
  std::cout << "corrupt store: " << store.status() << "\n";
  EXPECT_TRUE(store.status().code() == absl::StatusCode::kDataLoss ||
              store.status().code() == absl::StatusCode::kInternal)
      << store.status();
}

TEST_F(StoreTest, CorruptManifestIsDataLoss) {
  {
    auto store = OpenOrDie();
    ASSERT_NE(store, nullptr);
    ASSERT_TRUE(store->Put(MakeRecord("a", 1), false, nullptr).ok());
  }
  int manifests = 0;
  for (const auto& entry : fs::directory_iterator(dir_)) {
    if (entry.path().filename().string().rfind("MANIFEST-", 0) != 0) continue;
    ++manifests;
    // Overwrite the records after the first block header with garbage.
    std::fstream f(entry.path(), std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(10);
    const std::string garbage(64, '\x5a');
    f.write(garbage.data(), garbage.size());
  }
  ASSERT_GT(manifests, 0);
  auto store = ShardStore::Open(dir_.string());
  ASSERT_FALSE(store.ok());
  EXPECT_EQ(store.status().code(), absl::StatusCode::kDataLoss) << store.status();
  EXPECT_NE(std::string(store.status().message()).find("corrupt"), std::string::npos);
}

TEST_F(StoreTest, EmptyIdRefused) {
  auto store = OpenOrDie();
  ASSERT_NE(store, nullptr);
  ModelRecord r = MakeRecord("", 1);
  EXPECT_EQ(store->Put(r, false, nullptr).code(), absl::StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace lightbone::index
