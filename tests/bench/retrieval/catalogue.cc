// File: catalogue.cc
//
// The real set's extraction and cache, the synthetic catalogue, distance statistics
// (see catalogue.h).
#include "tests/bench/retrieval/catalogue.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <numeric>
#include <sstream>
#include <thread>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "common/lfd/cameras.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/match.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/render/renderer.h"

namespace lightbone::bench {
namespace {

using lfd::kDescriptorBytes;
using lfd::kImageStride;

constexpr char kMagic[8] = {'L', 'B', 'R', 'E', 'A', 'L', '1', '\n'};

uint64_t SplitMix(uint64_t* state) {
  uint64_t z = (*state += 0x9e3779b97f4a7c15ULL);
  z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ULL;
  z = (z ^ (z >> 27)) * 0x94d049bb133111ebULL;
  return z ^ (z >> 31);
}

struct Source {
  std::string name;  // "furniture:<relative path>" or "cgal:<file>"
  std::string path;
};

std::vector<Source> ListSources(const RealOptions& o) {
  std::vector<Source> out;
  std::ifstream tsv(o.tsv);
  std::string line;
  std::getline(tsv, line);  // header
  while (std::getline(tsv, line)) {
    std::stringstream ss(line);
    std::string field, model;
    for (int i = 0; i < 4; ++i) std::getline(ss, field, '\t');
    std::getline(ss, model, '\t');
    if (!model.empty()) out.push_back({"furniture:" + model, o.data_dir + "/furniture/" + model});
  }
  std::vector<std::string> cgal;
  std::error_code ec;
  for (const auto& e : std::filesystem::directory_iterator(o.data_dir + "/cgal/meshes", ec)) {
    if (e.path().extension() == ".off") cgal.push_back(e.path().filename().string());
  }
  std::sort(cgal.begin(), cgal.end());
  for (const auto& f : cgal) out.push_back({"cgal:" + f, o.data_dir + "/cgal/meshes/" + f});
  return out;
}

absl::StatusOr<mesh::TriangleMesh> Variant(const mesh::TriangleMesh& m, int t, uint64_t seed) {
  switch (t % 4) {
    case 2: {
      mesh::NoiseOptions noise;
      noise.amplitude = 0.01f;
      noise.per_axis_extent = true;
      auto jittered = mesh::JitterVertices(m, seed, noise);
      if (!jittered.ok()) return jittered.status();
      return mesh::RandomSimilarity(*jittered, seed + 1);
    }
    case 3: {
      auto decimated = mesh::DeleteRandomFaces(m, seed);
      if (!decimated.ok()) return decimated.status();
      return mesh::RandomSimilarity(*decimated, seed + 1);
    }
    default:
      return mesh::RandomSimilarity(m, seed);
  }
}

std::string CachePath(const RealOptions& o) {
  return absl::StrCat(o.cache_dir, "/real-v", lfd::kDescriptorVersion, "-t", o.variants, ".bin");
}

absl::StatusOr<RealSet> ReadCache(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return absl::NotFoundError(path);
  char magic[8];
  uint64_t count = 0;
  if (!in.read(magic, 8) || std::memcmp(magic, kMagic, 8) != 0 ||
      !in.read(reinterpret_cast<char*>(&count), 8)) {
    return absl::DataLossError(path + ": not a real-set cache");
  }
  RealSet set;
  set.bytes.resize(count * kDescriptorBytes);
  for (uint64_t i = 0; i < count; ++i) {
    uint32_t family = 0, len = 0;
    uint8_t variant = 0;
    in.read(reinterpret_cast<char*>(&family), 4);
    in.read(reinterpret_cast<char*>(&variant), 1);
    in.read(reinterpret_cast<char*>(&len), 4);
    std::string name(len, '\0');
    in.read(name.data(), len);
    in.read(reinterpret_cast<char*>(set.bytes.data() + i * kDescriptorBytes), kDescriptorBytes);
    if (!in) return absl::DataLossError(path + ": truncated");
    set.names.push_back(std::move(name));
    set.family.push_back(family);
    set.variant.push_back(variant);
  }
  set.source = path;
  return set;
}

absl::Status WriteCache(const RealSet& set, const std::string& path) {
  const std::string tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    const uint64_t count = set.size();
    out.write(kMagic, 8);
    out.write(reinterpret_cast<const char*>(&count), 8);
    for (size_t i = 0; i < set.size(); ++i) {
      const uint32_t len = static_cast<uint32_t>(set.names[i].size());
      out.write(reinterpret_cast<const char*>(&set.family[i]), 4);
      out.write(reinterpret_cast<const char*>(&set.variant[i]), 1);
      out.write(reinterpret_cast<const char*>(&len), 4);
      out.write(set.names[i].data(), len);
      out.write(reinterpret_cast<const char*>(set.at(i)), kDescriptorBytes);
    }
    if (!out) return absl::InternalError("cannot write " + tmp);
  }
  std::filesystem::rename(tmp, path);
  return absl::OkStatus();
}

double Percentile(const std::vector<double>& sorted, double p) {
  if (sorted.empty()) return 0;
  size_t rank = static_cast<size_t>(std::ceil(p * sorted.size()));
  rank = std::clamp<size_t>(rank, 1, sorted.size());
  return sorted[rank - 1];
}

// Runs fn(i) for i in [0, n) on `threads` threads.
template <typename Fn>
void ParallelFor(size_t n, int threads, Fn fn) {
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < std::max(1, threads); ++t) {
    pool.emplace_back([&] {
      for (size_t i; (i = next.fetch_add(1)) < n;) fn(i);
    });
  }
  for (auto& th : pool) th.join();
}

}  // namespace

nlohmann::json Summary(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const double mean = v.empty() ? 0 : std::accumulate(v.begin(), v.end(), 0.0) / v.size();
  return {{"n", v.size()},
          {"mean", mean},
          {"p10", Percentile(v, 0.10)},
          {"p50", Percentile(v, 0.50)},
          {"p90", Percentile(v, 0.90)},
          {"p99", Percentile(v, 0.99)},
          {"max", v.empty() ? 0 : v.back()}};
}

absl::StatusOr<RealSet> LoadOrExtractRealSet(const RealOptions& o) {
  const std::string path = CachePath(o);
  auto cached = ReadCache(path);
  if (cached.ok()) {
    std::fprintf(stderr, "real set: %zu descriptors from %s\n", cached->size(), path.c_str());
    return cached;
  }
  std::error_code ec;
  std::filesystem::create_directories(o.cache_dir, ec);
  const std::vector<Source> sources = ListSources(o);
  if (sources.empty()) {
    return absl::NotFoundError("no meshes: check --data (" + o.data_dir + ") and the TSV " + o.tsv);
  }
  std::fprintf(stderr, "real set: extracting %zu meshes x %d copies (cache %s)\n", sources.size(),
               o.variants + 1, path.c_str());
  // Per source: its descriptors in variant order (empty when the mesh does not load).
  std::vector<std::vector<std::vector<uint8_t>>> per(sources.size());
  std::atomic<size_t> done{0}, failed{0};
  const std::clock_t cpu0 = std::clock();
  ParallelFor(sources.size(), o.threads, [&](size_t s) {
    auto renderer = render::ThreadRenderer();
    auto m = mesh::LoadMeshFile(sources[s].path);
    if (!renderer.ok() || !m.ok()) {
      ++failed;
      return;
    }
    for (int t = 0; t <= o.variants; ++t) {
      absl::StatusOr<mesh::TriangleMesh> copy =
          t == 0 ? absl::StatusOr<mesh::TriangleMesh>(*m) : Variant(*m, t, 1000003ULL * s + 7919ULL * t);
      if (!copy.ok()) {
        if (t == 0) break;
        continue;
      }
      auto d = lfd::ExtractDescriptor(*copy, *renderer);
      if (!d.ok()) {
        if (t == 0) break;  // the original must exist for its family to count
        continue;
      }
      per[s].emplace_back(d->begin(), d->end());
      per[s].back().push_back(static_cast<uint8_t>(t));  // variant tag, stripped below
    }
    if (per[s].empty()) ++failed;
    const size_t n = ++done;
    if (n % 25 == 0) std::fprintf(stderr, "  %zu / %zu meshes\n", n, sources.size());
  });
  RealSet set;
  uint32_t family = 0;
  for (size_t s = 0; s < sources.size(); ++s) {
    if (per[s].empty()) continue;
    for (auto& d : per[s]) {
      const int t = d.back();
      d.pop_back();
      set.names.push_back(absl::StrCat(sources[s].name, "#", t));
      set.family.push_back(family);
      set.variant.push_back(static_cast<uint8_t>(t));
      set.bytes.insert(set.bytes.end(), d.begin(), d.end());
    }
    ++family;
  }
  set.extract_cpu_s = static_cast<double>(std::clock() - cpu0) / CLOCKS_PER_SEC;
  std::fprintf(stderr, "real set: %zu descriptors of %u meshes (%zu failed to load/describe), %.0f s CPU\n",
               set.size(), family, failed.load(), set.extract_cpu_s);
  if (set.size() == 0) return absl::InternalError("no descriptor could be extracted");
  auto written = WriteCache(set, path);
  if (!written.ok()) return written;
  set.source = path;
  return set;
}

std::string Catalogue::Id(size_t i) { return absl::StrFormat("m%07zu", i); }

size_t Catalogue::Parent(size_t i) const {
  if (i < real_->size()) return i;
  uint64_t state = seed_ * 0xd1342543de82ef95ULL + i * 0x9e3779b97f4a7c15ULL;
  SplitMix(&state);
  return SplitMix(&state) % real_->size();
}

size_t Catalogue::Fill(size_t i, uint8_t* out) const {
  const size_t r = real_->size();
  if (i < r) {
    std::memcpy(out, real_->at(i), kDescriptorBytes);
    return i;
  }
  uint64_t state = seed_ * 0xd1342543de82ef95ULL + i * 0x9e3779b97f4a7c15ULL;
  SplitMix(&state);
  const size_t parent = SplitMix(&state) % r;
  const uint8_t* src = real_->at(parent);
  int lf[lfd::kLightFields];
  std::iota(lf, lf + lfd::kLightFields, 0);
  for (int k = lfd::kLightFields - 1; k > 0; --k) {
    std::swap(lf[k], lf[SplitMix(&state) % (k + 1)]);
  }
  const auto& perms = lfd::RotationPermutations();
  // This model's amplitude: log-uniform in [noise / 2, 2 * noise] (real transformed copies
  // lie at widely spread distances from their originals, not at one distance).
  const double u = static_cast<double>(SplitMix(&state) >> 11) * 0x1.0p-53;
  const int amplitude = static_cast<int>(std::lround(noise_ * std::exp2(2 * u - 1)));
  const int span = 2 * amplitude + 1;
  for (int l = 0; l < lfd::kLightFields; ++l) {
    const auto& perm = perms[SplitMix(&state) % lfd::kRotations];
    for (int v = 0; v < lfd::kViews; ++v) {
      const uint8_t* from = src + (lf[l] * lfd::kViews + perm[v]) * kImageStride;
      uint8_t* to = out + (l * lfd::kViews + v) * kImageStride;
      std::memcpy(to, from, kImageStride);
      if (amplitude == 0) continue;
      uint64_t bits = 0;
      for (int c = 0; c < lfd::kDepthOffset + 2; ++c) {  // coefficients and depth bytes
        if (c % 8 == 0) bits = SplitMix(&state);
        const int offset = static_cast<int>(((bits & 0xff) * span) >> 8) - amplitude;
        bits >>= 8;
        to[c] = static_cast<uint8_t>(std::clamp(int{to[c]} + offset, 0, 255));
      }
    }
  }
  return parent;
}

nlohmann::json DistanceStats(const Catalogue& catalogue, size_t queries, int threads) {
  const RealSet& real = catalogue.real();
  const size_t r = real.size();
  Catalogue unbounded(&real, 2 * r, catalogue.seed(), catalogue.noise());
  std::vector<uint8_t> synth(r * kDescriptorBytes);
  std::vector<size_t> parent(r);
  for (size_t i = 0; i < r; ++i) parent[i] = unbounded.Fill(r + i, synth.data() + i * kDescriptorBytes);

  std::vector<size_t> originals;
  for (size_t i = 0; i < r; ++i) {
    if (real.variant[i] == 0) originals.push_back(i);
  }
  queries = std::min(queries, originals.size());
  struct Row {
    double nn1[2], nn10[2], median[2];
  };
  std::vector<Row> rows(queries);
  ParallelFor(queries, threads, [&](size_t qi) {
    const size_t q = originals[qi * originals.size() / queries];
    for (int set = 0; set < 2; ++set) {
      std::vector<double> d;
      d.reserve(r);
      for (size_t j = 0; j < r; ++j) {
        if (set == 0 && j == q) continue;
        const uint8_t* m = set == 0 ? real.at(j) : synth.data() + j * kDescriptorBytes;
        d.push_back(lfd::ModelDistance(real.at(q), m));
      }
      std::sort(d.begin(), d.end());
      rows[qi].nn1[set] = d[0];
      rows[qi].nn10[set] = d[std::min<size_t>(9, d.size() - 1)];
      rows[qi].median[set] = d[d.size() / 2];
    }
  });
  std::vector<double> nn1[2], nn10[2], med[2];
  for (const Row& row : rows) {
    for (int s = 0; s < 2; ++s) {
      nn1[s].push_back(row.nn1[s]);
      nn10[s].push_back(row.nn10[s]);
      med[s].push_back(row.median[s]);
    }
  }
  // Real variant -> its family's original, against synthetic -> parent.
  std::vector<size_t> original_of(r, SIZE_MAX);
  for (size_t i = 0; i < r; ++i) {
    if (real.variant[i] == 0) original_of[i] = i;
  }
  for (size_t i = 0; i < r; ++i) {
    if (real.variant[i] != 0) {
      for (size_t j = i; j-- > 0;) {
        if (real.family[j] == real.family[i] && real.variant[j] == 0) {
          original_of[i] = j;
          break;
        }
      }
    }
  }
  std::vector<size_t> variants;
  for (size_t i = 0; i < r; ++i) {
    if (real.variant[i] != 0 && original_of[i] != SIZE_MAX) variants.push_back(i);
  }
  const size_t pairs = std::min<size_t>(400, std::min(variants.size(), r));
  std::vector<double> family_d(pairs), parent_d(pairs);
  ParallelFor(pairs, threads, [&](size_t p) {
    const size_t v = variants[p * variants.size() / pairs];
    family_d[p] = lfd::ModelDistance(real.at(original_of[v]), real.at(v));
    const size_t s = p * r / pairs;
    parent_d[p] = lfd::ModelDistance(real.at(parent[s]), synth.data() + s * kDescriptorBytes);
  });
  return {
      {"queries", queries},
      {"set_size", r},
      {"real", {{"nearest", Summary(nn1[0])}, {"tenth", Summary(nn10[0])}, {"median", Summary(med[0])}}},
      {"synthetic",
       {{"nearest", Summary(nn1[1])}, {"tenth", Summary(nn10[1])}, {"median", Summary(med[1])}}},
      {"real_variant_to_original", Summary(family_d)},
      {"synthetic_to_parent", Summary(parent_d)},
  };
}

}  // namespace lightbone::bench
