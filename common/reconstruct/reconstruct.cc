// File: reconstruct.cc
//
// The pipeline of reconstruct.h: validation, registration (coarse -> ICP -> pose graph,
// iterated), integration (TSDF + marching tetrahedra, or Poisson), checks.
#include "common/reconstruct/reconstruct.h"

#include <time.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <queue>

#include <Eigen/Dense>
#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "absl/strings/str_join.h"
#include "common/reconstruct/kdtree.h"
#include "common/reconstruct/mesh_tools.h"
#include "common/reconstruct/registration.h"
#include "common/reconstruct/tsdf.h"
#include "common/service/status_macros.h"

namespace lightbone::reconstruct {
namespace {

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec * 1e3 + ts.tv_nsec * 1e-6;
}

class StageTimer {
 public:
  explicit StageTimer(ReconstructResult* r) : r_(r), t0_(ThreadCpuMs()) {}
  void Lap(const std::string& stage) {
    const double t = ThreadCpuMs();
    r_->timings_ms.emplace_back(stage, t - t0_);
    t0_ = t;
  }

 private:
  ReconstructResult* r_;
  double t0_;
};

Eigen::Matrix4d InverseRigid(const Eigen::Matrix4d& t) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = t.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -t.topLeftCorner<3, 3>().transpose() * t.topRightCorner<3, 1>();
  return inv;
}

double RotationDeg(const Eigen::Matrix4d& t) {
  const double c = std::clamp((t.topLeftCorner<3, 3>().trace() - 1) / 2, -1.0, 1.0);
  return std::acos(c) * 180 / M_PI;
}

// Working data per scan.
struct Work {
  Cloud points, normals;      // full resolution (finite)
  Cloud icp_points, icp_normals;  // ICP resolution
  Cloud ds_points, ds_normals;    // feature resolution
  std::vector<Eigen::Matrix<float, 33, 1>> fpfh;
  KdTree tree, ds_tree, icp_tree;
};

absl::Status ValidateScan(const Scan& s, int index) {
  const std::string who = absl::StrCat("scan ", index, " '", s.name, "'");
  if (!s.normals.empty() && s.normals.size() != s.points.size()) {
    return absl::InvalidArgumentError(absl::StrCat(who, ": ", s.normals.size(), " normals for ",
                                                   s.points.size(), " points"));
  }
  if (s.depth) {
    const Intrinsics& k = s.depth->intrinsics;
    if (!(k.fx > 0 && k.fy > 0 && std::isfinite(k.fx) && std::isfinite(k.fy) &&
          std::isfinite(k.cx) && std::isfinite(k.cy))) {
      return absl::InvalidArgumentError(who + ": bad depth intrinsics");
    }
    if (k.width <= 0 || k.height <= 0 || k.width > 16384 || k.height > 16384 ||
        s.depth->depth.size() != size_t(k.width) * size_t(k.height)) {
      return absl::InvalidArgumentError(absl::StrCat(who, ": depth image has ", s.depth->depth.size(),
                                                     " values for ", k.width, "x", k.height));
    }
  }
  if (s.initial_pose) {
    const Eigen::Matrix4d& t = *s.initial_pose;
    const Eigen::Matrix3d r = t.topLeftCorner<3, 3>();
    if (!t.allFinite() || (r.transpose() * r - Eigen::Matrix3d::Identity()).norm() > 1e-3 ||
        r.determinant() < 0) {
      return absl::InvalidArgumentError(who + ": initial pose is not a rigid transform");
    }
  }
  return absl::OkStatus();
}

struct Dsu {
  std::vector<int> p;
  explicit Dsu(int n) : p(n) { std::iota(p.begin(), p.end(), 0); }
  int Find(int x) { return p[x] == x ? x : p[x] = Find(p[x]); }
  bool Unite(int a, int b) {
    a = Find(a);
    b = Find(b);
    if (a == b) return false;
    p[a] = b;
    return true;
  }
};

}  // namespace

int KeepLargeComponents(mesh::TriangleMesh* m, double min_fraction) {
  Dsu dsu(int(m->vertices.size()));
  for (const auto& f : m->faces) {
    dsu.Unite(int(f[0]), int(f[1]));
    dsu.Unite(int(f[0]), int(f[2]));
  }
  std::vector<int> count(m->vertices.size(), 0);
  for (const auto& f : m->faces) ++count[dsu.Find(int(f[0]))];
  int largest = 0, components = 0;
  for (size_t i = 0; i < count.size(); ++i) {
    largest = std::max(largest, count[i]);
    if (count[i] > 0) ++components;
  }
  std::vector<mesh::Face> kept;
  int dropped_roots = 0;
  for (size_t i = 0; i < count.size(); ++i) {
    if (count[i] > 0 && count[i] < min_fraction * largest) ++dropped_roots;
  }
  for (const auto& f : m->faces) {
    if (count[dsu.Find(int(f[0]))] >= min_fraction * largest) kept.push_back(f);
  }
  std::vector<int> remap(m->vertices.size(), -1);
  std::vector<mesh::Vec3> verts;
  for (auto& f : kept) {
    for (auto& v : f) {
      if (remap[v] < 0) {
        remap[v] = int(verts.size());
        verts.push_back(m->vertices[v]);
      }
      v = uint32_t(remap[v]);
    }
  }
  m->vertices = std::move(verts);
  m->faces = std::move(kept);
  return dropped_roots;
}

absl::StatusOr<ReconstructResult> Reconstruct(const std::vector<Scan>& scans,
                                              const ReconstructOptions& opt,
                                              const ProgressFn& progress) {
  ReconstructResult result;
  StageTimer timer(&result);
  const int n = int(scans.size());
  if (n == 0) return absl::InvalidArgumentError("no scans");
  if (n > 1000) return absl::ResourceExhaustedError(absl::StrCat(n, " scans > 1000"));
  if (!(opt.voxel_size >= 0) || !(opt.feature_voxel >= 0) || !(opt.truncation >= 0) ||
      !std::isfinite(opt.voxel_size) || !std::isfinite(opt.feature_voxel) ||
      !std::isfinite(opt.truncation) || !(opt.min_overlap >= 0 && opt.min_overlap < 1) ||
      opt.icp_iterations < 1 || opt.icp_iterations > 1000 || opt.refinement_rounds < 0 ||
      opt.refinement_rounds > 20 || opt.ransac_iterations < 0 ||
      opt.ransac_iterations > 10'000'000) {
    return absl::InvalidArgumentError("bad reconstruction options");
  }
  for (int i = 0; i < n; ++i) LB_RETURN_IF_ERROR(ValidateScan(scans[i], i));

  // --- Preparation: finite points, normals, spacing.
  std::vector<Work> work(n);
  std::vector<double> spacings;
  for (int i = 0; i < n; ++i) {
    const Scan& s = scans[i];
    Work& w = work[i];
    size_t dropped = 0;
    const bool have_normals = s.normals.size() == s.points.size();
    bool bad_normals = false;
    for (size_t p = 0; p < s.points.size(); ++p) {
      if (!s.points[p].allFinite() || s.points[p].cwiseAbs().maxCoeff() > 1e15f) {
        ++dropped;
        continue;
      }
      w.points.push_back(s.points[p]);
      if (have_normals) {
        Eigen::Vector3f nn = s.normals[p];
        if (!nn.allFinite() || nn.norm() < 0.5f) bad_normals = true;
        w.normals.push_back(nn.allFinite() && nn.norm() > 0 ? Eigen::Vector3f(nn.normalized()) : nn);
      }
    }
    if (w.points.size() < 100) {
      return absl::InvalidArgumentError(absl::StrCat("scan ", i, " '", s.name, "' has ",
                                                     w.points.size(), " finite points (< 100)"));
    }
    if (dropped > 0) {
      result.warnings.push_back(absl::StrCat("scan '", s.name, "': ", dropped,
                                             " non-finite points dropped"));
    }
    w.tree.Build(w.points);
    if (!have_normals || bad_normals) {
      w.normals = EstimateNormals(w.points, w.tree, 16, Eigen::Vector3f::Zero());
    }
    spacings.push_back(MedianSpacing(w.points));
  }
  std::vector<double> sorted_sp = spacings;
  std::nth_element(sorted_sp.begin(), sorted_sp.begin() + n / 2, sorted_sp.end());
  const double spacing = sorted_sp[n / 2];
  if (!(spacing > 0)) return absl::InvalidArgumentError("scans have no extent (all points equal)");
  for (int i = 0; i < n; ++i) {
    if (spacings[i] > 4 * spacing || spacings[i] < spacing / 4) {
      result.warnings.push_back(absl::StrCat("scan '", scans[i].name, "' has point spacing ",
                                             spacings[i], ", the median is ", spacing));
      result.low_confidence = true;
    }
  }
  const double fvoxel = opt.feature_voxel > 0 ? opt.feature_voxel : 3.5 * spacing;
  const double icp_voxel = 1.2 * spacing;
  // ICP stops once an update moves the source by less than 1 % of the point spacing: far
  // below what the pose graph and the integration can resolve (the residual error after
  // such a step is a fraction of it, as point-to-plane ICP converges linearly or faster).
  const double icp_tolerance = 0.01 * spacing;
  for (int i = 0; i < n; ++i) {
    Work& w = work[i];
    VoxelDownsample(w.points, w.normals, fvoxel, &w.ds_points, &w.ds_normals);
    w.ds_tree.Build(w.ds_points);
    VoxelDownsample(w.points, w.normals, icp_voxel, &w.icp_points, &w.icp_normals);
    w.icp_tree.Build(w.icp_points);
  }
  LB_RETURN_IF_ERROR(ReportProgress(progress, 0.05, "normals"));
  timer.Lap("prepare");

  // --- Registration.
  std::vector<Eigen::Matrix4d> poses(n, Eigen::Matrix4d::Identity());
  const bool all_guessed =
      std::all_of(scans.begin(), scans.end(), [](const Scan& s) { return s.initial_pose.has_value(); });
  std::vector<PairReport> coarse_pairs;
  if (n == 1) {
    result.low_confidence = true;
    result.warnings.push_back("a single scan: nothing to register; the mesh closes its unseen side");
    if (scans[0].initial_pose) poses[0] = *scans[0].initial_pose;
  } else if (all_guessed) {
    for (int i = 0; i < n; ++i) poses[i] = *scans[i].initial_pose;
    timer.Lap("coarse");
  } else {
    for (int i = 0; i < n; ++i) {
      Work& w = work[i];
      w.fpfh = ComputeFpfh(w.ds_points, w.ds_normals, w.ds_tree, 5 * fvoxel);
    }
    timer.Lap("features");
    int done = 0;
    const int total = n * (n - 1) / 2;
    for (int a = 0; a < n; ++a) {
      for (int b = a + 1; b < n; ++b) {
        const Work& wa = work[a];
        const Work& wb = work[b];
        const CoarseResult c =
            CoarseAlign(wb.ds_points, wb.fpfh, wa.ds_points, wa.fpfh, wa.ds_tree, 1.5 * fvoxel,
                        opt.ransac_iterations, opt.seed + uint32_t(a * n + b));
        PairReport pr;
        pr.a = a;
        pr.b = b;
        if (c.inliers >= 3 && c.inlier_fraction >= 0.5 * opt.min_overlap) {
          IcpResult icp = PointToPlaneIcp(wb.ds_points, wb.ds_normals, wa.ds_points, wa.ds_normals,
                                          wa.ds_tree, c.transform, 1.5 * fvoxel, 20, icp_tolerance);
          // The fine ICP only pays off when the coarse one found the pair: a true alignment
          // leaves the voxel-averaged points within about half a spacing of the other
          // scan's planes, a wrong one several spacings. Twice the acceptance bound below
          // (and half its overlap) leaves a wide margin on both sides.
          if (icp.rmse <= std::max(spacing, 0.3 * fvoxel) && icp.overlap >= 0.5 * std::max(opt.min_overlap, 0.2)) {
            icp = PointToPlaneIcp(wb.icp_points, wb.icp_normals, wa.icp_points, wa.icp_normals,
                                  wa.icp_tree, icp.transform, 2.5 * spacing, 20, icp_tolerance);
            pr.overlap = double(icp.correspondences) /
                         double(std::min(wa.icp_points.size(), wb.icp_points.size()));
          } else {
            pr.overlap = icp.overlap;
          }
          pr.relative = icp.transform;
          pr.rmse = icp.rmse;
          pr.correspondences = icp.correspondences;
        }
        coarse_pairs.push_back(pr);
        LB_RETURN_IF_ERROR(ReportProgress(progress, 0.05 + 0.35 * (++done) / total, "coarse alignment"));
      }
    }
    // Maximum spanning tree over the pairs that pass the overlap test.
    std::vector<int> order(coarse_pairs.size());
    std::iota(order.begin(), order.end(), 0);
    std::sort(order.begin(), order.end(), [&](int x, int y) {
      return coarse_pairs[x].overlap > coarse_pairs[y].overlap;
    });
    Dsu dsu(n);
    std::vector<std::vector<std::pair<int, Eigen::Matrix4d>>> adj(n);
    for (int e : order) {
      const PairReport& p = coarse_pairs[e];
      if (p.overlap < std::max(opt.min_overlap, 0.2) || p.rmse > 0.5 * spacing) continue;
      if (dsu.Unite(p.a, p.b)) {
        adj[p.a].emplace_back(p.b, p.relative);                // T_a_from_b
        adj[p.b].emplace_back(p.a, InverseRigid(p.relative));  // T_b_from_a
      }
    }
    std::vector<bool> seen(n, false);
    std::queue<int> q;
    q.push(0);
    seen[0] = true;
    while (!q.empty()) {
      const int a = q.front();
      q.pop();
      for (const auto& [b, t_ab] : adj[a]) {
        if (seen[b]) continue;
        seen[b] = true;
        poses[b] = poses[a] * t_ab;
        q.push(b);
      }
    }
    std::vector<std::string> lonely;
    for (int i = 0; i < n; ++i) {
      if (!seen[i]) lonely.push_back(absl::StrCat("'", scans[i].name, "'"));
    }
    if (!lonely.empty()) {
      return absl::FailedPreconditionError(absl::StrCat(
          lonely.size() == 1 ? "scan " : "scans ", absl::StrJoin(lonely, ", "),
          lonely.size() == 1 ? " overlaps" : " overlap",
          " no other scan connected to scan 0 (after coarse alignment: overlap < ",
          std::max(opt.min_overlap, 0.2), " or residual > half the point spacing)"));
    }
    timer.Lap("coarse");
  }

  // Multiway refinement: pairwise ICP from the current poses, pose graph, repeated.
  std::vector<PairReport> pairs;
  if (n > 1) {
    const int rounds = std::max(1, opt.refinement_rounds);
    for (int round = 0; round < rounds; ++round) {
      pairs.clear();
      std::vector<PoseGraphEdge> edges;
      const double max_dist = round == 0 ? 3 * spacing : 1.5 * spacing;
      for (int a = 0; a < n; ++a) {
        for (int b = a + 1; b < n; ++b) {
          const Work& wa = work[a];
          const Work& wb = work[b];
          const Eigen::Matrix4d guess = InverseRigid(poses[a]) * poses[b];
          const bool last = round + 1 == rounds;
          {
            // Cheap predicted overlap on the feature clouds: skip pairs that cannot pass.
            const Eigen::Matrix3f r = guess.topLeftCorner<3, 3>().cast<float>();
            const Eigen::Vector3f t = guess.topRightCorner<3, 1>().cast<float>();
            const float md2 = float(4 * fvoxel * fvoxel);
            int hits = 0;
            for (const auto& p : wb.ds_points) {
              float d2;
              if (wa.ds_tree.Nearest(r * p + t, md2, &d2) >= 0) ++hits;
            }
            const double predicted =
                double(hits) / double(std::min(wa.ds_points.size(), wb.ds_points.size()));
            if (predicted < 0.5 * opt.min_overlap) {
              PairReport pr;
              pr.a = a;
              pr.b = b;
              pr.overlap = predicted;
              pr.relative = guess;
              pairs.push_back(pr);
              continue;
            }
          }
          const Cloud& src = last ? wb.points : wb.icp_points;
          const Cloud& srcn = last ? wb.normals : wb.icp_normals;
          const Cloud& dst = last ? wa.points : wa.icp_points;
          const Cloud& dstn = last ? wa.normals : wa.icp_normals;
          const KdTree& tree = last ? wa.tree : wa.icp_tree;
          const IcpResult icp =
              PointToPlaneIcp(src, srcn, dst, dstn, tree, guess, max_dist, opt.icp_iterations,
                              icp_tolerance);
          PairReport pr;
          pr.a = a;
          pr.b = b;
          pr.relative = icp.transform;
          pr.rmse = icp.rmse;
          pr.correspondences = icp.correspondences;
          pr.overlap = double(icp.correspondences) / double(std::min(src.size(), dst.size()));
          const Eigen::Matrix4d change = InverseRigid(guess) * icp.transform;
          const bool moved = RotationDeg(change) > 2 ||
                             change.topRightCorner<3, 1>().norm() > 4 * spacing;
          if (pr.overlap >= opt.min_overlap && !moved && icp.correspondences >= 50) {
            PoseGraphEdge e;
            e.a = a;
            e.b = b;
            e.relative = icp.transform;
            e.information = icp.information;
            edges.push_back(e);
            pr.in_graph = true;
          }
          pairs.push_back(pr);
        }
      }
      // Optimize; drop edges that disagree with the optimum and optimize again.
      for (int pass = 0; pass < 3; ++pass) {
        std::vector<Eigen::Matrix4d> trial = poses;
        OptimizePoseGraph(edges, &trial);
        std::vector<PoseGraphEdge> kept;
        for (const auto& e : edges) {
          const Eigen::Matrix4d d = InverseRigid(e.relative) * InverseRigid(trial[e.a]) * trial[e.b];
          if (RotationDeg(d) < 0.5 && d.topRightCorner<3, 1>().norm() < spacing) {
            kept.push_back(e);
          } else {
            for (auto& p : pairs) {
              if (p.a == e.a && p.b == e.b) p.in_graph = false;
            }
          }
        }
        const bool stable = kept.size() == edges.size();
        edges = std::move(kept);
        if (stable) {
          poses = trial;
          break;
        }
      }
      LB_RETURN_IF_ERROR(
          ReportProgress(progress, 0.4 + 0.3 * (round + 1) / rounds, "multiway registration"));
    }
    // Every scan must be connected to scan 0 through graph edges.
    Dsu dsu(n);
    for (const auto& p : pairs) {
      if (p.in_graph) dsu.Unite(p.a, p.b);
    }
    std::vector<std::string> lonely;
    for (int i = 0; i < n; ++i) {
      if (dsu.Find(i) != dsu.Find(0)) lonely.push_back(absl::StrCat("'", scans[i].name, "'"));
    }
    if (!lonely.empty()) {
      return absl::FailedPreconditionError(absl::StrCat(
          lonely.size() == 1 ? "scan " : "scans ", absl::StrJoin(lonely, ", "),
          lonely.size() == 1 ? " overlaps" : " overlap",
          " no other scan connected to scan 0 (overlap < ", opt.min_overlap, " after ICP)"));
    }
    timer.Lap("multiway");
  }
  result.pairs = pairs;

  // Per-scan reports.
  result.scans.resize(n);
  for (int i = 0; i < n; ++i) {
    ScanReport& s = result.scans[i];
    s.name = scans[i].name;
    s.pose = poses[i];
    s.points = int(work[i].points.size());
    double sq = 0;
    int cnt = 0;
    for (const auto& p : result.pairs) {
      if (!p.in_graph || (p.a != i && p.b != i)) continue;
      ++s.pairs;
      sq += p.rmse * p.rmse * p.correspondences;
      cnt += p.correspondences;
    }
    s.residual = cnt > 0 ? std::sqrt(sq / cnt) : 0;
    if (n > 1 && s.pairs == 1) {
      result.warnings.push_back(absl::StrCat("scan '", s.name, "' is held by one pair only"));
    }
    if (n > 1 && s.residual > 0.5 * spacing) {
      result.low_confidence = true;
      result.warnings.push_back(absl::StrCat("scan '", s.name, "' residual ", s.residual,
                                             " exceeds half the point spacing ", spacing));
    }
  }

  // --- Integration.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (int i = 0; i < n; ++i) {
    const Eigen::Matrix3d r = poses[i].topLeftCorner<3, 3>();
    const Eigen::Vector3d t = poses[i].topRightCorner<3, 1>();
    for (const auto& p : work[i].points) {
      const Eigen::Vector3d q = r * p.cast<double>() + t;
      lo = lo.cwiseMin(q);
      hi = hi.cwiseMax(q);
    }
  }
  const double voxel = opt.voxel_size > 0 ? opt.voxel_size : spacing;
  result.voxel_size = voxel;
  if (opt.method == Method::kTsdf) {
    std::vector<DepthImage> virtual_images;
    virtual_images.reserve(n);
    std::vector<TsdfView> views;
    for (int i = 0; i < n; ++i) {
      TsdfView v;
      if (scans[i].depth) {
        v.image = &*scans[i].depth;
        v.world_from_camera = poses[i];
      } else {
        Eigen::Matrix4d cam_from_scan;
        LB_ASSIGN_OR_RETURN(DepthImage im, VirtualDepthImage(work[i].points, work[i].normals, spacings[i], &cam_from_scan));
        virtual_images.push_back(std::move(im));
        v.image = &virtual_images.back();
        v.world_from_camera = poses[i] * InverseRigid(cam_from_scan);
      }
      views.push_back(v);
    }
    TsdfOptions topt;
    topt.voxel = voxel;
    topt.truncation = opt.truncation > 0 ? opt.truncation : 2 * voxel;
    topt.carve = opt.fill_holes;
    LB_ASSIGN_OR_RETURN(VoxelGrid grid, IntegrateTsdf(views, lo, hi, topt));
    timer.Lap("tsdf");
    LB_RETURN_IF_ERROR(ReportProgress(progress, 0.85, "tsdf"));
    LB_ASSIGN_OR_RETURN(result.mesh, ExtractTsdfSurface(std::move(grid)));
    timer.Lap("isosurface");
  } else {
    Cloud pts, nrm;
    for (int i = 0; i < n; ++i) {
      const Eigen::Matrix3f r = poses[i].topLeftCorner<3, 3>().cast<float>();
      const Eigen::Vector3f t = poses[i].topRightCorner<3, 1>().cast<float>();
      for (size_t p = 0; p < work[i].points.size(); ++p) {
        pts.push_back(r * work[i].points[p] + t);
        nrm.push_back(r * work[i].normals[p]);
      }
    }
    // The Poisson input is the merged cloud averaged per cube of a grid, and the implicit
    // function is sampled on a grid of the same spacing: one sample per input point, so the
    // extraction resolves what the function holds. The spacing is 1.25 voxels (the median
    // point spacing of the scans) rather than 1: CGAL's Delaunay refinement and solve cost
    // about linearly in the number of points (40k instead of 57k on the armadillo) and the
    // output has 1.25^2 times fewer faces to check, while the Chamfer distance to the
    // ground truth grows from 0.044 % to 0.051 % of the diagonal (both under the 0.06 %
    // target; CGAL's own surface mesher at 1 voxel gave 0.058 %).
    const double poisson_spacing = 1.25 * voxel;
    Cloud dpts, dnrm;
    VoxelDownsample(pts, nrm, poisson_spacing, &dpts, &dnrm);
    timer.Lap("merge");
    LB_ASSIGN_OR_RETURN(result.mesh, PoissonReconstruct(dpts, dnrm, poisson_spacing));
    timer.Lap("poisson");
  }
  if (result.mesh.faces.empty()) {
    return absl::InternalError("the reconstruction produced no surface");
  }
  const int dropped = KeepLargeComponents(&result.mesh, 0.01);
  if (dropped > 0) {
    result.warnings.push_back(absl::StrCat(dropped, " small disconnected pieces removed"));
  }
  result.check = CheckMesh(result.mesh, /*check_self_intersections=*/false);
  if (opt.fill_holes && !result.check.closed && result.check.manifold) {
    auto filled = FillHoles(&result.mesh);
    if (filled.ok() && *filled > 0) {
      result.warnings.push_back(absl::StrCat(*filled, " holes filled"));
    }
    // The mesh was rebuilt: check its topology again.
    if (filled.ok()) result.check = CheckMesh(result.mesh, false);
  }
  timer.Lap("topology");
  if (opt.check_self_intersections && result.check.closed && result.check.manifold) {
    // Only the self-intersection test: the topology above is current.
    result.check.self_intersects = HasSelfIntersections(result.mesh);
    result.check.self_intersection_checked = true;
    timer.Lap("self-intersection check");
  }
  if (!result.check.closed || !result.check.manifold || result.check.self_intersects) {
    result.low_confidence = true;
    result.warnings.push_back(absl::StrCat(
        "output mesh: ", result.check.closed ? "closed" : "open", ", ",
        result.check.manifold ? "manifold" : "non-manifold",
        result.check.self_intersects ? ", self-intersecting" : ""));
  }
  LB_RETURN_IF_ERROR(ReportProgress(progress, 1.0, "done"));
  return result;
}

}  // namespace lightbone::reconstruct
