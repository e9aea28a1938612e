// File: lfd_bench.cc
//
// Speed of the LightField descriptor (Google Benchmark): model distance per pair (the
// dispatching path, SSE2 only, and the scalar reference), features per silhouette, and
// descriptor extraction per model (process CPU time, so OSMesa's rasterizer threads count).
// Extra modes (instead of the benchmarks):
//   --catalog TSV --root DIR   extract every model of a catalogue (column `model`) once,
//                              print median / max CPU and wall seconds per model
//   --contact-sheet MESH PNG   write the 100 silhouettes of MESH as a 10 x 10 sheet
//                              (row = light field, column = view)
// Environment: LIGHTBONE_DATA (default: the repository's data/) for the fixtures.
#include <benchmark/benchmark.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "common/lfd/cameras.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/features.h"
#include "common/lfd/match.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"

using namespace lightbone;

namespace {

std::string DataDir() {
  const char* d = std::getenv("LIGHTBONE_DATA");
  return d != nullptr && *d != '\0' ? d : std::string(LIGHTBONE_SOURCE_DIR) + "/data";
}

mesh::TriangleMesh LoadOrDie(const std::string& path) {
  auto m = mesh::LoadMeshFile(path);
  if (!m.ok()) {
    std::fprintf(stderr, "%s: %s\n", path.c_str(), std::string(m.status().message()).c_str());
    std::exit(1);
  }
  return *m;
}

render::Renderer* RendererOrDie() {
  auto r = render::ThreadRenderer();
  if (!r.ok()) {
    std::fprintf(stderr, "renderer: %s\n", std::string(r.status().message()).c_str());
    std::exit(1);
  }
  return *r;
}

// Two real descriptors (pig and cow) for the distance benchmarks.
const std::vector<lfd::DescriptorBytes>& RealDescriptors() {
  static const std::vector<lfd::DescriptorBytes> d = [] {
    std::vector<lfd::DescriptorBytes> out;
    for (const char* n : {"pig.off", "cow.off"}) {
      auto x = lfd::ExtractDescriptor(LoadOrDie(DataDir() + "/cgal/meshes/" + n), RendererOrDie());
      if (!x.ok()) std::exit(1);
      out.push_back(*x);
    }
    return out;
  }();
  return d;
}

void BM_ModelDistance(benchmark::State& state) {
  const auto& d = RealDescriptors();
  for (auto _ : state) benchmark::DoNotOptimize(lfd::ModelDistance(d[0].data(), d[1].data()));
  state.SetLabel(lfd::internal::HasAvx2() ? "avx2" : "sse2");
}
BENCHMARK(BM_ModelDistance);

void BM_ModelDistanceSse2(benchmark::State& state) {
  const auto& d = RealDescriptors();
  for (auto _ : state) benchmark::DoNotOptimize(lfd::internal::ModelDistanceSse2(d[0].data(), d[1].data()));
}
BENCHMARK(BM_ModelDistanceSse2);

void BM_ModelDistanceScalar(benchmark::State& state) {
  const auto& d = RealDescriptors();
  for (auto _ : state) benchmark::DoNotOptimize(lfd::internal::ModelDistanceScalar(d[0].data(), d[1].data()));
}
BENCHMARK(BM_ModelDistanceScalar);

// The 100 silhouettes of the pig.
const std::vector<uint8_t>& PigSilhouettes() {
  static const std::vector<uint8_t> images = [] {
    mesh::TriangleMesh m = LoadOrDie(DataDir() + "/cgal/meshes/pig.off");
    if (!mesh::NormalizeToUnitSphere(&m).ok()) std::exit(1);
    std::vector<uint8_t> out;
    if (!RendererOrDie()->RenderSilhouettes(m, lfd::AllViewDirections(), lfd::kImageSize, &out).ok()) std::exit(1);
    return out;
  }();
  return images;
}

constexpr size_t kPixels = size_t{lfd::kImageSize} * lfd::kImageSize;

void BM_ImageRecord(benchmark::State& state) {
  const auto& images = PigSilhouettes();
  uint8_t record[lfd::kImageStride];
  size_t i = 0;
  for (auto _ : state) {
    lfd::ImageRecord(images.data() + kPixels * (i++ % lfd::kImages), lfd::kImageSize, record);
    benchmark::DoNotOptimize(record);
  }
}
BENCHMARK(BM_ImageRecord);

void BM_Zernike(benchmark::State& state) {
  const auto& images = PigSilhouettes();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(lfd::ZernikeMagnitudes(images.data() + kPixels * (i++ % lfd::kImages), lfd::kImageSize));
  }
}
BENCHMARK(BM_Zernike);

void BM_Fourier(benchmark::State& state) {
  const auto& images = PigSilhouettes();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(lfd::FourierCoefficients(images.data() + kPixels * (i++ % lfd::kImages), lfd::kImageSize));
  }
}
BENCHMARK(BM_Fourier);

void ExtractBench(benchmark::State& state, const std::string& path) {
  const mesh::TriangleMesh m = LoadOrDie(path);
  render::Renderer* r = RendererOrDie();
  for (auto _ : state) benchmark::DoNotOptimize(lfd::ExtractDescriptor(m, r));
  state.counters["triangles"] = static_cast<double>(m.FaceCount());
}

void BM_ExtractPig(benchmark::State& state) { ExtractBench(state, DataDir() + "/cgal/meshes/pig.off"); }
BENCHMARK(BM_ExtractPig)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

void BM_ExtractJapaneseMaple(benchmark::State& state) {
  ExtractBench(state, DataDir() + "/furniture/Scopia/scopia/japaneseMaple/japaneseMaple.obj");
}
BENCHMARK(BM_ExtractJapaneseMaple)->MeasureProcessCPUTime()->Unit(benchmark::kMillisecond);

double ProcessCpu() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

int Catalog(const std::string& tsv, const std::string& root) {
  std::ifstream in(tsv);
  std::string line;
  if (!std::getline(in, line)) {
    std::fprintf(stderr, "cannot read %s\n", tsv.c_str());
    return 1;
  }
  std::vector<std::string> header;
  {
    std::stringstream ss(line);
    std::string f;
    while (std::getline(ss, f, '\t')) header.push_back(f);
  }
  const size_t col = std::find(header.begin(), header.end(), "model") - header.begin();
  render::Renderer* r = RendererOrDie();
  struct Item {
    double cpu, wall;
    size_t faces;
    std::string model;
  };
  std::vector<Item> items;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    std::string x;
    while (std::getline(ss, x, '\t')) f.push_back(x);
    if (f.size() <= col) continue;
    auto m = mesh::LoadMeshFile(root + "/" + f[col]);
    if (!m.ok()) continue;
    const double c0 = ProcessCpu();
    const auto w0 = std::chrono::steady_clock::now();
    auto d = lfd::ExtractDescriptor(*m, r);
    const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
    if (!d.ok()) continue;
    items.push_back({ProcessCpu() - c0, wall, m->FaceCount(), f[col]});
  }
  if (items.empty()) return 1;
  std::vector<double> cpu, wall;
  for (const auto& it : items) {
    cpu.push_back(it.cpu);
    wall.push_back(it.wall);
  }
  std::sort(cpu.begin(), cpu.end());
  std::sort(wall.begin(), wall.end());
  const auto worst = std::max_element(items.begin(), items.end(),
                                      [](const Item& a, const Item& b) { return a.cpu < b.cpu; });
  std::printf("%zu models: extraction CPU s median %.3f p90 %.3f max %.3f (%s, %zu triangles); wall s median %.3f max %.3f\n",
              items.size(), cpu[cpu.size() / 2], cpu[cpu.size() * 9 / 10], cpu.back(),
              worst->model.c_str(), worst->faces, wall[wall.size() / 2], wall.back());
  return 0;
}

int ContactSheet(const std::string& mesh_path, const std::string& png) {
  mesh::TriangleMesh m = LoadOrDie(mesh_path);
  if (!mesh::NormalizeToUnitSphere(&m).ok()) return 1;
  std::vector<uint8_t> images;
  const int s = lfd::kImageSize;
  if (!RendererOrDie()->RenderSilhouettes(m, lfd::AllViewDirections(), s, &images).ok()) return 1;
  const int cell = s / 2 + 4;
  cv::Mat sheet(cell * lfd::kLightFields, cell * lfd::kViews, CV_8U, cv::Scalar(96));
  for (int i = 0; i < lfd::kImages; ++i) {
    cv::Mat img(s, s, CV_8U, images.data() + kPixels * i);
    cv::Mat half;
    cv::resize(img, half, cv::Size(s / 2, s / 2), 0, 0, cv::INTER_AREA);
    half.copyTo(sheet(cv::Rect((i % lfd::kViews) * cell + 2, (i / lfd::kViews) * cell + 2, s / 2, s / 2)));
  }
  return cv::imwrite(png, sheet) ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--catalog") == 0 && i + 1 < argc) {
      std::string root = ".";
      for (int j = 1; j + 1 < argc; ++j)
        if (std::strcmp(argv[j], "--root") == 0) root = argv[j + 1];
      return Catalog(argv[i + 1], root);
    }
    if (std::strcmp(argv[i], "--contact-sheet") == 0 && i + 2 < argc) {
      return ContactSheet(argv[i + 1], argv[i + 2]);
    }
  }
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
