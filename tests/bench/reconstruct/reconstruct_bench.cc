// File: reconstruct_bench.cc
//
// The full reconstruction pipeline on a scans.json directory (default: the shared
// armadillo scans): per-stage CPU times, every scan's pose error against the ground truth
// (T_world_from_camera in scans.json, read here only, after mapping scan 0 onto its
// ground-truth pose), Chamfer / Hausdorff distance to gt.ply (point-to-surface, 200k area
// samples per side, relative to gt's bounding-box diagonal), and the closed / manifold /
// self-intersection checks, for TSDF and Poisson.
// Usage: lightbone-bench-reconstruct [--dir DIR] [--method tsdf|poisson|both] [--voxel V] [--trunc T]
//        [--samples N] [--out PREFIX] [--json]
#include <sys/resource.h>
#include <time.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <nlohmann/json.hpp>

#include "common/mesh/mesh_io.h"
#include "common/mesh/ply_writer.h"
#include "common/reconstruct/reconstruct.h"

using namespace lightbone;

namespace {

double ProcessCpuS() {
  timespec ts;
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}
double WallS() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec + ts.tv_nsec * 1e-9;
}

}  // namespace

int main(int argc, char** argv) {
  std::string dir = std::string(LIGHTBONE_SOURCE_DIR) + "/../shared/data/scans/armadillo";
  if (const char* s = std::getenv("LIGHTBONE_SHARED")) dir = std::string(s) + "/data/scans/armadillo";
  std::string method = "both", out;
  double voxel = 0, trunc = 0;
  int samples = 200000;
  bool json = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--dir") dir = next();
    else if (a == "--method") method = next();
    else if (a == "--voxel") voxel = std::stod(next());
    else if (a == "--trunc") trunc = std::stod(next());
    else if (a == "--samples") samples = std::stoi(next());
    else if (a == "--out") out = next();
    else if (a == "--json") json = true;
    else {
      std::fprintf(stderr, "unknown flag %s\n", a.c_str());
      return 2;
    }
  }
  // Ground truth (the benchmark's only use of it).
  std::ifstream jf(dir + "/scans.json");
  std::stringstream ss;
  ss << jf.rdbuf();
  const nlohmann::json j = nlohmann::json::parse(ss.str(), nullptr, false);
  std::vector<Eigen::Matrix4d> gt;
  if (!j.is_discarded() && j.contains("scans")) {
    for (const auto& s : j["scans"]) {
      Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
      if (s.contains("T_world_from_camera")) {
        for (int r = 0; r < 4; ++r)
          for (int c = 0; c < 4; ++c) t(r, c) = s["T_world_from_camera"][r][c].get<double>();
      }
      gt.push_back(t);
    }
  }
  auto gt_mesh = mesh::LoadMeshFile(dir + "/gt.ply");
  double diag = 1;
  if (gt_mesh.ok()) {
    const mesh::Bounds b = mesh::ComputeBounds(*gt_mesh);
    diag = std::sqrt(std::pow(b.max[0] - b.min[0], 2) + std::pow(b.max[1] - b.min[1], 2) +
                     std::pow(b.max[2] - b.min[2], 2));
  }

  const double cpu0 = ProcessCpuS(), wall0 = WallS();
  auto scans = reconstruct::LoadScanDirectory(dir);
  if (!scans.ok()) {
    std::fprintf(stderr, "load: %s\n", scans.status().ToString().c_str());
    return 1;
  }
  const double load_cpu = ProcessCpuS() - cpu0, load_wall = WallS() - wall0;
  nlohmann::json report;
  report["dir"] = dir;
  report["scans"] = scans->size();
  report["load_cpu_s"] = load_cpu;
  std::vector<std::string> methods;
  if (method == "both" || method == "tsdf") methods.push_back("tsdf");
  if (method == "both" || method == "poisson") methods.push_back("poisson");
  int failures = 0;
  for (const std::string& m : methods) {
    reconstruct::ReconstructOptions opt;
    opt.method = m == "tsdf" ? reconstruct::Method::kTsdf : reconstruct::Method::kPoisson;
    opt.voxel_size = voxel;
    opt.truncation = trunc;
    const double c0 = ProcessCpuS(), w0 = WallS();
    auto r = reconstruct::Reconstruct(*scans, opt);
    const double cpu = ProcessCpuS() - c0 + load_cpu, wall = WallS() - w0 + load_wall;
    nlohmann::json mr;
    if (!r.ok()) {
      std::fprintf(stderr, "%s: %s\n", m.c_str(), r.status().ToString().c_str());
      mr["error"] = r.status().ToString();
      report[m] = mr;
      ++failures;
      continue;
    }
    mr["cpu_s_incl_load"] = cpu;
    mr["wall_s_incl_load"] = wall;
    for (const auto& [stage, ms] : r->timings_ms) mr["stages_cpu_ms"][stage] = ms;
    // Pose errors with scan 0 mapped onto its ground truth.
    double worst_deg = 0, worst_rel = 0;
    if (gt.size() == r->scans.size()) {
      const Eigen::Matrix4d align = gt[0] * r->scans[0].pose.inverse();
      for (size_t i = 0; i < r->scans.size(); ++i) {
        const Eigen::Matrix4d est = align * r->scans[i].pose;
        const Eigen::Matrix4d d = gt[i].inverse() * est;
        const double c = std::clamp((d.topLeftCorner<3, 3>().trace() - 1) / 2, -1.0, 1.0);
        const double deg = std::acos(c) * 180 / M_PI;
        const double tr = (est.topRightCorner<3, 1>() - gt[i].topRightCorner<3, 1>()).norm() / diag;
        worst_deg = std::max(worst_deg, deg);
        worst_rel = std::max(worst_rel, tr);
        mr["pose_error"].push_back({{"scan", r->scans[i].name}, {"deg", deg}, {"translation_pct", 100 * tr},
                                    {"residual", r->scans[i].residual}, {"pairs", r->scans[i].pairs}});
      }
    }
    mr["worst_deg"] = worst_deg;
    mr["worst_translation_pct"] = 100 * worst_rel;
    int edges = 0;
    for (const auto& p : r->pairs) edges += p.in_graph;
    mr["graph_edges"] = edges;
    mr["faces"] = r->mesh.faces.size();
    mr["vertices"] = r->mesh.vertices.size();
    mr["voxel"] = r->voxel_size;
    mr["closed"] = r->check.closed;
    mr["manifold"] = r->check.manifold;
    mr["boundary_edges"] = r->check.boundary_edges;
    mr["self_intersects"] = r->check.self_intersects;
    mr["self_intersection_checked"] = r->check.self_intersection_checked;
    mr["components"] = r->check.components;
    mr["low_confidence"] = r->low_confidence;
    mr["warnings"] = r->warnings;
    if (gt_mesh.ok()) {
      // Bring the reconstruction into the ground-truth frame through scan 0's pose.
      mesh::TriangleMesh aligned = r->mesh;
      const Eigen::Matrix4d align = gt[0] * r->scans[0].pose.inverse();
      for (auto& v : aligned.vertices) {
        const Eigen::Vector3d p = align.topLeftCorner<3, 3>() * Eigen::Vector3d(v[0], v[1], v[2]) +
                                  align.topRightCorner<3, 1>();
        v = {float(p.x()), float(p.y()), float(p.z())};
      }
      auto d = reconstruct::MeasureSurfaceDistance(aligned, *gt_mesh, samples);
      if (d.ok()) {
        mr["chamfer_pct"] = 100 * d->chamfer / diag;
        mr["recon_to_gt_pct"] = 100 * d->a_to_b_mean / diag;
        mr["gt_to_recon_pct"] = 100 * d->b_to_a_mean / diag;
        mr["hausdorff_pct"] = 100 * d->hausdorff / diag;
        mr["recon_to_gt_p50_p90_p99_pct"] = {100 * d->a_to_b_p50 / diag, 100 * d->a_to_b_p90 / diag,
                                             100 * d->a_to_b_p99 / diag};
        mr["gt_to_recon_p50_p90_p99_pct"] = {100 * d->b_to_a_p50 / diag, 100 * d->b_to_a_p90 / diag,
                                             100 * d->b_to_a_p99 / diag};
      }
      if (!out.empty()) (void)mesh::SavePly(aligned, out + "_" + m + ".ply");
    }
    report[m] = mr;
  }
  if (json) {
    std::printf("%s\n", report.dump(1).c_str());
  } else {
    std::printf("scans: %zu from %s (load %.2f s CPU)\n", scans->size(), dir.c_str(), load_cpu);
    for (const std::string& m : methods) {
      const auto& mr = report[m];
      if (mr.contains("error")) {
        std::printf("%s: ERROR %s\n", m.c_str(), mr["error"].get<std::string>().c_str());
        continue;
      }
      std::printf("%s: cpu %.2f s (wall %.2f s) incl. load; stages (ms CPU):", m.c_str(),
                  mr["cpu_s_incl_load"].get<double>(), mr["wall_s_incl_load"].get<double>());
      for (auto it = mr["stages_cpu_ms"].begin(); it != mr["stages_cpu_ms"].end(); ++it)
        std::printf(" %s %.0f", it.key().c_str(), it.value().get<double>());
      std::printf("\n  worst pose error %.4f deg, %.4f %% of diag; graph edges %d\n",
                  mr["worst_deg"].get<double>(), mr["worst_translation_pct"].get<double>(),
                  mr["graph_edges"].get<int>());
      if (mr.contains("pose_error"))
        for (const auto& pe : mr["pose_error"])
        std::printf("    %s: %.4f deg %.4f %% residual %.5f pairs %d\n",
                    pe["scan"].get<std::string>().c_str(), pe["deg"].get<double>(),
                    pe["translation_pct"].get<double>(), pe["residual"].get<double>(),
                    pe["pairs"].get<int>());
      std::printf("  mesh %zu faces, voxel %.5f, closed %d manifold %d self-intersects %d "
                  "(checked %d) boundary edges %d components %d low_confidence %d\n",
                  mr["faces"].get<size_t>(), mr["voxel"].get<double>(), int(mr["closed"].get<bool>()),
                  int(mr["manifold"].get<bool>()), int(mr["self_intersects"].get<bool>()),
                  int(mr["self_intersection_checked"].get<bool>()), mr["boundary_edges"].get<int>(),
                  mr["components"].get<int>(), int(mr["low_confidence"].get<bool>()));
      if (mr.contains("chamfer_pct"))
        std::printf("  chamfer %.4f %% of diag (recon->gt %.4f, gt->recon %.4f), hausdorff %.3f %%\n",
                    mr["chamfer_pct"].get<double>(), mr["recon_to_gt_pct"].get<double>(),
                    mr["gt_to_recon_pct"].get<double>(), mr["hausdorff_pct"].get<double>());
      if (mr.contains("recon_to_gt_p50_p90_p99_pct"))
        std::printf("  quantiles p50/p90/p99 (%% of diag): recon->gt %s, gt->recon %s\n",
                    mr["recon_to_gt_p50_p90_p99_pct"].dump().c_str(),
                    mr["gt_to_recon_p50_p90_p99_pct"].dump().c_str());
      for (const auto& w : mr["warnings"]) std::printf("  warning: %s\n", w.get<std::string>().c_str());
    }
  }
  return failures == 0 ? 0 : 1;
}
