// File: winding_bench.cc
//
// lightbone-bench-winding: the quality step's inside test on open meshes, hierarchical
// winding number (common/skeleton/winding_number.h) against the brute force, and the
// quality step's CPU both ways.
//
//   lightbone-bench-winding [--meshes pig,elephant-with-holes,/path/to.off,...]
//                           [--methods rbf,dcg,cgal_mcf] [--subdivide K] [--holes N]
//                           [--no-compare] [--no-brute] [--beta B] [--write DIR]
// Per mesh and method: the skeleton is extracted from the mesh as loaded; then the mesh
// is Loop-subdivided K times (shape kept; the skeleton stays valid) and N random faces
// no two of which share a vertex are deleted (seeded; N holes), and on the result:
//   - every skeleton sample (quality.h SampleSkeleton, 0.002 x diagonal) is evaluated
//     both ways (unless --no-compare): the largest |w_fast - w_exact|, how many samples
//     the fast |w| alone would classify differently from the brute force (raw flips),
//     how many lie within WindingNumber::kExactBand of 1/2, and how many Inside()
//     classifies differently (0 expected: the band is re-evaluated exactly);
//   - EvaluateSkeleton's CPU (thread), hierarchical and (unless --no-brute) brute force.
// --write DIR saves each derived mesh as DIR/NAME_sK_hN.off (for other benchmarks) and
// --methods none skips the skeletons.
#include <time.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "absl/strings/str_split.h"
#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/skeleton/quality.h"
#include "common/skeleton/rbf_skeleton.h"
#include "common/skeleton/winding_number.h"
#include "tests/bench/meshopt/subdivide.h"
#include "tests/bench/skeleton/bench_methods.h"
#include "tests/util/test_data.h"

namespace lightbone::skeleton::bench {
namespace {

// CPU of this thread: the quality step is single-threaded, and a method's worker threads
// may still spin after it returned (OpenMP), which process CPU would count.
double Cpu() {
  timespec t;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return t.tv_sec + 1e-9 * t.tv_nsec;
}

// Drops up to `count` random faces (seeded), no two sharing a vertex (so each leaves a
// triangular boundary loop of its own), and the vertices no face uses any more.
mesh::TriangleMesh DeleteFaces(const mesh::TriangleMesh& in, int count, uint64_t seed) {
  std::vector<uint32_t> order(in.faces.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = static_cast<uint32_t>(i);
  std::mt19937_64 rng(seed);
  std::shuffle(order.begin(), order.end(), rng);
  std::vector<char> drop(in.faces.size(), 0), touched(in.vertices.size(), 0);
  int dropped = 0;
  for (size_t i = 0; i < order.size() && dropped < count; ++i) {
    const mesh::Face& f = in.faces[order[i]];
    if (touched[f[0]] || touched[f[1]] || touched[f[2]]) continue;
    touched[f[0]] = touched[f[1]] = touched[f[2]] = 1;
    drop[order[i]] = 1;
    ++dropped;
  }
  mesh::TriangleMesh out;
  std::vector<int64_t> id(in.vertices.size(), -1);
  for (size_t f = 0; f < in.faces.size(); ++f) {
    if (drop[f]) continue;
    mesh::Face g;
    for (int k = 0; k < 3; ++k) {
      const uint32_t v = in.faces[f][k];
      if (id[v] < 0) {
        id[v] = static_cast<int64_t>(out.vertices.size());
        out.vertices.push_back(in.vertices[v]);
      }
      g[k] = static_cast<uint32_t>(id[v]);
    }
    out.faces.push_back(g);
  }
  return out;
}

int Main(int argc, char** argv) {
  std::vector<std::string> meshes = {"pig", "elephant-with-holes"};
  std::vector<std::string> methods = {"rbf", "dcg", "cgal_mcf"};
  int subdivide = 0, holes = 0;
  bool compare = true, brute = true;
  double beta = 2.0;
  std::string write_dir;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "missing value for %s\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--meshes") meshes = absl::StrSplit(next(), ',', absl::SkipEmpty());
    else if (a == "--methods") methods = absl::StrSplit(next(), ',', absl::SkipEmpty());
    else if (a == "--subdivide") subdivide = std::atoi(next().c_str());
    else if (a == "--holes") holes = std::atoi(next().c_str());
    else if (a == "--beta") beta = std::atof(next().c_str());
    else if (a == "--no-compare") compare = false;
    else if (a == "--write") write_dir = next();
    else if (a == "--no-brute") brute = false;
    else {
      std::fprintf(stderr,
                   "usage: lightbone-bench-winding [--meshes a,b] [--methods rbf,dcg,cgal_mcf] "
                   "[--subdivide K] [--holes N] [--no-compare] [--no-brute] [--beta B]\n");
      return 2;
    }
  }
  std::vector<Method> all = {{"rbf", [](const mesh::TriangleMesh& m, MethodRun* r) {
                                absl::StatusOr<Skeleton> s = ExtractRbfSkeleton(m, {});
                                if (!s.ok()) return s.status();
                                r->skeleton = *std::move(s);
                                return absl::OkStatus();
                              }}};
  for (const Method& m : Methods()) all.push_back(m);
  std::printf("| mesh | faces | loops | method | samples | max abs(w_fast - w_exact) beta 2 / 8 | within band (refined / exact) "
              "| raw flips | Inside() flips | exact in quality | quality CPU s fast | brute | tree build s "
              "| w CPU us/sample fast / exact |\n"
              "| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |\n");
  for (std::string name : meshes) {
    std::string path = testing::CgalMesh(name + ".off");
    if (name.find('/') != std::string::npos) {
      path = name;
      name = std::filesystem::path(path).stem().string();
    }
    absl::StatusOr<mesh::TriangleMesh> base = mesh::LoadMeshFile(path);
    if (!base.ok()) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), std::string(base.status().message()).c_str());
      continue;
    }
    mesh::TriangleMesh m = *base;
    for (int k = 0; k < subdivide; ++k) m = meshopt::bench::LoopSubdivide(m);
    if (holes > 0) m = DeleteFaces(m, holes, 12345);
    if (!write_dir.empty()) {
      const std::string out = write_dir + "/" + name + "_s" + std::to_string(subdivide) + "_h" +
                              std::to_string(holes) + ".off";
      if (absl::Status s = mesh::SaveOff(m, out); !s.ok()) {
        std::fprintf(stderr, "%s: %s\n", out.c_str(), std::string(s.message()).c_str());
      }
    }
    int loops = 0, comps = 0;
    if (absl::StatusOr<int> g = MeshGenus(m, &comps, &loops); !g.ok()) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), std::string(g.status().message()).c_str());
      continue;
    }
    const double t_build0 = Cpu();
    const WindingNumber winding(m, beta);
    const double t_build = Cpu() - t_build0;
    for (const std::string& method : methods) {
      const Method* fn = nullptr;
      for (const Method& c : all)
        if (c.name == method) fn = &c;
      if (method == "none") continue;
      if (fn == nullptr) {
        std::fprintf(stderr, "unknown method %s\n", method.c_str());
        continue;
      }
      MethodRun run;
      if (absl::Status s = fn->run(*base, &run); !s.ok()) {
        std::printf("| %s | %zu | %d | %s | error: %s |\n", name.c_str(), m.faces.size(), loops,
                    method.c_str(), std::string(s.message()).c_str());
        std::fflush(stdout);
        continue;
      }
      const mesh::Bounds b = mesh::ComputeBounds(m);
      const double diagonal = std::sqrt(std::pow(b.max[0] - b.min[0], 2) +
                                        std::pow(b.max[1] - b.min[1], 2) +
                                        std::pow(b.max[2] - b.min[2], 2));
      const std::vector<Eigen::Vector3d> ks = SampleSkeleton(run.skeleton, 0.002 * diagonal);
      double max_err = 0, max_err_fine = 0;
      int band = 0, raw_flips = 0, flips = 0, refined = 0, exact_n = 0;
      double eval_fast_s = 0, eval_exact_s = 0;
      if (compare) {
        for (const Eigen::Vector3d& k : ks) {
          double t = Cpu();
          const double fast = winding.Evaluate(k);
          eval_fast_s += Cpu() - t;
          t = Cpu();
          const double exact = winding.Exact(k);
          eval_exact_s += Cpu() - t;
          max_err = std::max(max_err, std::abs(fast - exact));
          max_err_fine = std::max(max_err_fine, std::abs(winding.Evaluate(k, WindingNumber::kFineBeta) - exact));
          const bool in_exact = std::abs(exact) >= 0.5;
          if (std::abs(std::abs(fast) - 0.5) < WindingNumber::kExactBand) ++band;
          if ((std::abs(fast) >= 0.5) != in_exact) ++raw_flips;
          bool was_exact = false, was_refined = false;
          if (winding.Inside(k, &was_exact, &was_refined) != in_exact) ++flips;
          refined += was_refined;
          exact_n += was_exact;
        }
      }
      QualityOptions qo;
      double t0 = Cpu();
      absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(m, run.skeleton, qo);
      const double fast_s = Cpu() - t0;
      double brute_s = -1;
      absl::StatusOr<SkeletonQuality> qb = q;
      if (brute) {
        qo.exact_winding = true;
        t0 = Cpu();
        qb = EvaluateSkeleton(m, run.skeleton, qo);
        brute_s = Cpu() - t0;
      }
      if (!q.ok() || !qb.ok()) {
        std::printf("| %s | quality error: %s |\n", name.c_str(),
                    std::string((q.ok() ? qb : q).status().message()).c_str());
        continue;
      }
      if (brute && q->inside_fraction != qb->inside_fraction) {
        std::printf("  MISMATCH inside fraction: fast %.6f brute %.6f\n", q->inside_fraction,
                    qb->inside_fraction);
      }
      std::printf("| %s | %zu | %d | %s | %zu | %s | %s | %d | %d | %d | %.3f | %s | %.3f | %.1f / %.1f |\n",
                  name.c_str(), m.faces.size(), loops, method.c_str(), ks.size(),
                  compare ? (std::to_string(max_err) + " / " + std::to_string(max_err_fine)).c_str() : "-",
                  (std::to_string(band) + " (" + std::to_string(refined) + " / " + std::to_string(exact_n) + ")").c_str(),
                  raw_flips, flips,
                  q->exact_winding_samples, fast_s,
                  brute ? std::to_string(brute_s).c_str() : "-", t_build,
                  ks.empty() ? 0.0 : 1e6 * eval_fast_s / ks.size(),
                  ks.empty() ? 0.0 : 1e6 * eval_exact_s / ks.size());
      std::fflush(stdout);
    }
  }
  return 0;
}

}  // namespace
}  // namespace lightbone::skeleton::bench

int main(int argc, char** argv) { return lightbone::skeleton::bench::Main(argc, argv); }
