// Crash durability of ShardStore: a child process Puts (and overwrites) models in a loop
// and reports each acknowledged one through a pipe; the parent SIGKILLs it mid-loop,
// reopens the store, and checks that every acknowledged model is there in full and that
// no record anywhere is partial or a mixture of two writes.
//
// The writer is this same binary re-executed (fork + exec of /proc/self/exe with
// LIGHTBONE_DURABILITY_WRITER set), so it starts with no inherited RocksDB state and
// the parent may keep using RocksDB between rounds.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <map>
#include <random>
#include <sstream>
#include <string>

#include "common/index/store.h"
#include "common/lfd/layout.h"

namespace lightbone::index {
namespace {

namespace fs = std::filesystem;

// Every part is a function of `seed`, and meta names the seed, so a reader can tell a
// whole record from a mixture.
ModelRecord RecordFor(const std::string& id, uint32_t seed) {
  std::mt19937 rng(seed);
  ModelRecord r;
  r.id = id;
  r.meta = "seed=" + std::to_string(seed);
  r.original.resize(20000 + rng() % 40000);
  for (auto& c : r.original) c = static_cast<char>(rng());
  r.descriptor.resize(lfd::kDescriptorBytes);
  for (auto& c : r.descriptor) c = static_cast<char>(rng());
  r.descriptor_version = lfd::kDescriptorVersion;
  r.thumbnail.resize(3000 + rng() % 5000);
  for (auto& c : r.thumbnail) c = static_cast<char>(rng());
  return r;
}

std::string IdFor(uint32_t n) {
  char id[16];
  std::snprintf(id, sizeof(id), "m%05u", n);
  return id;
}

// Child: Put forever, every fourth write an overwrite of an earlier model. Prints
// "<id> <seed>\n" once Put has returned OK. Never returns.
[[noreturn]] void WriterChild(const std::string& dir, int fd, uint32_t first_seed) {
  auto store = ShardStore::Open(dir);
  if (!store.ok()) {
    dprintf(fd, "ERR %s\n", std::string(store.status().message()).c_str());
    _exit(2);
  }
  for (uint32_t seed = first_seed;; ++seed) {
    const bool overwrite = seed % 4 == 3;
    const std::string id = IdFor(overwrite ? seed / 2 : seed);
    absl::Status s = (*store)->Put(RecordFor(id, seed), /*overwrite=*/true, nullptr);
    if (!s.ok()) {
      dprintf(fd, "ERR %s\n", std::string(s.message()).c_str());
      _exit(3);
    }
    dprintf(fd, "%s %u\n", id.c_str(), seed);
  }
}

// Runs before main() in the re-executed writer, which never reaches the tests.
[[maybe_unused]] const bool kWriterRan = [] {
  const char* spec = std::getenv("LIGHTBONE_DURABILITY_WRITER");  // "<fd> <seed> <dir>"
  if (spec == nullptr) return false;
  std::istringstream fields(spec);
  int fd = -1;
  uint32_t seed = 0;
  std::string dir;
  fields >> fd >> seed;
  std::getline(fields >> std::ws, dir);
  WriterChild(dir, fd, seed);
}();

TEST(StoreDurabilityTest, AcknowledgedPutsSurviveSigkill) {
  const fs::path dir =
      fs::temp_directory_path() / ("lightbone_durability_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  std::map<std::string, uint32_t> acked;  // id -> seed of its last acknowledged write
  std::mt19937 rng(1234);
  uint32_t next_seed = 1;

  for (int round = 0; round < 3; ++round) {
    int fds[2];
    ASSERT_EQ(pipe(fds), 0);
    const pid_t child = fork();
    ASSERT_GE(child, 0);
    if (child == 0) {
      close(fds[0]);
      const std::string spec =
          std::to_string(fds[1]) + " " + std::to_string(next_seed) + " " + dir.string();
      setenv("LIGHTBONE_DURABILITY_WRITER", spec.c_str(), 1);
      execl("/proc/self/exe", "store_durability_writer", static_cast<char*>(nullptr));
      _exit(127);
    }
    close(fds[1]);
    FILE* in = fdopen(fds[0], "r");
    ASSERT_NE(in, nullptr);
    const int kill_after = 15 + static_cast<int>(rng() % 30);
    int lines = 0;
    char buf[256];
    std::string error;
    while (fgets(buf, sizeof(buf), in) != nullptr) {
      std::string line(buf);
      if (line.empty() || line.back() != '\n') break;  // cut by the kill: not acknowledged
      if (line.rfind("ERR", 0) == 0) {
        error = line;
        break;
      }
      std::istringstream fields(line);
      std::string id;
      uint32_t seed = 0;
      fields >> id >> seed;
      acked[id] = seed;
      next_seed = std::max(next_seed, seed + 1);
      // Kill while the child is inside its loop; lines already in the pipe are still
      // read below (they were acknowledged before the kill).
      if (++lines == kill_after) kill(child, SIGKILL);
    }
    fclose(in);
    int wstatus = 0;
    ASSERT_EQ(waitpid(child, &wstatus, 0), child);
    ASSERT_TRUE(error.empty()) << error;
    ASSERT_TRUE(WIFSIGNALED(wstatus) && WTERMSIG(wstatus) == SIGKILL)
        << "child ended otherwise: " << wstatus;
    // The write in flight at the kill may or may not be there; skip its seed.
    next_seed += 1;

    auto store = ShardStore::Open(dir.string());
    ASSERT_TRUE(store.ok()) << "round " << round << ": " << store.status();
    for (const auto& [id, seed] : acked) {
      auto got = (*store)->Get(id, ReadParts{true, true, true});
      ASSERT_TRUE(got.ok()) << "round " << round << ": acknowledged " << id
                            << " lost: " << got.status();
      // The newest acknowledged write, or the in-flight overwrite after it.
      const uint32_t stored_seed = std::stoul(got->meta.substr(5));
      EXPECT_GE(stored_seed, seed) << id;
      const ModelRecord want = RecordFor(id, stored_seed);
      EXPECT_EQ(got->original, want.original) << id;
      EXPECT_EQ(got->descriptor, want.descriptor) << id;
      EXPECT_EQ(got->descriptor_version, want.descriptor_version) << id;
      EXPECT_EQ(got->thumbnail, want.thumbnail) << id;
    }
    // Nothing partial anywhere: every listed model is whole and self-consistent, and
    // descriptors and metadata name the same set of models.
    bool more = false;
    auto all = (*store)->ListMeta("", 1 << 20, &more);
    ASSERT_TRUE(all.ok());
    size_t descriptors = 0;
    ASSERT_TRUE((*store)
                    ->ForEachDescriptor([&](const std::string&, uint32_t, std::string_view) {
                      ++descriptors;
                      return absl::OkStatus();
                    })
                    .ok());
    EXPECT_EQ(descriptors, all->size());
    EXPECT_GE(all->size(), acked.size());
    EXPECT_LE(all->size(), acked.size() + 1);  // at most the one in flight
    for (const auto& [id, meta] : *all) {
      auto got = (*store)->Get(id, ReadParts{true, true, true});
      ASSERT_TRUE(got.ok()) << id;
      const uint32_t stored_seed = std::stoul(meta.substr(5));
      const ModelRecord want = RecordFor(id, stored_seed);
      EXPECT_EQ(got->original, want.original) << id;
      EXPECT_EQ(got->descriptor, want.descriptor) << id;
      EXPECT_EQ(got->thumbnail, want.thumbnail) << id;
      // The in-flight write made it: from now on it is as good as acknowledged.
      uint32_t& known = acked[id];
      known = std::max(known, stored_seed);
    }
  }
  std::cout << acked.size() << " models acknowledged over 3 SIGKILLed writers\n";
  EXPECT_GE(acked.size(), 3u * 15 * 3 / 4 / 2);  // sanity: the rounds did write
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lightbone::index
