// lightbone-bench-cascade: the early-jump-out cascade (CascadeIndex) against exhaustive
// full matching on catalogues grown from real LightField descriptors.
//
// The real set: every model of the furniture-dev catalogue and every CGAL sample mesh
// (data/cgal/meshes/*.off) that loads, plus --variants transformed copies of each,
// re-rendered and described again: copy 1 a random similarity (rotation, translation,
// scale, mirror), copy 2 +-1% per-axis vertex noise then a similarity, copy 3 20% of the
// faces deleted then a similarity (further copies repeat the cycle with other seeds).
// Extraction takes a few minutes of CPU once; the set is cached in
// $TMPDIR/lightbone_cascade_real_d<descriptor version>_v<variants>.bin.
// A catalogue of N models: the real set, then synthetic models, each a random real
// descriptor with its 10 light fields in a random order, each light field's views
// permuted by one of the 60 dodecahedron rotations (both leave every LightField distance
// unchanged but change every byte position), and every coefficient and depth byte moved
// by an independent offset in [-noise, +noise] (clamped).
//
// Queries: --queries real descriptors spread over the real set (originals and
// transformed copies), each excluded from its own search. For each catalogue size:
// one-thread latency (wall and thread CPU) of the cascade, of exhaustive search
// (SearchOptions::exhaustive, the same full match as FlatIndex) and of FlatIndex (up to
// --flat_max models), recall@k of the cascade against exhaustive (a hit whose exact
// distance ties the k-th exhaustive one counts), the drop rate (queries where the
// cascade missed at least one exhaustive top-k model), kept fraction and time per
// stage, the same for sketch queries (2 silhouettes of the query model), and for
// several query descriptors (the query with its family's other real descriptors as
// extra orientations; distance = minimum).
//
//   lightbone-bench-cascade [--models 10000,100000] [--queries 100] [--k 10]
//       [--threads 1] [--noise 24] [--variants 3] [--flat_max 10000] [--json]
//       [--keep 0.12,0.02,0.005] [--floor 100,30,12] [--sketch_keep 0.05]
#include <time.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "common/index/cascade_index.h"
#include "common/index/flat_index.h"
#include "common/lfd/cameras.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/match.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/render/renderer.h"

namespace lightbone::index {
namespace {

using lfd::kDescriptorBytes;
using lfd::kImageStride;

std::string Env(const char* name, const std::string& fallback) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' ? v : fallback;
}

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
double ProcessCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}
double WallMs() {
  return std::chrono::duration<double, std::milli>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

struct RealSet {
  std::vector<uint32_t> family;
  std::vector<uint8_t> variant;
  std::vector<std::vector<uint8_t>> d;
};

absl::StatusOr<mesh::TriangleMesh> Variant(const mesh::TriangleMesh& m, int t, uint64_t seed) {
  switch ((t - 1) % 3) {
    case 0:
      return mesh::RandomSimilarity(m, seed);
    case 1: {
      mesh::NoiseOptions noise;
      noise.amplitude = 0.01f;
      noise.per_axis_extent = true;
      auto j = mesh::JitterVertices(m, seed, noise);
      if (!j.ok()) return j.status();
      return mesh::RandomSimilarity(*j, seed + 1);
    }
    default: {
      auto d = mesh::DeleteRandomFaces(m, seed);
      if (!d.ok()) return d.status();
      return mesh::RandomSimilarity(*d, seed + 1);
    }
  }
}

RealSet LoadReal(int variants) {
  RealSet out;
  const std::string cache = (std::filesystem::temp_directory_path() /
                             ("lightbone_cascade_real_d" + std::to_string(lfd::kDescriptorVersion) + "_v" +
                              std::to_string(variants) + ".bin"))
                                .string();
  {
    std::ifstream in(cache, std::ios::binary);
    uint32_t fam;
    uint8_t var;
    std::vector<uint8_t> d(kDescriptorBytes);
    while (in.read(reinterpret_cast<char*>(&fam), 4) && in.read(reinterpret_cast<char*>(&var), 1) &&
           in.read(reinterpret_cast<char*>(d.data()), kDescriptorBytes)) {
      out.family.push_back(fam);
      out.variant.push_back(var);
      out.d.push_back(d);
    }
    if (!out.d.empty()) return out;
  }
  const std::string src = LIGHTBONE_SOURCE_DIR;
  const std::string data = Env("LIGHTBONE_DATA", src + "/data");
  const std::string tsv_path = Env("LIGHTBONE_SHARED", src + "/../shared") + "/data/furniture-dev.tsv";
  std::vector<std::string> paths;
  std::ifstream tsv(tsv_path);
  if (!tsv) {
    std::fprintf(stderr, "cannot read %s\n", tsv_path.c_str());
    std::exit(1);
  }
  std::string line;
  std::getline(tsv, line);
  while (std::getline(tsv, line)) {
    std::stringstream ss(line);
    std::string field, model;
    for (int i = 0; i < 4; ++i) std::getline(ss, field, '\t');
    std::getline(ss, model, '\t');
    if (!model.empty()) paths.push_back(data + "/furniture/" + model);
  }
  std::vector<std::string> cgal;
  for (const auto& e : std::filesystem::directory_iterator(data + "/cgal/meshes")) {
    if (e.path().extension() == ".off") cgal.push_back(e.path().string());
  }
  std::sort(cgal.begin(), cgal.end());
  paths.insert(paths.end(), cgal.begin(), cgal.end());
  auto renderer = render::ThreadRenderer();
  if (!renderer.ok()) std::exit(1);
  std::ofstream o(cache + ".tmp", std::ios::binary);
  const double t0 = ProcessCpuMs();
  uint32_t family = 0;
  for (size_t i = 0; i < paths.size(); ++i) {
    auto m = mesh::LoadMeshFile(paths[i]);
    if (!m.ok()) continue;
    bool any = false;
    for (int t = 0; t <= variants; ++t) {
      absl::StatusOr<mesh::TriangleMesh> mm = t == 0 ? *m : Variant(*m, t, 1000 * i + t);
      if (!mm.ok()) continue;
      auto d = lfd::ExtractDescriptor(*mm, *renderer);
      if (!d.ok()) continue;
      const uint8_t var = static_cast<uint8_t>(t);
      o.write(reinterpret_cast<const char*>(&family), 4);
      o.write(reinterpret_cast<const char*>(&var), 1);
      o.write(reinterpret_cast<const char*>(d->data()), kDescriptorBytes);
      out.family.push_back(family);
      out.variant.push_back(var);
      out.d.push_back(*d);
      any = true;
    }
    if (any) ++family;
    if (i % 50 == 0) std::fprintf(stderr, "extracted %zu/%zu meshes\n", i, paths.size());
  }
  o.close();
  std::filesystem::rename(cache + ".tmp", cache);
  std::fprintf(stderr, "real set: %zu descriptors of %u meshes, %.0f s CPU\n", out.d.size(), family,
               (ProcessCpuMs() - t0) / 1e3);
  return out;
}

uint64_t SplitMix(uint64_t x) {
  x += 0x9e3779b97f4a7c15ULL;
  x = (x ^ (x >> 30)) * 0xbf58476d1ce4e5b9ULL;
  x = (x ^ (x >> 27)) * 0x94d049bb133111ebULL;
  return x ^ (x >> 31);
}

// Synthetic model i (>= real size): a pure function of (i, noise).
void Synthetic(const RealSet& real, size_t i, int noise, uint8_t* out) {
  std::mt19937_64 rng(SplitMix(i * 7919 + 17));
  const auto& parent = real.d[rng() % real.d.size()];
  const auto& perms = lfd::RotationPermutations();
  std::array<int, lfd::kLightFields> order;
  for (int k = 0; k < lfd::kLightFields; ++k) order[k] = k;
  for (int k = lfd::kLightFields - 1; k > 0; --k) std::swap(order[k], order[rng() % (k + 1)]);
  for (int k = 0; k < lfd::kLightFields; ++k) {
    const auto& p = perms[rng() % lfd::kRotations];
    for (int w = 0; w < lfd::kViews; ++w) {
      // New view w of new light field k = old view p[w] of old light field order[k]:
      // a rotation of the dodecahedron, which the match's 60 rotations absorb.
      const uint8_t* src = parent.data() + (order[k] * lfd::kViews + p[w]) * kImageStride;
      uint8_t* dst = out + (k * lfd::kViews + w) * kImageStride;
      std::memcpy(dst, src, kImageStride);
      for (int c = 0; c < lfd::kDepthOffset + 2; ++c) {  // coefficients and depth bytes
        const int off = noise == 0 ? 0 : static_cast<int>(rng() % (2 * noise + 1)) - noise;
        dst[c] = static_cast<uint8_t>(std::clamp(int{dst[c]} + off, 0, 255));
      }
    }
  }
}

std::string Id(size_t i) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "m%07zu", i);
  return buf;
}

std::vector<double> ParseList(const std::string& s) {
  std::vector<double> out;
  std::stringstream ss(s);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(std::atof(item.c_str()));
  return out;
}

struct Flags {
  std::vector<double> models = {10000, 100000};
  size_t queries = 100;
  size_t k = 10;
  int threads = 1;
  int noise = 24;
  int variants = 3;
  size_t flat_max = 10000;
  bool json = false;
  bool analyze = false;
  CascadeOptions cascade;
};

struct Result {
  std::string json;
};

std::string Fmt(const char* f, double v) {
  char buf[64];
  std::snprintf(buf, sizeof(buf), f, v);
  return buf;
}

// Recall by distance: cascade hits whose exact distance is <= the k-th exhaustive one.
size_t Found(const std::vector<SearchHit>& got, const std::vector<SearchHit>& want) {
  if (want.empty()) return 0;
  const uint32_t kth = want.back().distance;
  size_t found = 0;
  for (const auto& h : got) found += h.distance <= kth;  // cascade distances are exact
  return std::min(found, want.size());
}

std::string RunSize(const Flags& f, const RealSet& real, size_t n) {
  CascadeIndex cascade(f.cascade);
  cascade.Reserve(n);
  std::vector<uint8_t> d(kDescriptorBytes);
  const double t_fill = WallMs();
  for (size_t i = 0; i < n; ++i) {
    if (i < real.d.size()) {
      cascade.Add(Id(i), real.d[i].data());
    } else {
      Synthetic(real, i, f.noise, d.data());
      cascade.Add(Id(i), d.data());
    }
  }
  const double fill_ms = WallMs() - t_fill;
  std::unique_ptr<FlatIndex> flat;
  if (n <= f.flat_max) {
    flat = std::make_unique<FlatIndex>();
    flat->Reserve(n);
    for (size_t i = 0; i < std::min(n, real.d.size()); ++i) flat->Add(Id(i), real.d[i].data());
    for (size_t i = real.d.size(); i < n; ++i) {
      Synthetic(real, i, f.noise, d.data());
      flat->Add(Id(i), d.data());
    }
  }
  const size_t nreal = std::min(n, real.d.size());
  const size_t queries = std::min(f.queries, nreal);
  double found = 0, wanted = 0, dropped_queries = 0;
  double s_found = 0, s_wanted = 0, s_dropped = 0;
  double c_wall = 0, c_cpu = 0, e_wall = 0, e_cpu = 0, fl_wall = 0, fl_cpu = 0;
  double sk_wall = 0, sk_cpu = 0, ske_wall = 0, ske_cpu = 0;
  std::array<double, kCascadeRejectStages> kept{};
  std::array<double, kCascadeRejectStages + 1> ms{}, cms{};
  double sketch_kept = 0;
  double x_found = 0, x_wanted = 0, x_dropped = 0, x_cpu = 0, x_queries = 0;
  for (size_t qi = 0; qi < queries; ++qi) {
    const size_t m = qi * nreal / queries;
    const uint8_t* q = real.d[m].data();
    SearchOptions o;
    o.k = f.k;
    o.threads = f.threads;
    o.exclude_ids = {Id(m)};
    CascadeStats st;
    double w = WallMs(), c = ThreadCpuMs();
    const auto got = cascade.SearchModel(q, o, &st);
    c_wall += WallMs() - w;
    c_cpu += ThreadCpuMs() - c;
    o.exhaustive = true;
    w = WallMs(), c = ThreadCpuMs();
    const auto want = cascade.SearchModel(q, o);
    e_wall += WallMs() - w;
    e_cpu += ThreadCpuMs() - c;
    o.exhaustive = false;
    if (flat != nullptr && qi % 4 == 0) {
      w = WallMs(), c = ThreadCpuMs();
      const auto fl = flat->SearchModel(q, o);
      fl_wall += WallMs() - w;
      fl_cpu += ThreadCpuMs() - c;
      if (fl.size() != want.size() || (!fl.empty() && fl.back().distance != want.back().distance)) {
        std::fprintf(stderr, "flat and exhaustive cascade disagree on query %zu\n", m);
      }
    }
    const size_t fnd = Found(got, want);
    found += fnd;
    wanted += want.size();
    dropped_queries += fnd < want.size();
    size_t prev = st.candidates;
    for (int s = 0; s < kCascadeRejectStages; ++s) {
      kept[s] += prev == 0 ? 1.0 : static_cast<double>(st.kept[s]) / prev;
      prev = st.kept[s];
    }
    for (int s = 0; s <= kCascadeRejectStages; ++s) {
      ms[s] += st.ms[s];
      cms[s] += st.cpu_ms[s];
    }

    // Query-side extra orientations: the query with the other real descriptors of its
    // family (transformed re-extractions of the same mesh) as extra_lfd; each excluded.
    {
      std::vector<const uint8_t*> list = {q};
      SearchOptions xo = o;
      for (size_t i = 0; i < nreal; ++i) {
        if (i != m && real.family[i] == real.family[m]) {
          list.push_back(real.d[i].data());
          xo.exclude_ids.insert(Id(i));
        }
      }
      if (list.size() > 1) {
        c = ThreadCpuMs();
        const auto xgot = cascade.SearchModels(list, xo);
        x_cpu += ThreadCpuMs() - c;
        xo.exhaustive = true;
        const auto xwant = cascade.SearchModels(list, xo);
        const size_t xf = Found(xgot, xwant);
        x_found += xf;
        x_wanted += xwant.size();
        x_dropped += xf < xwant.size();
        x_queries += 1;
      }
    }

    // Sketch: two silhouettes of the query model (views 0 and 7 of light fields 0 and 3).
    std::vector<uint8_t> sketch(2 * kImageStride);
    std::memcpy(sketch.data(), q, kImageStride);
    std::memcpy(sketch.data() + kImageStride, q + (3 * lfd::kViews + 7) * kImageStride, kImageStride);
    w = WallMs(), c = ThreadCpuMs();
    const auto sgot = cascade.SearchSketch(sketch.data(), 2, o, &st);
    sk_wall += WallMs() - w;
    sk_cpu += ThreadCpuMs() - c;
    sketch_kept += static_cast<double>(st.kept[0]) / std::max<size_t>(1, st.candidates);
    o.exhaustive = true;
    w = WallMs(), c = ThreadCpuMs();
    const auto swant = cascade.SearchSketch(sketch.data(), 2, o);
    ske_wall += WallMs() - w;
    ske_cpu += ThreadCpuMs() - c;
    const size_t sf = Found(sgot, swant);
    s_found += sf;
    s_wanted += swant.size();
    s_dropped += sf < swant.size();
  }
  const double nq = static_cast<double>(queries);
  const size_t flat_queries = (queries + 3) / 4;
  std::string j = "{\"models\": " + std::to_string(n) + ", \"queries\": " + std::to_string(queries) +
                  ", \"k\": " + std::to_string(f.k) + ", \"threads\": " + std::to_string(f.threads);
  j += ", \"bytes_per_model\": " + Fmt("%.0f", static_cast<double>(cascade.MemoryBytes()) / n);
  j += ", \"fill_ms\": " + Fmt("%.0f", fill_ms);
  j += ", \"cascade_ms\": " + Fmt("%.3f", c_wall / nq) + ", \"cascade_cpu_ms\": " + Fmt("%.3f", c_cpu / nq);
  j += ", \"exhaustive_ms\": " + Fmt("%.3f", e_wall / nq) +
       ", \"exhaustive_cpu_ms\": " + Fmt("%.3f", e_cpu / nq);
  if (flat != nullptr) {
    j += ", \"flat_ms\": " + Fmt("%.3f", fl_wall / flat_queries) +
         ", \"flat_cpu_ms\": " + Fmt("%.3f", fl_cpu / flat_queries);
  }
  j += ", \"recall\": " + Fmt("%.4f", found / wanted) + ", \"drop_rate\": " + Fmt("%.4f", dropped_queries / nq);
  j += ", \"kept\": [";
  for (int s = 0; s < kCascadeRejectStages; ++s) j += (s ? ", " : "") + Fmt("%.4f", kept[s] / nq);
  j += "], \"rejected\": [";
  for (int s = 0; s < kCascadeRejectStages; ++s) j += (s ? ", " : "") + Fmt("%.4f", 1 - kept[s] / nq);
  j += "], \"stage_ms\": [";
  for (int s = 0; s <= kCascadeRejectStages; ++s) j += (s ? ", " : "") + Fmt("%.3f", ms[s] / nq);
  j += "], \"stage_cpu_ms\": [";
  for (int s = 0; s <= kCascadeRejectStages; ++s) j += (s ? ", " : "") + Fmt("%.3f", cms[s] / nq);
  j += "], \"sketch_ms\": " + Fmt("%.3f", sk_wall / nq) + ", \"sketch_cpu_ms\": " + Fmt("%.3f", sk_cpu / nq);
  j += ", \"sketch_exhaustive_ms\": " + Fmt("%.3f", ske_wall / nq) +
       ", \"sketch_exhaustive_cpu_ms\": " + Fmt("%.3f", ske_cpu / nq);
  j += ", \"sketch_recall\": " + Fmt("%.4f", s_found / s_wanted) +
       ", \"sketch_drop_rate\": " + Fmt("%.4f", s_dropped / nq) +
       ", \"sketch_kept\": " + Fmt("%.4f", sketch_kept / nq);
  if (x_queries > 0) {
    j += ", \"multi_queries\": " + Fmt("%.0f", x_queries) +
         ", \"multi_cpu_ms\": " + Fmt("%.3f", x_cpu / x_queries) +
         ", \"multi_recall\": " + Fmt("%.4f", x_found / x_wanted) +
         ", \"multi_drop_rate\": " + Fmt("%.4f", x_dropped / x_queries);
  }
  j += "}";
  if (!f.json) {
    std::printf("models %zu (%zu real), %zu queries, k %zu, %d thread(s), %s bytes/model\n", n, nreal,
                queries, f.k, f.threads, Fmt("%.0f", static_cast<double>(cascade.MemoryBytes()) / n).c_str());
    std::printf("  cascade    %8.2f ms wall %8.2f ms thread CPU per query\n", c_wall / nq, c_cpu / nq);
    std::printf("  exhaustive %8.2f ms wall %8.2f ms thread CPU\n", e_wall / nq, e_cpu / nq);
    if (flat != nullptr) {
      std::printf("  FlatIndex  %8.2f ms wall %8.2f ms thread CPU (%zu queries)\n", fl_wall / flat_queries,
                  fl_cpu / flat_queries, flat_queries);
    }
    std::printf("  recall@%zu %.4f, drop rate %.4f (queries missing >= 1 of the exhaustive top %zu)\n", f.k,
                found / wanted, dropped_queries / nq, f.k);
    std::printf("  kept per stage:");
    for (int s = 0; s < kCascadeRejectStages; ++s) std::printf(" %.4f", kept[s] / nq);
    std::printf("   (rejected:");
    for (int s = 0; s < kCascadeRejectStages; ++s) std::printf(" %.4f", 1 - kept[s] / nq);
    std::printf(")\n  ms per stage (1, 2, 3, exact):");
    for (int s = 0; s <= kCascadeRejectStages; ++s) std::printf(" %.2f", ms[s] / nq);
    std::printf("  thread CPU:");
    for (int s = 0; s <= kCascadeRejectStages; ++s) std::printf(" %.2f", cms[s] / nq);
    std::printf("\n  sketch (2 images): cascade %.2f ms wall %.2f CPU, exhaustive %.2f wall %.2f CPU, "
                "recall %.4f, drop rate %.4f, exact-matched fraction %.4f\n",
                sk_wall / nq, sk_cpu / nq, ske_wall / nq, ske_cpu / nq, s_found / s_wanted, s_dropped / nq,
                sketch_kept / nq);
    if (x_queries > 0) {
      std::printf("  with the family's other descriptors as extra orientations (%.0f queries, ~4 "
                  "descriptors each): cascade %.2f ms thread CPU, recall %.4f, drop rate %.4f\n",
                  x_queries, x_cpu / x_queries, x_found / x_wanted, x_dropped / x_queries);
    }
    std::fflush(stdout);
  }
  return j;
}

// For each query: the rank, under each stage's distance over the whole catalogue, of the
// worst-ranked model of its exhaustive top k (the survivors a stage must keep to lose
// none); distribution over the queries.
void Analyze(const RealSet& real, size_t n, size_t queries, size_t k, int noise,
             const CascadeOptions& options) {
  std::vector<std::vector<uint8_t>> all(n);
  for (size_t i = 0; i < n; ++i) {
    if (i < real.d.size()) {
      all[i] = real.d[i];
    } else {
      all[i].resize(kDescriptorBytes);
      Synthetic(real, i, noise, all[i].data());
    }
  }
  const size_t nreal = std::min(n, real.d.size());
  queries = std::min(queries, nreal);
  std::array<std::vector<size_t>, kCascadeRejectStages> need;
  for (size_t qi = 0; qi < queries; ++qi) {
    const size_t m = qi * nreal / queries;
    std::vector<uint32_t> exact(n);
    std::array<std::vector<uint32_t>, kCascadeRejectStages> st;
    for (auto& v : st) v.resize(n);
    for (size_t i = 0; i < n; ++i) {
      exact[i] = i == m ? UINT32_MAX : lfd::ModelDistance(all[m].data(), all[i].data());
      const auto sd = internal::StageDistances(all[m].data(), all[i].data(), true, options);
      for (int s = 0; s < kCascadeRejectStages; ++s) st[s][i] = i == m ? UINT32_MAX : sd[s];
    }
    std::vector<size_t> order(n);
    for (size_t i = 0; i < n; ++i) order[i] = i;
    std::partial_sort(order.begin(), order.begin() + k, order.end(),
                      [&](size_t a, size_t b) { return exact[a] < exact[b]; });
    for (int s = 0; s < kCascadeRejectStages; ++s) {
      size_t worst = 0;
      for (size_t t = 0; t < k; ++t) {
        const uint32_t v = st[s][order[t]];
        size_t rank = 0;
        for (size_t i = 0; i < n; ++i) rank += st[s][i] < v;
        worst = std::max(worst, rank + 1);
      }
      need[s].push_back(worst);
    }
  }
  std::printf("models %zu, %zu queries, k %zu: survivors needed to keep the whole top k\n", n, queries, k);
  for (int s = 0; s < kCascadeRejectStages; ++s) {
    auto v = need[s];
    std::sort(v.begin(), v.end());
    std::printf("  stage %d: p50 %zu p90 %zu p95 %zu p99 %zu max %zu\n", s + 1, v[v.size() / 2],
                v[v.size() * 9 / 10], v[v.size() * 95 / 100], v[std::min(v.size() - 1, v.size() * 99 / 100)],
                v.back());
  }
}

}  // namespace
}  // namespace lightbone::index

int main(int argc, char** argv) {
  using namespace lightbone::index;
  Flags f;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--models") {
      f.models = ParseList(next());
    } else if (a == "--queries") {
      f.queries = std::stoul(next());
    } else if (a == "--k") {
      f.k = std::stoul(next());
    } else if (a == "--threads") {
      f.threads = std::stoi(next());
    } else if (a == "--noise") {
      f.noise = std::stoi(next());
    } else if (a == "--variants") {
      f.variants = std::stoi(next());
    } else if (a == "--flat_max") {
      f.flat_max = std::stoul(next());
    } else if (a == "--analyze") {
      f.analyze = true;
    } else if (a == "--json") {
      f.json = true;
    } else if (a == "--keep") {
      const auto v = ParseList(next());
      for (size_t s = 0; s < v.size() && s < f.cascade.keep_fraction.size(); ++s) f.cascade.keep_fraction[s] = v[s];
    } else if (a == "--floor") {
      const auto v = ParseList(next());
      for (size_t s = 0; s < v.size() && s < f.cascade.stage_floor_factor.size(); ++s) {
        f.cascade.stage_floor_factor[s] = static_cast<size_t>(v[s]);
      }
    } else if (a == "--blocks") {
      const auto v = ParseList(next());
      for (size_t s = 0; s < v.size() && s < 3; ++s) f.cascade.stage_blocks[s] = static_cast<int>(v[s]);
    } else if (a == "--coefs") {
      const auto v = ParseList(next());
      for (size_t s = 0; s < v.size() && s < 8; ++s) f.cascade.stage1_coefficients[s] = static_cast<uint8_t>(v[s]);
    } else if (a == "--lfs" || a == "--views") {
      const auto v = ParseList(next());
      auto& dst = a == "--lfs" ? f.cascade.stage_light_fields : f.cascade.stage_views;
      for (size_t s = 0; s < v.size() && s < dst.size(); ++s) dst[s] = static_cast<int>(v[s]);
    } else if (a == "--sketch_keep") {
      f.cascade.sketch_keep_fraction = std::atof(next().c_str());
    } else if (a == "--sketch_floor") {
      f.cascade.sketch_floor_factor = std::stoul(next());
    } else {
      std::fprintf(stderr,
                   "usage: %s [--models N,N] [--queries Q] [--k K] [--threads T] [--noise B] "
                   "[--variants V] [--flat_max N] [--keep f1,f2,f3] [--floor a,b,c] "
                   "[--sketch_keep f] [--sketch_floor a] [--json]\n",
                   argv[0]);
      return 2;
    }
  }
  const RealSet real = LoadReal(f.variants);
  // Distances of transformed copies to their original, against synthetic copies to
  // their parent at this noise: how realistic the synthetic part is.
  {
    std::vector<uint32_t> realv, synth;
    std::vector<uint8_t> d(lightbone::lfd::kDescriptorBytes);
    for (size_t i = 0; i < real.d.size() && realv.size() < 200; ++i) {
      if (real.variant[i] != 0) {
        size_t o = i;
        while (o > 0 && real.variant[o] != 0) --o;
        realv.push_back(lightbone::lfd::ModelDistance(real.d[o].data(), real.d[i].data()));
      }
    }
    for (size_t i = 0; i < 200; ++i) {
      const size_t idx = real.d.size() + i * 13;
      std::mt19937_64 rng(SplitMix(idx * 7919 + 17));
      const auto& parent = real.d[rng() % real.d.size()];
      Synthetic(real, idx, f.noise, d.data());
      synth.push_back(lightbone::lfd::ModelDistance(parent.data(), d.data()));
    }
    std::sort(realv.begin(), realv.end());
    std::sort(synth.begin(), synth.end());
    if (!f.json && !realv.empty()) {
      std::printf("real set %zu descriptors; median distance copy->original: transformed re-extraction %u, "
                  "synthetic (noise %d) %u\n",
                  real.d.size(), realv[realv.size() / 2], f.noise, synth[synth.size() / 2]);
    }
  }
  if (f.analyze) {
    for (double n : f.models) Analyze(real, static_cast<size_t>(n), f.queries, f.k, f.noise, f.cascade);
    return 0;
  }
  std::string out = "{\"cpu\": \"" + std::string(CascadeIndex().size() == 0 && internal::UseAvx2() ? "avx2" : "scalar") +
                    "\", \"real\": " + std::to_string(real.d.size()) + ", \"noise\": " + std::to_string(f.noise) +
                    ", \"runs\": [";
  for (size_t i = 0; i < f.models.size(); ++i) {
    out += (i ? ", " : "") + RunSize(f, real, static_cast<size_t>(f.models[i]));
  }
  out += "]}";
  if (f.json) std::printf("%s\n", out.c_str());
  return 0;
}
