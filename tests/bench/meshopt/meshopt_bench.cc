// lightbone-bench-meshopt: Lightbone's quadric simplification on a ~1 M-face mesh (the
// CGAL armadillo, Loop-subdivided twice: 832 k faces), at 10 % and 1 % of the faces:
// input faces per second (wall and thread CPU), sampled two-sided Hausdorff distance
// relative to the diagonal, closed-manifold check; the same for CGAL's edge collapse with
// Garland-Heckbert plane policies (--cgal); progressive mesh encode/decode speed and bytes
// per vertex.
//
// Usage: lightbone-bench-meshopt [--mesh=armadillo.off] [--subdivide=2] [--cgal]
//                                [--samples=200000] [--no_quality] [--no_progressive]
#include <time.h>

#include <chrono>
#include <cstdio>
#include <cstring>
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

int main(int argc, char** argv) {
  std::string name = "armadillo.off";
  int subdivide = 2;
  bool cgal = false;
  size_t samples = 200000;
  bool quality = true, progressive = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a.rfind("--mesh=", 0) == 0) name = a.substr(7);
    else if (a.rfind("--subdivide=", 0) == 0) subdivide = std::stoi(a.substr(12));
    else if (a == "--cgal") cgal = true;
    else if (a.rfind("--samples=", 0) == 0) samples = std::stoul(a.substr(10));
    else if (a == "--no_quality") quality = false;
    else if (a == "--no_progressive") progressive = false;
    else {
      std::fprintf(stderr, "usage: %s [--mesh=NAME.off] [--subdivide=N] [--cgal] [--samples=N] [--no_quality] [--no_progressive]\n", argv[0]);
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
  std::printf("input %s subdivided %d times: %zu vertices, %zu faces; %s\n", name.c_str(),
              subdivide, input.vertices.size(), input.faces.size(),
              meshopt::AnalyzeTopology(input).Summary().c_str());

  for (double fraction : {0.1, 0.01}) {
    meshopt::SimplifyOptions opt;
    opt.target_faces = static_cast<size_t>(input.faces.size() * fraction);
    const double w0 = Wall(), c0 = ThreadCpu();
    meshopt::SimplifyReport report;
    auto out = meshopt::Simplify(input, opt, {}, &report);
    const double wall = Wall() - w0, cpu = ThreadCpu() - c0;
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
