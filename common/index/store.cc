// File: store.cc
//
// ShardStore on RocksDB: column families "meta", "original", "descriptor", "thumbnail",
// all keyed by model id, so a model's parts sort together in every family and a prefix
// scan of one family (the descriptors at start-up) never reads the large originals.
//
// Durability: a Put or Delete is one WriteBatch over every family written with
// WriteOptions::sync, so the WAL record holding the whole model is on disk before the
// call returns, and recovery replays it whole or not at all. An overwrite rewrites every
// part in the same batch, so no mixture of old and new parts can ever be observed.
//
// Descriptor values are a 4-byte little-endian layout version followed by the bytes, so
// a shard restarted after a feature change can tell stale descriptors apart.
#include "common/index/store.h"

#include <rocksdb/db.h>
#include <rocksdb/options.h>
#include <rocksdb/slice.h>
#include <rocksdb/transaction_log.h>
#include <rocksdb/write_batch.h>

#include <array>
#include <functional>
#include <mutex>

#include "absl/strings/str_cat.h"

namespace lightbone::index {
namespace {

enum Family { kMeta = 0, kOriginal, kDescriptor, kThumbnail, kFamilies };
constexpr std::array<const char*, kFamilies> kFamilyNames = {"meta", "original", "descriptor",
                                                             "thumbnail"};
// Put/Delete of one id check existence then write; a stripe lock makes the pair atomic
// against another writer of the same id without serializing unrelated writers (whose
// synced batches RocksDB then commits together).
constexpr size_t kLockStripes = 64;

std::string EncodeDescriptor(uint32_t version, const std::string& bytes) {
  std::string value;
  value.reserve(4 + bytes.size());
  for (int i = 0; i < 4; ++i) value.push_back(static_cast<char>((version >> (8 * i)) & 0xff));
  value.append(bytes);
  return value;
}

bool DecodeVersion(rocksdb::Slice value, uint32_t* version) {
  if (value.size() < 4) return false;
  const auto* p = reinterpret_cast<const unsigned char*>(value.data());
  *version = uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24;
  return true;
}

absl::Status FromRocks(const rocksdb::Status& s, const std::string& what) {
  if (s.ok()) return absl::OkStatus();
  const std::string msg = absl::StrCat(what, ": ", s.ToString());
  if (s.IsNotFound()) return absl::NotFoundError(msg);
  if (s.IsBusy() || s.IsTryAgain() || s.IsTimedOut()) return absl::UnavailableError(msg);
  if (s.IsCorruption()) return absl::DataLossError(msg);
  return absl::InternalError(msg);
}

}  // namespace

struct ShardStore::Impl {
  std::unique_ptr<rocksdb::DB> db;
  std::vector<rocksdb::ColumnFamilyHandle*> handles;  // index: Family + 1 (0 = default)
  std::array<std::mutex, kLockStripes> stripes;

  rocksdb::ColumnFamilyHandle* cf(Family f) const { return handles[f + 1]; }
  std::mutex& StripeFor(const std::string& id) {
    return stripes[std::hash<std::string>{}(id) % kLockStripes];
  }
  bool Exists(const std::string& id) const {
    rocksdb::PinnableSlice value;
    return db->Get(rocksdb::ReadOptions(), cf(kMeta), id, &value).ok();
  }

  ~Impl() {
    if (!db) return;
    // Handles go before the DB (RocksDB asserts on live references at close).
    for (auto* h : handles) db->DestroyColumnFamilyHandle(h);
    handles.clear();
    db->Close();
  }
};

absl::StatusOr<std::unique_ptr<ShardStore>> ShardStore::Open(const std::string& path) {
  rocksdb::Options options;
  options.create_if_missing = true;
  options.create_missing_column_families = true;
  options.keep_log_file_num = 5;  // RocksDB's own info logs, not the WAL
  std::vector<rocksdb::ColumnFamilyDescriptor> families;
  families.emplace_back(rocksdb::kDefaultColumnFamilyName, rocksdb::ColumnFamilyOptions(options));
  for (int f = 0; f < kFamilies; ++f) {
    rocksdb::ColumnFamilyOptions cf_options(options);
    if (f == kOriginal || f == kThumbnail) {
      // Model files (up to tens of MiB) and PNGs go to blob files, so compactions move
      // only the small keys and references instead of rewriting the large values.
      cf_options.enable_blob_files = true;
      cf_options.min_blob_size = 4096;
    }
    families.emplace_back(kFamilyNames[f], cf_options);
  }

  auto impl = std::make_unique<Impl>();
  rocksdb::DB* raw = nullptr;
  rocksdb::Status s =
      rocksdb::DB::Open(rocksdb::DBOptions(options), path, families, &impl->handles, &raw);
  if (!s.ok()) {
    const std::string text = s.ToString();
    if (s.IsIOError() && text.find("lock") != std::string::npos) {
      return absl::UnavailableError(absl::StrCat(
          "shard store ", path, " is locked (another lightbone-shard has it open?): ", text));
    }
    if (s.IsCorruption()) {
      return absl::DataLossError(absl::StrCat("shard store ", path, " is corrupt: ", text));
    }
    return absl::InternalError(absl::StrCat("cannot open shard store ", path, ": ", text));
  }
  impl->db.reset(raw);
  return std::unique_ptr<ShardStore>(new ShardStore(std::move(impl)));
}

ShardStore::ShardStore(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ShardStore::~ShardStore() = default;

absl::Status ShardStore::Put(const ModelRecord& record, bool overwrite, bool* replaced) {
  if (replaced != nullptr) *replaced = false;
  if (record.id.empty()) return absl::InvalidArgumentError("model id is empty");
  std::lock_guard<std::mutex> lock(impl_->StripeFor(record.id));
  const bool exists = impl_->Exists(record.id);
  if (exists && !overwrite) {
    return absl::AlreadyExistsError(absl::StrCat("model '", record.id, "' already exists"));
  }
  // Every part is written, empty or not, so an overwrite leaves nothing of the old model.
  rocksdb::WriteBatch batch;
  rocksdb::Status s = batch.Put(impl_->cf(kMeta), record.id, record.meta);
  if (s.ok()) s = batch.Put(impl_->cf(kOriginal), record.id, record.original);
  if (s.ok()) {
    s = batch.Put(impl_->cf(kDescriptor), record.id,
                  EncodeDescriptor(record.descriptor_version, record.descriptor));
  }
  if (s.ok()) s = batch.Put(impl_->cf(kThumbnail), record.id, record.thumbnail);
  rocksdb::WriteOptions wo;
  wo.sync = true;
  if (s.ok()) s = impl_->db->Write(wo, &batch);
  if (!s.ok()) return FromRocks(s, absl::StrCat("put '", record.id, "'"));
  if (replaced != nullptr) *replaced = exists;
  return absl::OkStatus();
}

absl::StatusOr<ModelRecord> ShardStore::Get(const std::string& id, const ReadParts& parts) const {
  // One snapshot for all parts: a concurrent overwrite is seen wholly or not at all.
  const rocksdb::Snapshot* snapshot = impl_->db->GetSnapshot();
  rocksdb::ReadOptions ro;
  ro.snapshot = snapshot;
  ModelRecord record;
  record.id = id;
  auto read = [&](Family f, std::string* out) { return impl_->db->Get(ro, impl_->cf(f), id, out); };
  rocksdb::Status s = read(kMeta, &record.meta);
  if (s.ok() && parts.original) s = read(kOriginal, &record.original);
  if (s.ok() && parts.thumbnail) s = read(kThumbnail, &record.thumbnail);
  if (s.ok() && parts.descriptor) {
    std::string value;
    s = read(kDescriptor, &value);
    if (s.ok()) {
      if (!DecodeVersion(value, &record.descriptor_version)) {
        s = rocksdb::Status::Corruption("descriptor value shorter than its version");
      } else {
        record.descriptor = value.substr(4);
      }
    }
  }
  impl_->db->ReleaseSnapshot(snapshot);
  if (s.IsNotFound()) return absl::NotFoundError(absl::StrCat("model '", id, "' not found"));
  if (!s.ok()) return FromRocks(s, absl::StrCat("get '", id, "'"));
  return record;
}

absl::Status ShardStore::Delete(const std::string& id) {
  std::lock_guard<std::mutex> lock(impl_->StripeFor(id));
  if (!impl_->Exists(id)) return absl::NotFoundError(absl::StrCat("model '", id, "' not found"));
  rocksdb::WriteBatch batch;
  rocksdb::Status s;
  for (int f = 0; f < kFamilies && s.ok(); ++f) {
    s = batch.Delete(impl_->cf(static_cast<Family>(f)), id);
  }
  rocksdb::WriteOptions wo;
  wo.sync = true;
  if (s.ok()) s = impl_->db->Write(wo, &batch);
  return FromRocks(s, absl::StrCat("delete '", id, "'"));
}

bool ShardStore::Contains(const std::string& id) const { return impl_->Exists(id); }

std::vector<std::optional<std::string>> ShardStore::GetMetas(
    const std::vector<std::string>& ids) const {
  std::vector<rocksdb::Slice> keys(ids.begin(), ids.end());
  std::vector<rocksdb::PinnableSlice> values(ids.size());
  std::vector<rocksdb::Status> statuses(ids.size());
  impl_->db->MultiGet(rocksdb::ReadOptions(), impl_->cf(kMeta), ids.size(), keys.data(),
                      values.data(), statuses.data());
  std::vector<std::optional<std::string>> out(ids.size());
  for (size_t i = 0; i < ids.size(); ++i) {
    if (statuses[i].ok()) out[i] = values[i].ToString();
  }
  return out;
}

absl::Status ShardStore::ForEachDescriptor(
    const std::function<absl::Status(const std::string& id, uint32_t version,
                                     std::string_view descriptor)>& fn) const {
  rocksdb::ReadOptions ro;
  ro.fill_cache = false;  // a one-pass scan at start-up; keep the cache for lookups
  ro.readahead_size = 2 << 20;
  std::unique_ptr<rocksdb::Iterator> it(impl_->db->NewIterator(ro, impl_->cf(kDescriptor)));
  for (it->SeekToFirst(); it->Valid(); it->Next()) {
    const std::string id = it->key().ToString();
    uint32_t version = 0;
    const rocksdb::Slice value = it->value();
    if (!DecodeVersion(value, &version)) {
      return absl::DataLossError(
          absl::StrCat("descriptor of '", id, "' is shorter than its version prefix"));
    }
    absl::Status st = fn(id, version, std::string_view(value.data() + 4, value.size() - 4));
    if (!st.ok()) return st;
  }
  return FromRocks(it->status(), "scanning descriptors");
}

absl::StatusOr<std::vector<std::pair<std::string, std::string>>> ShardStore::ListMeta(
    const std::string& start_after, size_t limit, bool* more) const {
  if (more != nullptr) *more = false;
  std::vector<std::pair<std::string, std::string>> out;
  std::unique_ptr<rocksdb::Iterator> it(
      impl_->db->NewIterator(rocksdb::ReadOptions(), impl_->cf(kMeta)));
  it->Seek(start_after);
  if (it->Valid() && it->key() == rocksdb::Slice(start_after)) it->Next();
  for (; it->Valid() && out.size() < limit; it->Next()) {
    out.emplace_back(it->key().ToString(), it->value().ToString());
  }
  if (more != nullptr) *more = it->Valid();
  absl::Status st = FromRocks(it->status(), "listing models");
  if (!st.ok()) return st;
  return out;
}

uint64_t ShardStore::ApproximateDiskBytes() const {
  uint64_t total = 0;
  for (int f = 0; f < kFamilies; ++f) {
    for (const char* property : {"rocksdb.total-sst-files-size", "rocksdb.total-blob-file-size"}) {
      uint64_t bytes = 0;
      if (impl_->db->GetIntProperty(impl_->cf(static_cast<Family>(f)), property, &bytes)) {
        total += bytes;
      }
    }
  }
  // Not yet flushed models live in the WAL only.
  rocksdb::VectorLogPtr wals;
  if (impl_->db->GetSortedWalFiles(wals).ok()) {
    for (const auto& wal : wals) {
      if (wal->Type() == rocksdb::kAliveLogFile) total += wal->SizeFileBytes();
    }
  }
  return total;
}

}  // namespace lightbone::index

namespace lightbone::index {

uint64_t ShardStore::ApproximateCount() const {
  uint64_t keys = 0;
  if (!impl_->db->GetIntProperty(impl_->cf(kDescriptor), "rocksdb.estimate-num-keys", &keys)) {
    return 0;
  }
  return keys;
}

}  // namespace lightbone::index
