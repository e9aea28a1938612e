#include "services/reconstruct/handlers.h"

#include <chrono>
#include <string>
#include <thread>
#include <utility>

#include "absl/strings/str_cat.h"
#include "common/mesh/mesh_io.h"
#include "common/meshopt/mesh_write.h"
#include "common/meshopt/progressive.h"
#include "common/meshopt/remesh.h"
#include "common/meshopt/simplify.h"
#include "common/meshopt/topology.h"
#include "common/service/status_macros.h"
#ifdef LIGHTBONE_WITH_RECONSTRUCT
#include "common/reconstruct/reconstruct.h"
#endif

namespace lightbone::reconstruct_service {
namespace {

using Clock = std::chrono::steady_clock;

double MsSince(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

absl::StatusOr<mesh::TriangleMesh> LoadRequestMesh(const v1::MeshFile& file) {
  if (file.data().empty()) return absl::InvalidArgumentError("mesh: no data");
  if (file.filename().size() > 1024) return absl::InvalidArgumentError("mesh: file name too long");
  absl::StatusOr<mesh::TriangleMesh> m = mesh::LoadMeshFromMemory(file.data(), file.filename());
  if (!m.ok()) {
    return absl::Status(m.status().code(),
                        absl::StrCat("mesh '", file.filename(), "': ", m.status().message()));
  }
  return m;
}

void FillTopology(const meshopt::TopologyReport& t, v1::MeshTopology* out) {
  out->set_closed(t.IsManifold() && t.boundary_edges == 0);
  out->set_manifold(t.IsManifold());
  out->set_boundary_edges(t.boundary_edges);
  out->set_non_manifold_edges(t.non_manifold_edges);
  out->set_non_manifold_vertices(t.non_manifold_vertices);
  out->set_components(t.components);
}

absl::Status SetMesh(const mesh::TriangleMesh& m, const std::string& format, const std::string& stem,
                     v1::MeshFile* out) {
  LB_ASSIGN_OR_RETURN(std::string bytes, meshopt::EncodeMesh(m, format));
  out->set_data(std::move(bytes));
  out->set_filename(stem + (format == "off" ? ".off" : ".ply"));
  return absl::OkStatus();
}

absl::Status CheckFormat(const std::string& format) {
  if (format.empty() || format == "ply" || format == "off") return absl::OkStatus();
  return absl::InvalidArgumentError(
      absl::StrCat("output_format must be ply or off, got '", format, "'"));
}

absl::StatusOr<meshopt::ProgressiveOptions> ProgressiveOptionsFrom(uint64_t base_faces,
                                                                    uint32_t max_chunk) {
  meshopt::ProgressiveOptions o;
  o.base_faces = base_faces;
  if (max_chunk != 0) {
    if (max_chunk < 64 || max_chunk > (1u << 20)) {
      return absl::InvalidArgumentError(
          absl::StrCat("max_chunk_vsplits must be 0 or in 64..1048576, got ", max_chunk));
    }
    o.max_chunk_vsplits = max_chunk;
  }
  return o;
}

void FillStats(const meshopt::ProgressiveInfo& info, double ms, v1::ProgressiveStats* s) {
  s->set_base_vertices(info.base_vertices);
  s->set_base_faces(info.base_faces);
  s->set_vsplits(info.vsplits);
  s->set_vertices(info.vertices);
  s->set_faces(info.faces);
  s->set_chunks(info.chunks);
  s->set_bytes(info.bytes);
  s->set_bytes_per_vertex(info.vertices ? double(info.bytes) / info.vertices : 0);
  s->set_encode_ms(ms);
}

}  // namespace

bool HaveReconstruction() {
#ifdef LIGHTBONE_WITH_RECONSTRUCT
  return true;
#else
  return false;
#endif
}

absl::Status HandleReconstruct(const std::vector<v1::ReconstructRequest>& requests,
                               v1::ReconstructResponse* response, const ProgressFn& progress) {
  const auto start = Clock::now();
  if (requests.empty()) return absl::InvalidArgumentError("no scans were sent");
  const v1::ReconstructOptions& o = requests.front().options();
  LB_RETURN_IF_ERROR(CheckFormat(o.output_format()));
  if (!(o.voxel_size() >= 0) || o.voxel_size() > 1e6) {
    return absl::InvalidArgumentError(absl::StrCat("voxel_size must be >= 0, got ", o.voxel_size()));
  }
  if (o.simplify_faces() > 100'000'000) {
    return absl::InvalidArgumentError("simplify_faces is too large");
  }
  size_t count = 0;
  for (const auto& r : requests) count += r.scans_size();
  if (count == 0) return absl::InvalidArgumentError("no scans were sent");
  if (count > kMaxScans) {
    return absl::InvalidArgumentError(absl::StrCat(count, " scans; at most ", kMaxScans));
  }
#ifndef LIGHTBONE_WITH_RECONSTRUCT
  return absl::UnimplementedError("this lightbone-reconstruct was built without common/reconstruct");
#else
  std::vector<reconstruct::Scan> scans;
  scans.reserve(count);
  for (const auto& r : requests) {
    for (const v1::ScanInput& in : r.scans()) {
      const std::string name = in.name().empty() ? absl::StrCat("scan_", scans.size()) : in.name();
      absl::StatusOr<reconstruct::Scan> scan;
      if (in.has_depth_png()) {
        if (!in.has_intrinsics()) {
          return absl::InvalidArgumentError(
              absl::StrCat("scan '", name, "': a depth image needs intrinsics"));
        }
        const v1::DepthIntrinsics& k = in.intrinsics();
        reconstruct::Intrinsics intr;
        intr.fx = k.fx();
        intr.fy = k.fy();
        intr.cx = k.cx();
        intr.cy = k.cy();
        intr.width = static_cast<int>(std::min<uint32_t>(k.width(), 1u << 20));
        intr.height = static_cast<int>(std::min<uint32_t>(k.height(), 1u << 20));
        intr.depth_scale = k.depth_scale() == 0 ? 1000 : k.depth_scale();
        scan = reconstruct::LoadDepthScan(in.depth_png(), intr, name);
      } else if (in.has_point_cloud_ply()) {
        scan = reconstruct::LoadPointCloud(in.point_cloud_ply(), name);
      } else {
        return absl::InvalidArgumentError(absl::StrCat("scan '", name, "' has no data"));
      }
      if (!scan.ok()) {
        return absl::Status(scan.status().code(),
                            absl::StrCat("scan '", name, "': ", scan.status().message()));
      }
      if (in.has_initial_pose()) {
        if (in.initial_pose().m_size() != 16) {
          return absl::InvalidArgumentError(absl::StrCat(
              "scan '", name, "': initial_pose needs 16 numbers, got ", in.initial_pose().m_size()));
        }
        Eigen::Matrix4d m;
        for (int i = 0; i < 16; ++i) m(i / 4, i % 4) = in.initial_pose().m(i);
        if (!m.allFinite()) {
          return absl::InvalidArgumentError(absl::StrCat("scan '", name, "': initial_pose is not finite"));
        }
        scan->initial_pose = m;
      }
      scans.push_back(std::move(*scan));
    }
  }
  reconstruct::ReconstructOptions options;
  options.method = o.method() == v1::RECONSTRUCT_METHOD_POISSON ? reconstruct::Method::kPoisson
                                                                : reconstruct::Method::kTsdf;
  options.voxel_size = o.voxel_size();
  options.fill_holes = !o.keep_holes();
  options.check_self_intersections = !o.skip_self_intersection_check();
  // Record the progress events for the report while forwarding them.
  const ProgressFn recording = [&](double fraction, std::string_view stage) {
    const bool same = response->progress_size() > 0 &&
                      response->progress(response->progress_size() - 1).stage() == stage;
    v1::Progress* p = same && fraction - response->progress(response->progress_size() - 1).fraction() < 0.1
                          ? nullptr
                          : response->add_progress();
    if (p != nullptr) {
      p->set_fraction(fraction);
      p->set_stage(std::string(stage));
      p->set_elapsed_ms(MsSince(start));
    }
    return !progress || progress(fraction, stage);
  };
  LB_ASSIGN_OR_RETURN(reconstruct::ReconstructResult result,
                      reconstruct::Reconstruct(scans, options, recording));
  mesh::TriangleMesh out = std::move(result.mesh);
  if (o.simplify_faces() > 0 && out.faces.size() > o.simplify_faces()) {
    meshopt::SimplifyOptions so;
    so.target_faces = o.simplify_faces();
    const auto t = Clock::now();
    LB_ASSIGN_OR_RETURN(out, meshopt::Simplify(out, so, recording));
    result.timings_ms.push_back({"simplify", MsSince(t)});
  }
  LB_RETURN_IF_ERROR(SetMesh(out, o.output_format(), "reconstruction", response->mutable_mesh()));
  response->set_vertex_count(out.vertices.size());
  response->set_face_count(out.faces.size());
  for (const reconstruct::ScanReport& s : result.scans) {
    v1::ScanPose* p = response->add_scans();
    p->set_name(s.name);
    for (int i = 0; i < 16; ++i) p->mutable_pose()->add_m(s.pose(i / 4, i % 4));
    p->set_residual(s.residual);
    p->set_points(s.points);
    p->set_pairs(s.pairs);
  }
  for (const reconstruct::PairReport& pr : result.pairs) {
    v1::PairResidual* p = response->add_pairs();
    p->set_a(pr.a);
    p->set_b(pr.b);
    p->set_overlap(pr.overlap);
    p->set_rmse(pr.rmse);
    p->set_correspondences(pr.correspondences);
    p->set_in_graph(pr.in_graph);
  }
  for (const auto& [stage, ms] : result.timings_ms) {
    v1::StageTiming* t = response->add_timings();
    t->set_stage(stage);
    t->set_ms(ms);
  }
  response->set_low_confidence(result.low_confidence);
  for (const std::string& w : result.warnings) response->add_warnings(w);
  const meshopt::TopologyReport topo = meshopt::AnalyzeTopology(out);
  FillTopology(topo, response->mutable_topology());
  if (o.simplify_faces() == 0) {
    response->mutable_topology()->set_self_intersects(result.check.self_intersects);
    response->mutable_topology()->set_self_intersection_checked(result.check.self_intersection_checked);
  }
  response->set_voxel_size(result.voxel_size);
  response->set_total_ms(MsSince(start));
  return absl::OkStatus();
#endif
}

absl::Status HandleSimplify(const v1::SimplifyRequest& request, v1::SimplifyResponse* response,
                            const ProgressFn& progress) {
  const auto start = Clock::now();
  LB_RETURN_IF_ERROR(CheckFormat(request.output_format()));
  if (request.target_faces() == 0 && request.max_error() == 0) {
    return absl::InvalidArgumentError("give target_faces or max_error");
  }
  if (!(request.max_error() >= 0 && request.max_error() < 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_error must be in [0, 1) of the diagonal, got ", request.max_error()));
  }
  if (!(request.remesh_edge_length() >= 0 && request.remesh_edge_length() < 1)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "remesh_edge_length must be in [0, 1) of the diagonal, got ", request.remesh_edge_length()));
  }
  if (request.remesh_iterations() > 20) {
    return absl::InvalidArgumentError("remesh_iterations must be at most 20");
  }
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh input, LoadRequestMesh(request.mesh()));
  meshopt::SimplifyOptions options;
  options.target_faces = request.target_faces();
  options.max_error = request.max_error();
  options.keep_boundary = !request.free_boundary();
  meshopt::SimplifyReport report;
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh out, meshopt::Simplify(input, options, progress, &report));
  if (request.remesh_edge_length() > 0) {
    meshopt::RemeshOptions ro;
    ro.target_edge_length = request.remesh_edge_length();
    ro.iterations = request.remesh_iterations() == 0 ? 3 : static_cast<int>(request.remesh_iterations());
    LB_ASSIGN_OR_RETURN(out, meshopt::IsotropicRemesh(out, ro, progress));
  }
  LB_RETURN_IF_ERROR(SetMesh(out, request.output_format(), "simplified", response->mutable_mesh()));
  response->set_input_faces(input.faces.size());
  response->set_output_faces(out.faces.size());
  response->set_output_vertices(out.vertices.size());
  response->set_max_error(report.max_error);
  response->set_reached_target(request.target_faces() == 0 || out.faces.size() <= request.target_faces());
  FillTopology(meshopt::AnalyzeTopology(out), response->mutable_topology());
  response->set_simplify_ms(MsSince(start));
  return absl::OkStatus();
}

absl::Status HandleBuildProgressive(const v1::BuildProgressiveRequest& request,
                                    v1::BuildProgressiveResponse* response,
                                    const ProgressFn& progress) {
  const auto start = Clock::now();
  LB_ASSIGN_OR_RETURN(meshopt::ProgressiveOptions options,
                      ProgressiveOptionsFrom(request.base_faces(), request.max_chunk_vsplits()));
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh input, LoadRequestMesh(request.mesh()));
  meshopt::ProgressiveInfo info;
  LB_ASSIGN_OR_RETURN(std::string bytes,
                      meshopt::EncodeProgressive(input, options, progress, &info));
  response->set_lbpm(std::move(bytes));
  FillStats(info, MsSince(start), response->mutable_stats());
  return absl::OkStatus();
}

absl::Status HandleStreamProgressive(
    const v1::StreamProgressiveRequest& request,
    const std::function<bool(const v1::StreamProgressiveResponse&)>& emit) {
  const auto start = Clock::now();
  if (request.pace_ms() > 1000) return absl::InvalidArgumentError("pace_ms must be at most 1000");
  bool gone = false;
  const ProgressFn progress = [&](double fraction, std::string_view stage) {
    v1::StreamProgressiveResponse msg;
    msg.mutable_progress()->set_fraction(fraction);
    msg.mutable_progress()->set_stage(std::string(stage));
    msg.mutable_progress()->set_elapsed_ms(MsSince(start));
    if (!emit(msg)) gone = true;
    return !gone;
  };
  std::string encoded;
  std::string_view bytes;
  meshopt::ProgressiveInfo info;
  if (request.has_mesh()) {
    LB_ASSIGN_OR_RETURN(meshopt::ProgressiveOptions options,
                        ProgressiveOptionsFrom(request.base_faces(), request.max_chunk_vsplits()));
    LB_ASSIGN_OR_RETURN(mesh::TriangleMesh input, LoadRequestMesh(request.mesh()));
    LB_ASSIGN_OR_RETURN(encoded, meshopt::EncodeProgressive(input, options, progress, &info));
    bytes = encoded;
  } else if (request.has_lbpm()) {
    bytes = request.lbpm();
  } else {
    return absl::InvalidArgumentError("give a mesh or an lbpm stream");
  }
  LB_ASSIGN_OR_RETURN(std::vector<std::string_view> units, meshopt::SplitProgressive(bytes));
  // Sizes after each unit: header+base gives the base mesh, each chunk adds its splits.
  meshopt::ProgressiveDecoder sizes;
  for (size_t i = 0; i < units.size(); ++i) {
    LB_RETURN_IF_ERROR(sizes.Feed(units[i]));
    v1::StreamProgressiveResponse msg;
    msg.set_data(std::string(units[i]));
    msg.set_vertices(sizes.VertexCount());
    msg.set_faces(sizes.FaceCount());
    if (i == 0) {
      if (!request.has_mesh()) {
        info.base_vertices = sizes.header().base_vertices;
        info.base_faces = sizes.header().base_faces;
        info.vsplits = sizes.header().vsplits;
        info.vertices = info.base_vertices + info.vsplits;
        info.faces = info.base_faces + 2 * info.vsplits;
        info.chunks = units.size() - 1;
        info.bytes = bytes.size();
      }
      FillStats(info, MsSince(start), msg.mutable_stats());
    }
    if (!emit(msg)) return absl::CancelledError("the client went away");
    if (request.pace_ms() > 0 && i + 1 < units.size()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(request.pace_ms()));
    }
  }
  return absl::OkStatus();
}

}  // namespace lightbone::reconstruct_service
