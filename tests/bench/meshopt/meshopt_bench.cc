// lightbone-bench-meshopt: Lightbone's quadric simplification on a ~1 M-face mesh (the
// CGAL armadillo, Loop-subdivided twice: 832 k faces), at 10 % and 1 % of the faces:
// input faces per second (wall and thread CPU), sampled two-sided Hausdorff distance
// relative to the diagonal, closed-manifold check; the same for CGAL's edge collapse with
// Garland-Heckbert plane policies (--cgal); progressive mesh encode/decode speed and bytes
// per vertex.
//
// Usage: lightbone-bench-meshopt [--mesh=armadillo.off] [--subdivide=2] [--cgal]
//                                [--samples=200000] [--no_quality] [--no_progressive]
//                                [--order=input|morton|random] [--repeat=1] [--threads=1]
// --order renumbers the input's vertices first (a Morton curve: coherent, as scanners and
// marching cubes write them; random: the worst case for caches); --repeat reports the
// fastest of N simplifications; --threads is SimplifyOptions::threads (cpu figures are
// then the process's, summed over its threads).
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <algorithm>
#include <random>
#include <vector>
#include <string>

#include "absl/strings/str_format.h"
#include "common/mesh/mesh_io.h"
#include "common/meshopt/hausdorff.h"
#include "common/meshopt/progressive.h"
#include "common/meshopt/simplify.h"
#include "common/meshopt/topology.h"
#include "tests/bench/meshopt/cgal_collapse.h"
#include "tests/bench/meshopt/subdivide.h"

namespace {

using namespace lightbone;

double ThreadCpu() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double ProcessCpu() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double Wall() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void Quality(const char* who, double fraction, const mesh::TriangleMesh& in,
             const mesh::TriangleMesh& out, double wall, double cpu, size_t samples) {
  meshopt::DistanceOptions dopt;
  dopt.samples = samples;
  const auto d = meshopt::MeasureDistance(in, out, dopt);
  const meshopt::TopologyReport topo = meshopt::AnalyzeTopology(out);
  std::printf(
      "%-10s %5.1f%%  faces %8zu  wall %7.3f s  cpu %7.3f s  %9.0f in-faces/s (cpu %9.0f)  "
      "hausdorff %.4f%%  mean %.5f%%  %s\n",
      who, fraction * 100, out.faces.size(), wall, cpu, in.faces.size() / wall,
      in.faces.size() / cpu, d.ok() ? d->Relative() * 100 : -1.0,
      d.ok() ? d->RelativeMean() * 100 : -1.0, topo.Summary().c_str());
}

}  // namespace

// The same mesh with its vertices renumbered: along a Morton curve of their positions
// (a spatially coherent order, as scanners and marching cubes produce) or at random (the
// worst case for caches).
mesh::TriangleMesh Reorder(const mesh::TriangleMesh& in, bool morton) {
  const size_t n = in.vertices.size();
  std::vector<uint32_t> order(n);
  for (uint32_t i = 0; i < n; ++i) order[i] = i;
  if (morton) {
    const mesh::Bounds box = mesh::ComputeBounds(in);
    std::vector<uint64_t> key(n);
    for (size_t i = 0; i < n; ++i) {
      uint64_t k = 0;
      uint32_t c[3];
      for (int d = 0; d < 3; ++d) {
        const double ext = std::max(1e-30, double(box.max[d] - box.min[d]));
        c[d] = static_cast<uint32_t>(std::min(1.0, (in.vertices[i][d] - box.min[d]) / ext) * 2097151.0);
      }
      for (int b = 20; b >= 0; --b) {
        for (int d = 0; d < 3; ++d) k = (k << 1) | ((c[d] >> b) & 1);
      }
      key[i] = k;
    }
    std::sort(order.begin(), order.end(), [&](uint32_t a, uint32_t b) { return key[a] < key[b]; });
  } else {
    std::mt19937 rng(1);
    std::shuffle(order.begin(), order.end(), rng);
  }
  std::vector<uint32_t> inverse(n);
  mesh::TriangleMesh out;
  out.vertices.resize(n);
  for (uint32_t i = 0; i < n; ++i) {
    out.vertices[i] = in.vertices[order[i]];
    inverse[order[i]] = i;
  }
  out.faces = in.faces;
  for (mesh::Face& f : out.faces) {
    for (uint32_t& v : f) v = inverse[v];
  }
  std::sort(out.faces.begin(), out.faces.end(), [](const mesh::Face& a, const mesh::Face& b) {
    return std::min({a[0], a[1], a[2]}) < std::min({b[0], b[1], b[2]});
  });
  return out;
}

int main(int argc, char** argv) {
  std::string name = "armadillo.off";
  int subdivide = 2;
  bool cgal = false;
  size_t samples = 200000;
  bool quality = true, progressive = true;
  std::string order = "input";
  int repeat = 1;
  int threads = 1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--mesh=", 0) == 0) name = a.substr(7);
    else if (a.rfind("--subdivide=", 0) == 0) subdivide = std::stoi(a.substr(12));
    else if (a == "--cgal") cgal = true;
    else if (a.rfind("--samples=", 0) == 0) samples = std::stoul(a.substr(10));
    else if (a == "--no_quality") quality = false;
    else if (a == "--no_progressive") progressive = false;
    else if (a.rfind("--order=", 0) == 0) order = a.substr(8);
    else if (a.rfind("--repeat=", 0) == 0) repeat = std::max(1, std::stoi(a.substr(9)));
    else if (a.rfind("--threads=", 0) == 0) threads = std::max(0, std::stoi(a.substr(10)));
    else {
      std::fprintf(stderr, "usage: %s [--mesh=NAME.off] [--subdivide=N] [--cgal] [--samples=N] [--no_quality] [--no_progressive] [--order=input|morton|random] [--repeat=N] [--threads=N]\n", argv[0]);
      return 2;
    }
  }
  const std::string path = name.find('/') == std::string::npos
                               ? std::string(LIGHTBONE_SOURCE_DIR) + "/data/cgal/meshes/" + name
                               : name;
  auto loaded = mesh::LoadMeshFile(path);
  if (!loaded.ok()) {
    std::fprintf(stderr, "%s\n", std::string(loaded.status().message()).c_str());
    return 1;
  }
  mesh::TriangleMesh input = *loaded;
  for (int i = 0; i < subdivide; ++i) input = meshopt::bench::LoopSubdivide(input);
  if (order != "input") {
    if (order != "morton" && order != "random") {
      std::fprintf(stderr, "--order must be input, morton or random\n");
      return 2;
    }
    input = Reorder(input, order == "morton");
  }
  std::printf("input %s subdivided %d times: %zu vertices, %zu faces; %s\n", name.c_str(),
              subdivide, input.vertices.size(), input.faces.size(),
              meshopt::AnalyzeTopology(input).Summary().c_str());

  for (double fraction : {0.1, 0.01}) {
    meshopt::SimplifyOptions opt;
    opt.target_faces = static_cast<size_t>(input.faces.size() * fraction);
    opt.threads = threads;
    // The best of `repeat` runs: on a shared machine the fastest run is the one least
    // disturbed by other work.
    double wall = 0, cpu = 0;
    meshopt::SimplifyReport report;
    absl::StatusOr<mesh::TriangleMesh> out;
    for (int r = 0; r < repeat; ++r) {
      const double w0 = Wall(), c0 = ProcessCpu();
      out = meshopt::Simplify(input, opt, {}, &report);
      const double w = Wall() - w0, c = ProcessCpu() - c0;
      if (r == 0 || c < cpu) cpu = c;
      if (r == 0 || w < wall) wall = w;
    }
    if (!out.ok()) {
      std::fprintf(stderr, "%s\n", std::string(out.status().message()).c_str());
      return 1;
    }
    if (quality) {
      Quality("lightbone", fraction, input, *out, wall, cpu, samples);
    } else {
      std::printf("lightbone  %5.1f%%  faces %8zu  wall %7.3f s  cpu %7.3f s  %9.0f in-faces/s (cpu %9.0f)\n",
                  fraction * 100, out->faces.size(), wall, cpu, input.faces.size() / wall,
                  input.faces.size() / cpu);
    }
    std::printf("           collapses %zu rejected topology %zu flip %zu max error %.5f%%\n",
                report.collapses, report.rejected_topology, report.rejected_flip,
                report.max_error * 100);
  }
  if (cgal) {
    for (double fraction : {0.1, 0.01}) {
      double seconds = 0;
      const double c0 = ThreadCpu();
      const mesh::TriangleMesh out = meshopt::bench::CgalGarlandHeckbert(
          input, static_cast<size_t>(input.faces.size() * fraction), &seconds);
      Quality("cgal-gh", fraction, input, out, seconds, ThreadCpu() - c0, samples);
    }
  }

  // Progressive mesh of the input.
  if (progressive) {
    const double w0 = Wall(), c0 = ThreadCpu();
    meshopt::ProgressiveInfo info;
    auto bytes = meshopt::EncodeProgressive(input, {}, {}, &info);
    const double ewall = Wall() - w0, ecpu = ThreadCpu() - c0;
    if (!bytes.ok()) {
      std::fprintf(stderr, "encode: %s\n", std::string(bytes.status().message()).c_str());
      return 1;
    }
    const double w1 = Wall(), c1 = ThreadCpu();
    auto decoded = meshopt::DecodeProgressive(*bytes);
    const double dwall = Wall() - w1, dcpu = ThreadCpu() - c1;
    if (!decoded.ok()) {
      std::fprintf(stderr, "decode: %s\n", std::string(decoded.status().message()).c_str());
      return 1;
    }
    std::printf(
        "progressive: %zu bytes = %.2f bytes/vertex (raw float+uint32 OFF-like: %.1f); base %zu "
        "vertices %zu faces; %zu vsplits; encode wall %.3f s cpu %.3f s (%.0f vertices/s); "
        "decode wall %.3f s cpu %.3f s (%.0f vertices/s); round trip %s\n",
        bytes->size(), double(bytes->size()) / input.vertices.size(),
        (12.0 * input.vertices.size() + 12.0 * input.faces.size()) / input.vertices.size(),
        info.base_vertices, info.base_faces, info.vsplits, ewall, ecpu,
        input.vertices.size() / ewall, dwall, dcpu, input.vertices.size() / dwall,
        meshopt::SameMeshUpToOrder(input, *decoded) ? "exact" : "DIFFERENT");
  }
  return 0;
}
