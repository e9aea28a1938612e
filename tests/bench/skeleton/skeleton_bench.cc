// File: skeleton_bench.cc
//
// lightbone-bench-skeleton: the RBF skeleton (Lightbone's ridge stop, and the paper's
// local maxima) per stage per CGAL mesh, beside CGAL's mean curvature flow skeleton
// (default parameters) and any method registered through bench_methods.h (DCG), all
// scored with the same measures (common/skeleton/quality.h: inside fraction, cycles vs
// genus, end points, Appendix B median / p95 / RMS at 20,000 surface samples).
//
//   lightbone-bench-skeleton [--json] [--meshes pig,hand,/path/to.off,...] [--methods rbf,cgal_mcf,...]
//                            [--out DIR] [--samples 20000] [--threads 1]
//                            [--set key=value ...]   (RbfSkeletonOptions overrides)
//                            [--invariance [--quarter_turn]]
// --invariance also extracts each skeleton from a copy of the mesh under a random proper
// similarity (uniform rotation, scale 0.5-2, translation up to one diagonal per axis;
// seed fixed per mesh), maps it back by the inverse similarity and reports its distance
// to the original's (quality.h SkeletonDistance: symmetric mean and Hausdorff, relative
// to the diagonal). --quarter_turn uses a quarter turn about z instead of a random
// rotation (the bounding box turns into itself: separates what the box-relative
// parameters contribute from the rest).
//   LIGHTBONE_SKELETON_DEBUG_OUTSIDE=1 prints every skeleton sample found outside the mesh.
// The paper's Table 1 (Pentium 4, 1.5 GHz, MATLAB): ~2,000 constraints, 39-75 s RBF fit,
// 21-80 s shrinking (descent), 110-345 s snakes; DCG (Wu et al.) 1-15 min per model.
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "absl/strings/str_split.h"
#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/skeleton/export.h"
#include "common/skeleton/mesh_query.h"
#include "common/skeleton/quality.h"
#include "common/skeleton/rbf_skeleton.h"
#include "tests/bench/skeleton/bench_methods.h"
#include "tests/util/test_data.h"

namespace lightbone::skeleton::bench {
namespace {

// --set key=value overrides of RbfSkeletonOptions (for tuning runs).
std::vector<std::pair<std::string, double>>& Overrides() {
  static std::vector<std::pair<std::string, double>> o;
  return o;
}

void ApplyOverrides(RbfSkeletonOptions* o) {
  for (const auto& [k, v] : Overrides()) {
    if (k == "cluster_ratio") o->cluster_ratio = v;
    else if (k == "min_cluster_radius") o->min_cluster_radius = v;
    else if (k == "limb_extrusion") o->limb_extrusion = v;
    else if (k == "prong_limb_extrusion") o->prong_limb_extrusion = v;
    else if (k == "prong_smoothness_ratio") o->prong_smoothness_ratio = v;
    else if (k == "prong_geodesic_sources") o->prong_geodesic_sources = static_cast<int>(v);
    else if (k == "prune_inside_hull") o->prune_inside_hull = v != 0;
    else if (k == "ridge_angle_deg") o->ridge_angle_deg = v;
    else if (k == "max_travel_ratio") o->max_travel_ratio = v;
    else if (k == "max_seeds") o->max_seeds = static_cast<size_t>(v);
    else if (k == "contraction_steps") o->contraction_steps = static_cast<int>(v);
    else if (k == "lazy_contracted_distances") o->lazy_contracted_distances = v != 0;
    else if (k == "node_spacing") o->node_spacing = v;
    else if (k == "w1") o->w1 = v;
    else if (k == "w2") o->w2 = v;
    else if (k == "centring_iterations") o->centring_iterations = static_cast<int>(v);
    else if (k == "snake_iterations") o->snake_iterations = static_cast<int>(v);
    else if (k == "field_perturbation") o->field_perturbation = v;
    else if (k == "principal_frame") o->principal_frame = v != 0;
    else if (k == "ascent_step") o->ascent_step = v;
    else if (k == "paper_cluster_radius") o->paper_cluster_radius = v;
    else if (k == "centres_per_sqrt_vertex") o->centres_per_sqrt_vertex = v;
    else if (k == "seeds_per_centre") o->seeds_per_centre = v;
    else if (k == "rbf_max_vertices") o->rbf.max_vertices = static_cast<size_t>(v);
    else if (k == "rbf_control_radius") o->rbf.control_radius = v;
    else if (k == "rbf_lambda") o->rbf.lambda = v;
    else if (k == "rbf_pu") o->rbf.solver = v != 0 ? implicit::RbfSolver::kPartitionOfUnity : implicit::RbfSolver::kDense;
    else if (k == "rbf_mixed_precision") o->rbf.mixed_precision = v != 0;
    else if (k == "pu_coarse_vertices") o->rbf.pu_coarse_vertices = static_cast<size_t>(v);
    else if (k == "pu_max_points") o->rbf.pu_max_points = static_cast<int>(v);
    else if (k == "pu_min_points") o->rbf.pu_min_points = static_cast<int>(v);
    else if (k == "pu_fallback_vertices") o->pu_fallback_vertices = static_cast<size_t>(v);
    else std::cerr << "unknown --set key " << k << "\n";
  }
}

absl::Status RunRbf(const mesh::TriangleMesh& m, MethodRun* run, RbfAscentStop stop, int threads) {
  RbfSkeletonOptions o;
  ApplyOverrides(&o);
  o.stop = stop;
  o.threads = threads;
  o.rbf.threads = threads;
  RbfSkeletonStats st;
  absl::StatusOr<Skeleton> s = ExtractRbfSkeleton(m, o, {}, &st);
  if (!s.ok()) return s.status();
  run->skeleton = *std::move(s);
  run->stages = {{"fit", st.fit_seconds, st.fit_cpu},
                 {"ascent", st.ascent_seconds, st.ascent_cpu},
                 {"graph", st.graph_seconds, st.graph_cpu},
                 {"snakes", st.snake_seconds, st.snake_cpu},
                 {"total", st.total_seconds, st.total_cpu}};
  run->counters = {{"constraints", double(st.rbf.constraints)},
                   {"pu_fallback", st.pu_fallback ? 1.0 : 0.0},
                   {"refinement_steps", st.rbf.mixed_precision_solve ? double(st.rbf.refinement_steps) : -1.0},
                   {"seeds", double(st.seeds)},
                   {"rejected_seeds", double(st.rejected_seeds)},
                   {"evaluations", double(st.ascent_evaluations)},
                   {"clusters", double(st.clusters)},
                   {"contracted_distances", double(st.contracted_distances)},
                   {"links", double(st.links)},
                   {"triangles", double(st.triangles)},
                   {"collapsed", double(st.collapsed)},
                   {"cycles_cut", double(st.cycles_cut)},
                   {"pruned_spurs", double(st.pruned_spurs)},
                   {"merged_prongs", double(st.merged_prongs)},
                   {"hull_spurs", double(st.hull_spurs)},
                   {"prong_spurs", double(st.prong_spurs)},
                   {"prongs", double(st.prongs)},
                   {"open_edges", double(st.open_edges)},
                   {"pushed_inside", double(st.pushed_inside)}};
  return absl::OkStatus();
}

// p = (R^T (p' - t)) / scale: a skeleton of the transformed mesh in the original's frame.
Skeleton MapBack(const Skeleton& in, const mesh::SimilarityParams& sp) {
  Eigen::Matrix3d r;
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j) r(i, j) = sp.rotation[3 * i + j];
  const Eigen::Vector3d t(sp.translation[0], sp.translation[1], sp.translation[2]);
  const double inv = 1.0 / sp.scale;
  auto back = [&](const Eigen::Vector3d& p) -> Eigen::Vector3d { return inv * (r.transpose() * (p - t)); };
  Skeleton out = in;
  for (SkeletonNode& n : out.nodes) {
    n.position = back(n.position);
    n.radius *= std::abs(inv);
  }
  for (SkeletonEdge& e : out.edges)
    for (Eigen::Vector3d& p : e.polyline) p = back(p);
  return out;
}

double Wall() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int Main(int argc, char** argv) {
  bool json = false;
  bool invariance = false, quarter_turn = false;
  std::string out_dir;
  int samples = 20000;
  int threads = 1;
  std::vector<std::string> meshes = {"pig", "bull", "cow", "hand", "dino",
                                     "eight", "elephant", "armadillo", "camel"};
  std::vector<std::string> methods;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::cerr << "missing value for " << a << "\n";
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--json") json = true;
    else if (a == "--invariance") invariance = true;
    else if (a == "--quarter_turn") quarter_turn = true;
    else if (a == "--out") out_dir = next();
    else if (a == "--samples") samples = std::atoi(next().c_str());
    else if (a == "--threads") threads = std::atoi(next().c_str());
    else if (a == "--set") {
      const std::string kv = next();
      const size_t eq = kv.find('=');
      if (eq == std::string::npos) {
        std::cerr << "--set needs key=value\n";
        return 2;
      }
      Overrides().push_back({kv.substr(0, eq), std::atof(kv.c_str() + eq + 1)});
    }
    else if (a == "--meshes") meshes = absl::StrSplit(next(), ',', absl::SkipEmpty());
    else if (a == "--methods") methods = absl::StrSplit(next(), ',', absl::SkipEmpty());
    else {
      std::cerr << "usage: lightbone-bench-skeleton [--json] [--meshes a,b] [--methods "
                   "rbf,rbf_paper,cgal_mcf,...] [--out DIR] [--samples N] [--threads N] [--set k=v] "
                   "[--invariance [--quarter_turn]]\n";
      return 2;
    }
  }
  std::vector<Method> all = {
      {"rbf", [threads](const mesh::TriangleMesh& m, MethodRun* r) {
         return RunRbf(m, r, RbfAscentStop::kRidge, threads); }},
      {"rbf_paper", [threads](const mesh::TriangleMesh& m, MethodRun* r) {
         return RunRbf(m, r, RbfAscentStop::kLocalMaximum, threads); }}};
  for (const Method& m : Methods()) all.push_back(m);
  if (methods.empty())
    for (const Method& m : all) methods.push_back(m.name);

  nlohmann::json rows = nlohmann::json::array();
  if (!json) {
    std::printf("%-10s %-10s %6s %8s %8s %7s %6s %5s %5s %8s %8s %8s  stages (wall s / cpu s)\n",
                "mesh", "method", "verts", "wall_s", "cpu_s", "inside", "cyc/g", "ends",
                "nodes", "B_med", "B_p95", "B_rms");
  }
  for (std::string name : meshes) {
    // A name with a '/' is a mesh file (e.g. a synthetic test shape), else a CGAL sample.
    std::string path = testing::CgalMesh(name + ".off");
    if (name.find('/') != std::string::npos) {
      path = name;
      name = std::filesystem::path(path).stem().string();
    }
    absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFile(path);
    if (!m.ok()) {
      std::cerr << name << ": " << m.status() << "\n";
      continue;
    }
    for (const std::string& method : methods) {
      const Method* fn = nullptr;
      for (const Method& c : all)
        if (c.name == method) fn = &c;
      if (fn == nullptr) {
        std::cerr << "unknown method " << method << "\n";
        continue;
      }
      MethodRun run;
      timespec t0, t1;
      clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t0);
      const double w0 = Wall();
      absl::Status s = fn->run(*m, &run);
      const double wall = Wall() - w0;
      clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t1);
      const double cpu = (t1.tv_sec - t0.tv_sec) + 1e-9 * (t1.tv_nsec - t0.tv_nsec);
      nlohmann::json row = {{"mesh", name}, {"method", method}, {"vertices", m->vertices.size()},
                            {"faces", m->faces.size()}};
      if (!s.ok()) {
        row["error"] = std::string(s.message());
        rows.push_back(row);
        if (!json) std::printf("%-10s %-10s error: %s\n", name.c_str(), method.c_str(), std::string(s.message()).c_str());
        continue;
      }
      QualityOptions qo;
      qo.surface_samples = samples;
      absl::StatusOr<SkeletonQuality> q = EvaluateSkeleton(*m, run.skeleton, qo);
      row["wall_s"] = wall;
      row["cpu_s"] = cpu;
      nlohmann::json stages = nlohmann::json::object();
      std::string stage_text;
      for (const auto& st : run.stages) {
        stages[st.name] = {{"wall_s", st.wall}, {"cpu_s", st.cpu}};
        char buf[96];
        std::snprintf(buf, sizeof buf, " %s %.3f/%.3f", st.name.c_str(), st.wall, st.cpu);
        stage_text += buf;
      }
      row["stages"] = stages;
      for (const auto& [k, v] : run.counters) row["counters"][k] = v;
      if (q.ok()) {
        row["quality"] = {{"inside_fraction", q->inside_fraction},
                          {"max_outside_distance", q->max_outside_distance},
                          {"cycles", q->cycles}, {"genus", q->genus},
                          {"end_points", q->end_points}, {"joints", q->joints},
                          {"nodes", q->nodes}, {"edges", q->edges},
                          {"skeleton_components", q->skeleton_components},
                          {"appendix_b_median", q->appendix_b_median},
                          {"appendix_b_p95", q->appendix_b_p95},
                          {"appendix_b_rms", q->appendix_b_rms},
                          {"appendix_b_samples", q->appendix_b_samples}};
      } else {
        row["quality_error"] = std::string(q.status().message());
      }
      std::string inv_text;
      if (invariance && q.ok()) {
        mesh::SimilarityOptions so;
        so.max_translation = 1;
        so.min_scale = 0.5f;
        so.max_scale = 2;
        so.allow_mirror = false;
        mesh::SimilarityParams sp;
        uint64_t seed = 7;
        for (char c : name) seed = seed * 131 + static_cast<unsigned char>(c);
        absl::StatusOr<mesh::TriangleMesh> moved = mesh::RandomSimilarity(*m, seed, so, &sp);
        if (moved.ok() && quarter_turn) {
          sp.rotation = {0, -1, 0, 1, 0, 0, 0, 0, 1};
          for (size_t i = 0; i < m->vertices.size(); ++i) {
            const mesh::Vec3& p = m->vertices[i];
            moved->vertices[i] = {sp.scale * -p[1] + sp.translation[0],
                                  sp.scale * p[0] + sp.translation[1],
                                  sp.scale * p[2] + sp.translation[2]};
          }
          moved->faces = m->faces;
        }
        MethodRun again;
        absl::Status s2 = moved.ok() ? fn->run(*moved, &again) : moved.status();
        if (s2.ok()) {
          double worst = 0;
          const double mean = SkeletonDistance(run.skeleton, MapBack(again.skeleton, sp),
                                               q->diagonal, 0.002, &worst);
          row["invariance"] = {{"mean", mean}, {"max", worst}, {"scale", sp.scale}};
          char buf[96];
          std::snprintf(buf, sizeof buf, " invariance mean %.4f max %.4f", mean, worst);
          inv_text = buf;
        } else {
          row["invariance"] = {{"error", std::string(s2.message())}};
          inv_text = " invariance error: " + std::string(s2.message());
        }
      }
      rows.push_back(row);
      if (!json) {
        if (q.ok()) {
          std::printf("%-10s %-10s %6zu %8.3f %8.3f %7.4f %3d/%-2d %5d %5d %8.4f %8.4f %8.3f %s\n",
                      name.c_str(), method.c_str(), m->vertices.size(), wall, cpu,
                      q->inside_fraction, q->cycles, q->genus, q->end_points, q->nodes,
                      q->appendix_b_median, q->appendix_b_p95, q->appendix_b_rms,
                      (stage_text + inv_text).c_str());
        } else {
          std::printf("%-10s %-10s quality error: %s\n", name.c_str(), method.c_str(),
                      std::string(q.status().message()).c_str());
        }
        std::fflush(stdout);
      }
      if (std::getenv("LIGHTBONE_SKELETON_DEBUG_OUTSIDE") != nullptr && q.ok()) {
        auto mq = MeshQuery::Create(*m);
        for (size_t ei = 0; ei < run.skeleton.edges.size(); ++ei) {
          const SkeletonEdge& e = run.skeleton.edges[ei];
          Skeleton one;
          one.nodes = {run.skeleton.nodes[e.a], run.skeleton.nodes[e.b]};
          one.edges = {{0, 1, e.polyline}};
          int out = 0;
          for (const Eigen::Vector3d& p : SampleSkeleton(one, 0.002 * q->diagonal)) {
            if (!(*mq)->Inside(p)) {
              ++out;
              int seg = -1;
              for (size_t k = 0; k + 1 < e.polyline.size(); ++k) {
                const Eigen::Vector3d ab = e.polyline[k + 1] - e.polyline[k];
                const double t = std::clamp((p - e.polyline[k]).dot(ab) / std::max(ab.squaredNorm(), 1e-30), 0.0, 1.0);
                if ((e.polyline[k] + t * ab - p).norm() < 1e-9 * q->diagonal) seg = static_cast<int>(k);
              }
              std::printf("    outside by %.2e diag, segment %d, its ends inside %d %d\n",
                          (*mq)->Distance(p) / q->diagonal, seg,
                          seg >= 0 ? (*mq)->Inside(e.polyline[seg]) : -1,
                          seg >= 0 ? (*mq)->Inside(e.polyline[seg + 1]) : -1);
            }
          }
          if (out > 0) {
            std::printf("  edge %zu (%d-%d) %zu points: %d samples outside; nodes inside %d %d\n", ei, e.a, e.b,
                        e.polyline.size(), out, (*mq)->Inside(one.nodes[0].position) ? 1 : 0,
                        (*mq)->Inside(one.nodes[1].position) ? 1 : 0);
          }
        }
      }
      if (!out_dir.empty()) {
        const std::string base = out_dir + "/" + name + "_" + method;
        std::ofstream(base + ".json") << SkeletonToJson(run.skeleton);
        std::ofstream(base + ".ma") << SkeletonToMayaAscii(run.skeleton);
        std::ofstream(base + ".obj") << SkeletonToObj(run.skeleton);
        absl::StatusOr<std::string> png = RenderSkeletonPng(*m, run.skeleton, 512);
        if (png.ok()) std::ofstream(base + ".png", std::ios::binary) << *png;
      }
    }
  }
  if (json) std::cout << rows.dump(1) << "\n";
  return 0;
}

}  // namespace
}  // namespace lightbone::skeleton::bench

int main(int argc, char** argv) { return lightbone::skeleton::bench::Main(argc, argv); }
