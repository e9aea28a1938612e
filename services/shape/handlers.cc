#include "services/shape/handlers.h"

#include <chrono>
#include <cmath>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/implicit/marching_cubes.h"
#include "common/implicit/rbf.h"
#include "common/implicit/sampling.h"
#include "common/mesh/mesh_io.h"
#include "common/service/status_macros.h"

#ifdef LIGHTBONE_SHAPE_HAS_SKELETON
#include "common/skeleton/export.h"
#include "common/skeleton/quality.h"
#include "common/skeleton/rbf_skeleton.h"
#include "common/skeleton/signature.h"
#endif
#ifdef LIGHTBONE_SHAPE_HAS_DCG
#include "common/skeleton/dcg.h"
#endif
#ifdef LIGHTBONE_SHAPE_HAS_FEATURES
#include "common/meshopt/curvature.h"
#include "common/meshopt/prongs.h"
#include "common/meshopt/silhouette.h"
#endif

namespace lightbone::shape {
namespace {

constexpr int kMaxLevels = 8;
constexpr int kMaxEvaluatePoints = 1'000'000;

absl::StatusOr<mesh::TriangleMesh> LoadMesh(const v1::MeshFile& file) {
  if (file.data().empty())
    return absl::InvalidArgumentError("mesh: MeshFile.data is empty");
  auto loaded = mesh::LoadMeshFromMemory(file.data(), file.filename());
  if (!loaded.ok()) {
    return absl::Status(loaded.status().code(),
                        absl::StrCat("mesh '", file.filename(), "': ", loaded.status().message()));
  }
  return loaded;
}

absl::StatusOr<implicit::RbfOptions> ToRbfOptions(const v1::RbfParams& p,
                                                  implicit::RbfOptions o) {
  switch (p.basis()) {
    case v1::RBF_BASIS_UNSPECIFIED:
      break;
    case v1::RBF_BASIS_THIN_PLATE:
      o.basis = implicit::RbfBasis::kThinPlate;
      break;
    case v1::RBF_BASIS_GAUSSIAN:
      o.basis = implicit::RbfBasis::kGaussian;
      break;
    case v1::RBF_BASIS_INVERSE_MULTIQUADRIC:
      o.basis = implicit::RbfBasis::kInverseMultiquadric;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat("rbf.basis: unknown value ", p.basis()));
  }
  switch (p.solver()) {
    case v1::RBF_SOLVER_AUTO:
      break;
    case v1::RBF_SOLVER_DENSE:
      o.solver = implicit::RbfSolver::kDense;
      break;
    case v1::RBF_SOLVER_PARTITION_OF_UNITY:
      o.solver = implicit::RbfSolver::kPartitionOfUnity;
      break;
    default:
      return absl::InvalidArgumentError(absl::StrCat("rbf.solver: unknown value ", p.solver()));
  }
  if (p.control_radius() != 0) o.control_radius = p.control_radius();
  if (p.has_lambda()) o.lambda = p.lambda();
  if (p.has_lambda_normal()) o.lambda_normal = p.lambda_normal();
  if (p.normal_offset() != 0) o.normal_offset = p.normal_offset();
  if (p.max_vertices() != 0) o.max_vertices = p.max_vertices();
  // FitRbf validates the values (InvalidArgument names the field).
  return o;
}

void FillStats(const implicit::RbfImplicit& f, v1::FitStats* out) {
  const implicit::RbfFitStats& s = f.stats();
  out->set_solver(implicit::RbfSolverName(s.solver));
  out->set_vertices_used(s.vertices_used);
  out->set_normal_constraints(s.normal_constraints);
  out->set_constraints(s.constraints);
  out->set_blocks(s.blocks);
  out->set_coarse_constraints(s.coarse_constraints);
  out->set_control_radius(s.control_radius);
  out->set_max_abs_surface_value(s.max_abs_surface_value);
  out->set_rms_surface_value(s.rms_surface_value);
  out->set_mean_normal_value(s.mean_normal_value);
  out->set_fit_seconds(s.fit_seconds);
  out->set_fit_cpu_seconds(s.fit_cpu_seconds);
  for (int a = 0; a < 3; ++a) out->add_frame_centre(f.frame().centre[a]);
  out->set_frame_scale(f.frame().scale);
}

// Progress of a sub-step mapped into [lo, hi] of the whole call.
ProgressFn Sub(const ProgressFn& progress, double lo, double hi) {
  if (!progress) return {};
  return [progress, lo, hi](double f, std::string_view stage) {
    return progress(lo + (hi - lo) * f, stage);
  };
}

}  // namespace

absl::Status HandleFitImplicit(const v1::FitImplicitRequest& request,
                               v1::FitImplicitResponse* response, const ProgressFn& progress) {
  if (request.mesh_levels_size() > kMaxLevels)
    return absl::InvalidArgumentError(
        absl::StrCat("mesh_levels: at most ", kMaxLevels, ", got ", request.mesh_levels_size()));
  for (double level : request.mesh_levels())
    if (!std::isfinite(level)) return absl::InvalidArgumentError("mesh_levels: not finite");
  const uint32_t res = request.grid_resolution() == 0 ? 96 : request.grid_resolution();
  if (res < 8 || res > 384)
    return absl::InvalidArgumentError(
        absl::StrCat("grid_resolution must be in [8, 384], got ", request.grid_resolution()));
  const uint32_t cs = request.cross_section_size();
  if (cs != 0 && (cs < 16 || cs > 2048))
    return absl::InvalidArgumentError(
        absl::StrCat("cross_section_size must be 0 or in [16, 2048], got ", cs));
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh m, LoadMesh(request.mesh()));
  LB_ASSIGN_OR_RETURN(implicit::RbfOptions o, ToRbfOptions(request.rbf(), {}));
  const bool extras = request.mesh_levels_size() > 0 || cs > 0;
  LB_ASSIGN_OR_RETURN(implicit::RbfImplicit f,
                      implicit::FitRbf(m, o, Sub(progress, 0, extras ? 0.7 : 1.0)));
  FillStats(f, response->mutable_stats());
  if (request.mesh_levels_size() > 0) {
    implicit::GridOptions go;
    go.resolution = static_cast<int>(res);
    LB_ASSIGN_OR_RETURN(implicit::ScalarGrid grid,
                        implicit::SampleImplicit(f, go, Sub(progress, 0.7, 0.9)));
    for (double level : request.mesh_levels()) {
      LB_ASSIGN_OR_RETURN(mesh::TriangleMesh iso, implicit::ExtractIsosurface(grid, level));
      const implicit::MeshTopology t = implicit::AnalyzeTopology(iso);
      v1::LevelSetMesh* out = response->add_meshes();
      out->set_level(level);
      out->set_off(mesh::ToOffString(iso));
      out->set_vertex_count(iso.vertices.size());
      out->set_face_count(iso.faces.size());
      out->set_closed_manifold(!iso.faces.empty() && t.ClosedManifold());
      out->set_euler_characteristic(t.euler_characteristic);
      out->set_components(t.components);
    }
  }
  if (cs > 0) {
    for (int axis = 0; axis < 3; ++axis) {
      LB_RETURN_IF_ERROR(ReportProgress(progress, 0.9 + 0.03 * axis, "cross sections"));
      implicit::CrossSectionOptions co;
      co.axis = axis;
      co.size = static_cast<int>(cs);
      LB_ASSIGN_OR_RETURN(std::string png, implicit::RenderCrossSectionPng(f, co));
      v1::CrossSection* out = response->add_cross_sections();
      out->set_axis(axis);
      out->set_position(co.position);
      out->set_png(std::move(png));
    }
  }
  return ReportProgress(progress, 1.0, "done");
}

absl::Status HandleEvaluate(const v1::EvaluateRequest& request, v1::EvaluateResponse* response,
                            const ProgressFn& progress) {
  if (request.points_size() % 3 != 0)
    return absl::InvalidArgumentError(
        absl::StrCat("points: ", request.points_size(), " values is not a multiple of 3"));
  if (request.points_size() / 3 > kMaxEvaluatePoints)
    return absl::InvalidArgumentError(absl::StrCat("points: at most ", kMaxEvaluatePoints,
                                                   " points, got ", request.points_size() / 3));
  std::vector<Eigen::Vector3d> pts(request.points_size() / 3);
  for (size_t i = 0; i < pts.size(); ++i) {
    pts[i] = Eigen::Vector3d(request.points(3 * i), request.points(3 * i + 1),
                             request.points(3 * i + 2));
    if (!pts[i].allFinite())
      return absl::InvalidArgumentError(absl::StrCat("points: point ", i, " is not finite"));
  }
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh m, LoadMesh(request.mesh()));
  LB_ASSIGN_OR_RETURN(implicit::RbfOptions o, ToRbfOptions(request.rbf(), {}));
  LB_ASSIGN_OR_RETURN(implicit::RbfImplicit f, implicit::FitRbf(m, o, Sub(progress, 0, 0.9)));
  FillStats(f, response->mutable_stats());
  std::vector<double> values;
  std::vector<Eigen::Vector3d> grads;
  f.Evaluate(pts, &values, request.want_gradients() ? &grads : nullptr);
  response->mutable_values()->Reserve(static_cast<int>(values.size()));
  for (double v : values) response->add_values(v);
  if (request.want_gradients()) {
    response->mutable_gradients()->Reserve(static_cast<int>(3 * grads.size()));
    for (const auto& g : grads)
      for (int a = 0; a < 3; ++a) response->add_gradients(g[a]);
  }
  return ReportProgress(progress, 1.0, "done");
}

absl::Status HandleExtractSkeleton(const v1::ExtractSkeletonRequest& request,
                                   v1::ExtractSkeletonResponse* response,
                                   const ProgressFn& progress) {
#ifndef LIGHTBONE_SHAPE_HAS_SKELETON
  (void)request;
  (void)response;
  (void)progress;
  return absl::UnimplementedError("this lightbone-shape was built without common/skeleton");
#else
  const uint32_t png_size = request.png_size() == 0 ? 512 : request.png_size();
  if (png_size < 64 || png_size > 2048)
    return absl::InvalidArgumentError(
        absl::StrCat("png_size must be 0 or in [64, 2048], got ", request.png_size()));
  if (!std::isfinite(request.w1()) || !std::isfinite(request.w2()) || request.w1() < 0 ||
      request.w2() < 0)
    return absl::InvalidArgumentError("w1 and w2 must be finite and >= 0");
  const double sr = request.smoothness_ratio();
  if (!std::isfinite(sr) || sr < 0 || sr > 1)
    return absl::InvalidArgumentError(
        absl::StrCat("smoothness_ratio must be in (0, 1] (0 = default), got ", sr));
  if (request.quality_samples() > 1'000'000)
    return absl::InvalidArgumentError("quality_samples: at most 1,000,000");
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh m, LoadMesh(request.mesh()));
  const auto t0 = std::chrono::steady_clock::now();
  skeleton::Skeleton sk;
  const v1::SkeletonMethod method =
      request.method() == v1::SKELETON_METHOD_UNSPECIFIED ? v1::SKELETON_METHOD_RBF
                                                          : request.method();
  const ProgressFn sub = Sub(progress, 0, 0.85);
  if (method == v1::SKELETON_METHOD_RBF) {
    skeleton::RbfSkeletonOptions o;
    LB_ASSIGN_OR_RETURN(o.rbf, ToRbfOptions(request.rbf(), o.rbf));
    if (request.w1() > 0) o.w1 = request.w1();
    if (request.w2() > 0) o.w2 = request.w2();
    // A solver asked for explicitly is kept: its failure is the answer.
    if (request.rbf().solver() != v1::RBF_SOLVER_AUTO) o.pu_fallback_vertices = 0;
    skeleton::RbfSkeletonStats st;
    LB_ASSIGN_OR_RETURN(sk, skeleton::ExtractRbfSkeleton(m, o, sub, &st));
    response->set_implicit_solver(implicit::RbfSolverName(st.rbf.solver));
    response->set_pu_fallback(st.pu_fallback);
  } else if (method == v1::SKELETON_METHOD_DCG) {
#ifdef LIGHTBONE_SHAPE_HAS_DCG
    skeleton::DcgOptions o;
    if (sr > 0) o.smoothness_ratio = sr;
    LB_ASSIGN_OR_RETURN(sk, skeleton::ExtractDcgSkeleton(m, o, sub));
#else
    return absl::UnimplementedError("this lightbone-shape was built without the DCG skeleton");
#endif
  } else {
    return absl::InvalidArgumentError(absl::StrCat("method: unknown value ", request.method()));
  }
  response->set_seconds(
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  response->set_method(sk.method);
  response->set_node_count(static_cast<uint32_t>(sk.nodes.size()));
  response->set_edge_count(static_cast<uint32_t>(sk.edges.size()));
  if (absl::StatusOr<skeleton::SkeletonSignature> sig = skeleton::ComputeSignature(sk, m); sig.ok()) {
    v1::SkeletonSignature* out = response->mutable_signature();
    for (float v : skeleton::EncodeSignature(*sig)) out->add_values(v);
    out->set_version(skeleton::kSignatureVersion);
    out->set_method(sk.method);
  }
  if (!request.skip_exports()) {
    response->set_json(skeleton::SkeletonToJson(sk));
    response->set_maya_ascii(skeleton::SkeletonToMayaAscii(sk));
    response->set_obj(skeleton::SkeletonToObj(sk));
    LB_RETURN_IF_ERROR(ReportProgress(progress, 0.88, "render"));
    LB_ASSIGN_OR_RETURN(std::string png,
                        skeleton::RenderSkeletonPng(m, sk, static_cast<int>(png_size)));
    response->set_png(std::move(png));
  }
  if (!request.skip_quality() && !sk.nodes.empty()) {
    LB_RETURN_IF_ERROR(ReportProgress(progress, 0.92, "quality"));
    skeleton::QualityOptions qo;
    if (request.quality_samples() > 0) qo.surface_samples = static_cast<int>(request.quality_samples());
    LB_ASSIGN_OR_RETURN(skeleton::SkeletonQuality q,
                        skeleton::EvaluateSkeleton(m, sk, qo, Sub(progress, 0.92, 0.99)));
    v1::SkeletonQuality* out = response->mutable_quality();
    out->set_appendix_b_rms(q.appendix_b_rms);
    out->set_appendix_b_median(q.appendix_b_median);
    out->set_appendix_b_p95(q.appendix_b_p95);
    out->set_inside_fraction(q.inside_fraction);
    out->set_max_outside_distance(q.max_outside_distance);
    out->set_cycles(q.cycles);
    out->set_genus(q.genus);
    out->set_end_points(q.end_points);
    out->set_joints(q.joints);
    out->set_connections(q.connections);
  }
  return ReportProgress(progress, 1.0, "done");
#endif
}

absl::Status HandleCurvature(const v1::CurvatureRequest& request, v1::CurvatureResponse* response) {
#ifndef LIGHTBONE_SHAPE_HAS_FEATURES
  (void)request;
  (void)response;
  return absl::UnimplementedError("this lightbone-shape was built without surface features");
#else
  if (request.smoothing_passes() > 100)
    return absl::InvalidArgumentError(
        absl::StrCat("smoothing_passes must be in [0, 100], got ", request.smoothing_passes()));
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh m, LoadMesh(request.mesh()));
  meshopt::CurvatureOptions o;
  o.smoothing_passes = static_cast<int>(request.smoothing_passes());
  LB_ASSIGN_OR_RETURN(std::vector<meshopt::VertexCurvature> c, meshopt::ComputeCurvature(m, o));
  double abs_mean = 0, gauss = 0;
  for (const auto& v : c) {
    response->add_mean(v.mean);
    response->add_gaussian(v.gaussian);
    response->add_k1(v.k1);
    response->add_k2(v.k2);
    for (int a = 0; a < 3; ++a) {
      response->add_dir1(v.dir1[a]);
      response->add_dir2(v.dir2[a]);
    }
    abs_mean += std::abs(v.mean);
    gauss += v.gaussian;
  }
  if (!c.empty()) {
    response->set_mean_abs_mean(abs_mean / c.size());
    response->set_mean_gaussian(gauss / c.size());
  }
  return absl::OkStatus();
#endif
}

absl::Status HandleSilhouette(const v1::SilhouetteRequest& request,
                              v1::SilhouetteResponse* response) {
#ifndef LIGHTBONE_SHAPE_HAS_FEATURES
  (void)request;
  (void)response;
  return absl::UnimplementedError("this lightbone-shape was built without surface features");
#else
  const Eigen::Vector3d view(request.view_x(), request.view_y(), request.view_z());
  if (!view.allFinite() || view.norm() == 0)
    return absl::InvalidArgumentError("view direction must be finite and not zero");
  const uint32_t size = request.size() == 0 ? 512 : request.size();
  if (size < 16 || size > 4096)
    return absl::InvalidArgumentError(
        absl::StrCat("size must be 0 or in [16, 4096], got ", request.size()));
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh m, LoadMesh(request.mesh()));
  LB_ASSIGN_OR_RETURN(meshopt::SilhouetteEdges e, meshopt::ComputeSilhouetteEdges(m, view));
  for (const auto& edge : e.edges) {
    response->add_edges(edge[0]);
    response->add_edges(edge[1]);
  }
  response->set_boundary_edges(e.boundary_edges);
  LB_ASSIGN_OR_RETURN(std::string png, meshopt::RenderSilhouettePng(m, view, static_cast<int>(size)));
  response->set_png(std::move(png));
  return absl::OkStatus();
#endif
}

absl::Status HandleProngs(const v1::ProngsRequest& request, v1::ProngsResponse* response) {
#ifndef LIGHTBONE_SHAPE_HAS_FEATURES
  (void)request;
  (void)response;
  return absl::UnimplementedError("this lightbone-shape was built without surface features");
#else
  meshopt::ProngOptions o;
  if (request.smoothness_ratio() != 0) o.smoothness_ratio = request.smoothness_ratio();
  if (request.geodesic_sources() != 0) {
    if (request.geodesic_sources() > 4096)
      return absl::InvalidArgumentError("geodesic_sources must be in [1, 4096]");
    o.geodesic_sources = static_cast<int>(request.geodesic_sources());
  }
  if (request.has_min_peak()) o.min_peak = request.min_peak();
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh m, LoadMesh(request.mesh()));
  LB_ASSIGN_OR_RETURN(std::vector<meshopt::Prong> prongs, meshopt::DetectProngs(m, o));
  for (const auto& p : prongs) {
    v1::Prong* out = response->add_prongs();
    out->set_tip(p.tip);
    for (int a = 0; a < 3; ++a) out->add_tip_position(m.vertices[p.tip][a]);
    for (uint32_t v : p.vertices) out->add_vertices(v);
    out->set_peak(p.peak);
    out->set_valley(p.valley);
  }
  return absl::OkStatus();
#endif
}

}  // namespace lightbone::shape
