// Silhouette rendering cost: 100 views of 256x256 per model (what one LightField
// descriptor needs), for real meshes of different sizes. Reports wall time per call and
// process CPU time (which includes llvmpipe's rasterizer threads), per 100 views.
//
//   lightbone-bench-render [--benchmark_filter=...]
//   LP_NUM_THREADS=0|1|2 lightbone-bench-render   (llvmpipe threads; see renderer.cc)
#include <cmath>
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
