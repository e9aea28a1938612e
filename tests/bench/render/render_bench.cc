// Silhouette rendering cost: 100 views of 256x256 per model (what one LightField
// descriptor needs), for real meshes of different sizes. Reports wall time per call and
// process CPU time (which includes llvmpipe's rasterizer threads), per 100 views.
//
//   lightbone-bench-render [--benchmark_filter=...]
//   LP_NUM_THREADS=0|1|2 lightbone-bench-render   (llvmpipe threads; see renderer.cc)
#include <time.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "benchmark/benchmark.h"
#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"
#include "common/render/silhouette_raster.h"
#include "tests/util/test_data.h"

namespace lightbone::render {
namespace {

std::vector<mesh::Vec3> HundredDirections() {
  std::vector<mesh::Vec3> dirs;
  for (int i = 0; i < 100; ++i) {  // golden-angle spiral on the sphere
    const double z = 1 - 2 * (i + 0.5) / 100;
    const double r = std::sqrt(1 - z * z);
    const double t = i * 2.399963229728653;
    dirs.push_back({float(r * std::cos(t)), float(r * std::sin(t)), float(z)});
  }
  return dirs;
}

void Silhouettes100(benchmark::State& state, const std::string& path, bool osmesa) {
  absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
  if (!m.ok()) {
    state.SkipWithError(std::string(m.status().message()).c_str());
    return;
  }
  if (!mesh::NormalizeToUnitSphere(&*m).ok()) {
    state.SkipWithError("cannot normalize");
    return;
  }
  absl::StatusOr<Renderer*> r = ThreadRenderer();
  if (!r.ok()) {
    state.SkipWithError("no renderer");
    return;
  }
  const std::vector<mesh::Vec3> dirs = HundredDirections();
  std::vector<uint8_t> out;
  auto render = [&] {
    return osmesa ? (*r)->RenderSilhouettesOsMesa(*m, dirs, 256, &out)
                  : (*r)->RenderSilhouettes(*m, dirs, 256, &out);
  };
  render().IgnoreError();  // warm-up (llvmpipe compiles its shaders on first use)
  for (auto _ : state) {
    absl::Status s = render();
    if (!s.ok()) state.SkipWithError(std::string(s.message()).c_str());
    benchmark::DoNotOptimize(out.data());
  }
  state.counters["triangles"] = double(m->FaceCount());
  state.counters["closed"] = IsClosedOriented(*m) ? 1 : 0;
}

void BM_Silhouettes100(benchmark::State& state, const std::string& path) {
  Silhouettes100(state, path, false);
}
void BM_Silhouettes100OsMesa(benchmark::State& state, const std::string& path) {
  Silhouettes100(state, path, true);
}

void BM_Thumbnail256(benchmark::State& state, const std::string& path) {
  absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
  if (!m.ok()) {
    state.SkipWithError(std::string(m.status().message()).c_str());
    return;
  }
  absl::StatusOr<Renderer*> r = ThreadRenderer();
  if (!r.ok()) {
    state.SkipWithError("no renderer");
    return;
  }
  for (auto _ : state) {
    absl::StatusOr<std::string> png = (*r)->RenderThumbnailPng(*m, 256);
    benchmark::DoNotOptimize(png);
  }
  state.counters["triangles"] = double(m->FaceCount());
}

double ProcessCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

// The whole labelled furniture catalogue (furniture-dev.tsv, ~400 models): process CPU
// per model for 100 silhouettes of 256^2 (loading excluded, measured separately), and the
// load + normalize time; reported as median, p90 and max over the models.
void BM_FurnitureCatalogue(benchmark::State& state) {
  std::ifstream tsv(testing::FurnitureLabels());
  if (!tsv) {
    state.SkipWithError("missing furniture-dev.tsv");
    return;
  }
  std::vector<std::string> paths;
  std::string line;
  std::getline(tsv, line);  // header
  while (std::getline(tsv, line)) {
    const size_t tab = line.rfind('\t');
    if (tab != std::string::npos) paths.push_back(testing::FurnitureRoot() + "/" + line.substr(tab + 1));
  }
  absl::StatusOr<Renderer*> r = ThreadRenderer();
  if (!r.ok()) {
    state.SkipWithError("no renderer");
    return;
  }
  const std::vector<mesh::Vec3> dirs = HundredDirections();
  std::vector<double> render_ms, load_ms, triangles;
  for (auto _ : state) {
    render_ms.clear();
    load_ms.clear();
    triangles.clear();
    for (const std::string& path : paths) {
      const double t0 = ProcessCpuMs();
      absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
      if (!m.ok() || !mesh::NormalizeToUnitSphere(&*m).ok()) continue;
      const double t1 = ProcessCpuMs();
      std::vector<uint8_t> out;
      if (!(*r)->RenderSilhouettes(*m, dirs, 256, &out).ok()) continue;
      const double t2 = ProcessCpuMs();
      load_ms.push_back(t1 - t0);
      render_ms.push_back(t2 - t1);
      triangles.push_back(double(m->FaceCount()));
    }
  }
  auto quantile = [](std::vector<double> v, double q) {
    if (v.empty()) return 0.0;
    std::sort(v.begin(), v.end());
    return v[std::min(v.size() - 1, size_t(q * (v.size() - 1) + 0.5))];
  };
  state.counters["models"] = double(render_ms.size());
  state.counters["render_median_ms"] = quantile(render_ms, 0.5);
  state.counters["render_p90_ms"] = quantile(render_ms, 0.9);
  state.counters["render_max_ms"] = quantile(render_ms, 1.0);
  state.counters["load_median_ms"] = quantile(load_ms, 0.5);
  state.counters["load_p90_ms"] = quantile(load_ms, 0.9);
  state.counters["tris_median"] = quantile(triangles, 0.5);
  state.counters["tris_max"] = quantile(triangles, 1.0);
}
BENCHMARK(BM_FurnitureCatalogue)->Iterations(1)->Unit(benchmark::kMillisecond);

const std::string kBed = testing::FurnitureRoot() + "/Scopia/scopia/bed1/bed1.obj";
const std::string kMaple =
    testing::FurnitureRoot() + "/Scopia/scopia/copperBeech/copperBeech.obj";

BENCHMARK_CAPTURE(BM_Silhouettes100, pig_1k, testing::CgalMesh("pig.off"))
    ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK_CAPTURE(BM_Silhouettes100, bed1_obj, kBed)
    ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK_CAPTURE(BM_Silhouettes100, elephant, testing::CgalMesh("elephant.off"))
    ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK_CAPTURE(BM_Silhouettes100, armadillo, testing::CgalMesh("armadillo.off"))
    ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK_CAPTURE(BM_Silhouettes100, copper_beech_166k, kMaple)
    ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
// What the descriptor does before rendering: parse the file and normalize it.
void BM_LoadAndNormalize(benchmark::State& state, const std::string& path) {
  for (auto _ : state) {
    absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
    if (!m.ok()) {
      state.SkipWithError(std::string(m.status().message()).c_str());
      return;
    }
    mesh::NormalizeToUnitSphere(&*m).IgnoreError();
    state.counters["triangles"] = double(m->FaceCount());
  }
}
BENCHMARK_CAPTURE(BM_LoadAndNormalize, bed1_obj, kBed)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadAndNormalize, armadillo_off, testing::CgalMesh("armadillo.off"))
    ->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_LoadAndNormalize, copper_beech_obj, kMaple)->Unit(benchmark::kMillisecond);

void BM_IsClosedOriented(benchmark::State& state, const std::string& path) {
  absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
  if (!m.ok()) {
    state.SkipWithError(std::string(m.status().message()).c_str());
    return;
  }
  for (auto _ : state) benchmark::DoNotOptimize(IsClosedOriented(*m));
}
BENCHMARK_CAPTURE(BM_IsClosedOriented, armadillo, testing::CgalMesh("armadillo.off"))
    ->Unit(benchmark::kMillisecond);

BENCHMARK_CAPTURE(BM_Silhouettes100OsMesa, bed1_obj, kBed)
    ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK_CAPTURE(BM_Silhouettes100OsMesa, armadillo, testing::CgalMesh("armadillo.off"))
    ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();
BENCHMARK_CAPTURE(BM_Thumbnail256, elephant, testing::CgalMesh("elephant.off"))
    ->Unit(benchmark::kMillisecond)->MeasureProcessCPUTime()->UseRealTime();

}  // namespace
}  // namespace lightbone::render

BENCHMARK_MAIN();
