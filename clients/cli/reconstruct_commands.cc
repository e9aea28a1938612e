// The CLI's commands for lightbone-reconstruct: reconstruct (scans -> mesh), simplify,
// progressive encode | decode | stream. Meshes go to and from the service as files (PLY or
// OFF, any format the loader reads on input); progressive streams are decoded here, as
// they arrive, with common/meshopt's ProgressiveDecoder.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/match.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "clients/cli/client_common.h"
#include "common/meshopt/mesh_write.h"
#include "common/meshopt/progressive.h"
#include "common/meshopt/topology.h"
#include "lightbone/v1/reconstruct.grpc.pb.h"
#include "nlohmann/json.hpp"

namespace lightbone::cli {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

constexpr double kReconstructSeconds = 600;
constexpr double kMeshSeconds = 300;

std::unique_ptr<v1::ReconstructService::Stub> Stub(const Globals& g) {
  return v1::ReconstructService::NewStub(
      Channel(ServiceAddress(g, g.reconstruct, kReconstructPortOffset)));
}

std::string Ext(const std::string& path) {
  std::string e = fs::path(path).extension().string();
  std::transform(e.begin(), e.end(), e.begin(), ::tolower);
  return e;
}

Json TopologyJson(const v1::MeshTopology& t) {
  Json j;
  j["closed"] = t.closed();
  j["manifold"] = t.manifold();
  if (t.self_intersection_checked()) j["self_intersects"] = t.self_intersects();
  j["boundary_edges"] = t.boundary_edges();
  j["non_manifold_edges"] = t.non_manifold_edges();
  j["non_manifold_vertices"] = t.non_manifold_vertices();
  j["components"] = t.components();
  return j;
}

std::string TopologyLine(const v1::MeshTopology& t) {
  return absl::StrCat(t.closed() ? "closed" : "open", t.manifold() ? " manifold" : " NON-manifold",
                      ", ", t.components(), " component(s)",
                      t.self_intersection_checked()
                          ? (t.self_intersects() ? ", self-intersecting" : ", no self-intersections")
                          : "");
}

Json StatsJson(const v1::ProgressiveStats& s) {
  Json j;
  j["base_vertices"] = s.base_vertices();
  j["base_faces"] = s.base_faces();
  j["vsplits"] = s.vsplits();
  j["vertices"] = s.vertices();
  j["faces"] = s.faces();
  j["chunks"] = s.chunks();
  j["bytes"] = s.bytes();
  j["bytes_per_vertex"] = s.bytes_per_vertex();
  j["encode_ms"] = s.encode_ms();
  return j;
}

// ---- reconstruct ------------------------------------------------------------------------

struct ReconstructArgs {
  std::vector<std::string> inputs;
  std::string out;
  std::string method = "tsdf";
  double voxel = 0;
  bool keep_holes = false;
  uint64_t simplify = 0;
  std::string intrinsics;  // fx,fy,cx,cy,width,height[,depth_scale] for bare PNGs
};

absl::Status ParseIntrinsics(const std::string& text, v1::DepthIntrinsics* k) {
  std::vector<std::string> parts = absl::StrSplit(text, ',');
  if (parts.size() != 6 && parts.size() != 7) {
    return absl::InvalidArgumentError("--intrinsics needs fx,fy,cx,cy,width,height[,depth_scale]");
  }
  double v[7] = {0, 0, 0, 0, 0, 0, 1000};
  for (size_t i = 0; i < parts.size(); ++i) {
    try {
      v[i] = std::stod(parts[i]);
    } catch (...) {
      return absl::InvalidArgumentError(absl::StrCat("--intrinsics: bad number '", parts[i], "'"));
    }
  }
  k->set_fx(v[0]);
  k->set_fy(v[1]);
  k->set_cx(v[2]);
  k->set_cy(v[3]);
  k->set_width(static_cast<uint32_t>(std::max(0.0, v[4])));
  k->set_height(static_cast<uint32_t>(std::max(0.0, v[5])));
  k->set_depth_scale(v[6]);
  return absl::OkStatus();
}

// A scan directory with scans.json (depth images preferred, as the library does), or
// every *.ply in it; or plain files (.ply point clouds, .png depth with --intrinsics).
absl::StatusOr<std::vector<v1::ScanInput>> CollectScans(const ReconstructArgs& args) {
  std::vector<v1::ScanInput> scans;
  auto add_file = [&](const std::string& path, const v1::DepthIntrinsics* k) -> absl::Status {
    absl::StatusOr<std::string> data = ReadFile(path);
    if (!data.ok()) return data.status();
    v1::ScanInput s;
    s.set_name(fs::path(path).stem().string());
    if (Ext(path) == ".png") {
      if (k == nullptr) {
        return absl::InvalidArgumentError(absl::StrCat(path, ": a depth PNG needs --intrinsics"));
      }
      s.set_depth_png(std::move(*data));
      *s.mutable_intrinsics() = *k;
    } else {
      s.set_point_cloud_ply(std::move(*data));
    }
    scans.push_back(std::move(s));
    return absl::OkStatus();
  };
  v1::DepthIntrinsics given;
  const bool have_given = !args.intrinsics.empty();
  if (have_given) {
    if (absl::Status s = ParseIntrinsics(args.intrinsics, &given); !s.ok()) return s;
  }
  for (const std::string& input : args.inputs) {
    if (!fs::is_directory(input)) {
      if (absl::Status s = add_file(input, have_given ? &given : nullptr); !s.ok()) return s;
      continue;
    }
    const fs::path dir(input);
    if (fs::exists(dir / "scans.json")) {
      absl::StatusOr<std::string> text = ReadFile((dir / "scans.json").string());
      if (!text.ok()) return text.status();
      Json j = Json::parse(*text, nullptr, /*allow_exceptions=*/false);
      if (j.is_discarded() || !j.is_object() || !j.contains("scans") || !j["scans"].is_array()) {
        return absl::InvalidArgumentError(absl::StrCat(input, "/scans.json: not a scans file"));
      }
      v1::DepthIntrinsics k = given;
      if (j.contains("fx")) {
        k.set_fx(j.value("fx", 0.0));
        k.set_fy(j.value("fy", 0.0));
        k.set_cx(j.value("cx", 0.0));
        k.set_cy(j.value("cy", 0.0));
        k.set_width(j.value("width", 0u));
        k.set_height(j.value("height", 0u));
        k.set_depth_scale(j.contains("depth_png") && j["depth_png"].is_object()
                              ? j["depth_png"].value("depth_scale", 1000.0)
                              : 1000.0);
      }
      for (const Json& e : j["scans"]) {
        if (!e.is_object()) return absl::InvalidArgumentError("scans.json: a scan is not an object");
        const std::string depth = e.value("depth", std::string());
        const std::string ply = e.value("ply", std::string());
        if (!depth.empty() && (j.contains("fx") || have_given)) {
          if (absl::Status s = add_file((dir / depth).string(), &k); !s.ok()) return s;
        } else if (!ply.empty()) {
          if (absl::Status s = add_file((dir / ply).string(), nullptr); !s.ok()) return s;
        } else {
          return absl::InvalidArgumentError("scans.json: a scan names no depth image or ply");
        }
        if (e.contains("initial_pose")) {
          v1::Matrix4* m = scans.back().mutable_initial_pose();
          for (const Json& row : e["initial_pose"]) {
            if (row.is_array()) {
              for (const Json& x : row) m->add_m(x.get<double>());
            } else {
              m->add_m(row.get<double>());
            }
          }
        }
      }
    } else {
      std::vector<std::string> plys;
      for (const auto& entry : fs::directory_iterator(dir)) {
        if (entry.is_regular_file() && Ext(entry.path().string()) == ".ply") {
          plys.push_back(entry.path().string());
        }
      }
      std::sort(plys.begin(), plys.end());
      if (plys.empty()) return absl::InvalidArgumentError(absl::StrCat(input, ": no scans.json and no .ply"));
      for (const std::string& p : plys) {
        if (absl::Status s = add_file(p, nullptr); !s.ok()) return s;
      }
    }
  }
  if (scans.empty()) return absl::InvalidArgumentError("no scans given");
  return scans;
}

int RunReconstruct(const Globals& g, const ReconstructArgs& args) {
  const auto start = Clock::now();
  if (absl::Status s = PrepareOutput(args.out); !s.ok()) return Fail(std::string(s.message()));
  absl::StatusOr<std::vector<v1::ScanInput>> scans = CollectScans(args);
  if (!scans.ok()) return Fail(std::string(scans.status().message()));
  auto stub = Stub(g);
  auto ctx = CallContext(g, kReconstructSeconds);
  v1::ReconstructResponse resp;
  auto writer = stub->Reconstruct(ctx.get(), &resp);
  v1::ReconstructRequest first;
  v1::ReconstructOptions* o = first.mutable_options();
  o->set_method(args.method == "poisson" ? v1::RECONSTRUCT_METHOD_POISSON : v1::RECONSTRUCT_METHOD_TSDF);
  o->set_voxel_size(args.voxel);
  o->set_keep_holes(args.keep_holes);
  o->set_simplify_faces(args.simplify);
  o->set_output_format(meshopt::FormatForPath(args.out));
  bool sent_first = false;
  for (v1::ScanInput& s : *scans) {
    v1::ReconstructRequest req;
    if (!sent_first) req = first;
    *req.add_scans() = std::move(s);
    if (!writer->Write(req)) break;  // the server ended the call; Finish() says why
    sent_first = true;
  }
  writer->WritesDone();
  const grpc::Status status = writer->Finish();
  if (!status.ok()) return Fail(status, "reconstruct");
  if (absl::Status s = WriteFile(args.out, resp.mesh().data()); !s.ok()) {
    return Fail(std::string(s.message()));
  }
  if (g.json) {
    Json j;
    j["out"] = args.out;
    j["vertices"] = resp.vertex_count();
    j["faces"] = resp.face_count();
    j["voxel_size"] = resp.voxel_size();
    j["low_confidence"] = resp.low_confidence();
    j["warnings"] = Json::array();
    for (const auto& w : resp.warnings()) j["warnings"].push_back(w);
    j["topology"] = TopologyJson(resp.topology());
    j["scans"] = Json::array();
    for (const auto& s : resp.scans()) {
      Json e;
      e["name"] = s.name();
      e["pose"] = std::vector<double>(s.pose().m().begin(), s.pose().m().end());
      e["residual"] = s.residual();
      e["points"] = s.points();
      e["pairs"] = s.pairs();
      j["scans"].push_back(e);
    }
    j["pairs"] = Json::array();
    for (const auto& p : resp.pairs()) {
      j["pairs"].push_back({{"a", p.a()}, {"b", p.b()}, {"overlap", p.overlap()},
                            {"rmse", p.rmse()}, {"correspondences", p.correspondences()},
                            {"in_graph", p.in_graph()}});
    }
    j["timings_ms"] = Json::object();
    for (const auto& t : resp.timings()) j["timings_ms"][t.stage()] = t.ms();
    j["server_ms"] = resp.total_ms();
    j["wall_ms"] = MsSince(start);
    std::printf("%s\n", j.dump().c_str());
    return 0;
  }
  std::printf("wrote %s: %llu vertices, %llu faces, %s; voxel %.6g\n", args.out.c_str(),
              (unsigned long long)resp.vertex_count(), (unsigned long long)resp.face_count(),
              TopologyLine(resp.topology()).c_str(), resp.voxel_size());
  std::printf("%-16s %10s %12s %6s  %s\n", "scan", "points", "residual", "pairs", "translation");
  for (const auto& s : resp.scans()) {
    const auto& m = s.pose().m();
    std::printf("%-16s %10u %12.6g %6u  %s\n", s.name().c_str(), s.points(), s.residual(), s.pairs(),
                m.size() == 16 ? absl::StrFormat("(%.4f, %.4f, %.4f)", m[3], m[7], m[11]).c_str() : "-");
  }
  int in_graph = 0;
  for (const auto& p : resp.pairs()) in_graph += p.in_graph();
  std::printf("pairs tried %d, in the pose graph %d\n", resp.pairs_size(), in_graph);
  for (const auto& t : resp.timings()) std::printf("  %-24s %10.1f ms\n", t.stage().c_str(), t.ms());
  std::printf("server %.0f ms, total %.0f ms\n", resp.total_ms(), MsSince(start));
  if (resp.low_confidence()) std::printf("LOW CONFIDENCE\n");
  for (const auto& w : resp.warnings()) std::printf("warning: %s\n", w.c_str());
  return 0;
}

// ---- simplify ---------------------------------------------------------------------------

struct SimplifyArgs {
  std::string mesh, out;
  uint64_t faces = 0;
  double error = 0;
  bool free_boundary = false;
  double remesh = 0;
};

int RunSimplify(const Globals& g, const SimplifyArgs& args) {
  if (args.faces == 0 && args.error == 0) return Fail("give --faces N or --error E");
  if (absl::Status s = PrepareOutput(args.out); !s.ok()) return Fail(std::string(s.message()));
  absl::StatusOr<std::string> data = ReadFile(args.mesh);
  if (!data.ok()) return Fail(std::string(data.status().message()));
  v1::SimplifyRequest req;
  req.mutable_mesh()->set_data(std::move(*data));
  req.mutable_mesh()->set_filename(fs::path(args.mesh).filename().string());
  req.set_target_faces(args.faces);
  req.set_max_error(args.error);
  req.set_free_boundary(args.free_boundary);
  req.set_remesh_edge_length(args.remesh);
  req.set_output_format(meshopt::FormatForPath(args.out));
  v1::SimplifyResponse resp;
  auto ctx = CallContext(g, kMeshSeconds);
  const grpc::Status status = Stub(g)->Simplify(ctx.get(), req, &resp);
  if (!status.ok()) return Fail(status, "simplify");
  if (absl::Status s = WriteFile(args.out, resp.mesh().data()); !s.ok()) return Fail(std::string(s.message()));
  if (g.json) {
    Json j;
    j["out"] = args.out;
    j["input_faces"] = resp.input_faces();
    j["faces"] = resp.output_faces();
    j["vertices"] = resp.output_vertices();
    j["max_error"] = resp.max_error();
    j["reached_target"] = resp.reached_target();
    j["topology"] = TopologyJson(resp.topology());
    j["ms"] = resp.simplify_ms();
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("wrote %s: %llu -> %llu faces (%llu vertices), max error %.4f%% of the diagonal, %s, %.0f ms%s\n",
                args.out.c_str(), (unsigned long long)resp.input_faces(),
                (unsigned long long)resp.output_faces(), (unsigned long long)resp.output_vertices(),
                100 * resp.max_error(), TopologyLine(resp.topology()).c_str(), resp.simplify_ms(),
                resp.reached_target() ? "" : " (target not reached: no valid collapse left)");
  }
  return 0;
}

// ---- progressive ------------------------------------------------------------------------

struct ProgressiveArgs {
  std::string input, out;
  uint64_t base_faces = 0;
  uint64_t vertices = 0;
  uint32_t pace_ms = 0;
};

int RunEncode(const Globals& g, const ProgressiveArgs& args) {
  if (absl::Status s = PrepareOutput(args.out); !s.ok()) return Fail(std::string(s.message()));
  absl::StatusOr<std::string> data = ReadFile(args.input);
  if (!data.ok()) return Fail(std::string(data.status().message()));
  v1::BuildProgressiveRequest req;
  req.mutable_mesh()->set_data(std::move(*data));
  req.mutable_mesh()->set_filename(fs::path(args.input).filename().string());
  req.set_base_faces(args.base_faces);
  v1::BuildProgressiveResponse resp;
  auto ctx = CallContext(g, kMeshSeconds);
  const grpc::Status status = Stub(g)->BuildProgressive(ctx.get(), req, &resp);
  if (!status.ok()) return Fail(status, "progressive encode");
  if (absl::Status s = WriteFile(args.out, resp.lbpm()); !s.ok()) return Fail(std::string(s.message()));
  const auto& st = resp.stats();
  if (g.json) {
    Json j = StatsJson(st);
    j["out"] = args.out;
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("wrote %s: %llu bytes, %.2f bytes/vertex; base %llu vertices %llu faces + %llu vertex splits in %llu chunks -> %llu vertices %llu faces; %.0f ms\n",
                args.out.c_str(), (unsigned long long)st.bytes(), st.bytes_per_vertex(),
                (unsigned long long)st.base_vertices(), (unsigned long long)st.base_faces(),
                (unsigned long long)st.vsplits(), (unsigned long long)st.chunks(),
                (unsigned long long)st.vertices(), (unsigned long long)st.faces(), st.encode_ms());
  }
  return 0;
}

int RunDecode(const Globals& g, const ProgressiveArgs& args) {
  if (absl::Status s = PrepareOutput(args.out); !s.ok()) return Fail(std::string(s.message()));
  absl::StatusOr<std::string> data = ReadFile(args.input);
  if (!data.ok()) return Fail(std::string(data.status().message()));
  const auto start = Clock::now();
  absl::StatusOr<mesh::TriangleMesh> m =
      meshopt::DecodeProgressive(*data, args.vertices == 0 ? SIZE_MAX : args.vertices);
  if (!m.ok()) return Fail(absl::StrCat(args.input, ": ", m.status().message()));
  const double ms = MsSince(start);
  absl::StatusOr<std::string> bytes = meshopt::EncodeMesh(*m, meshopt::FormatForPath(args.out));
  if (!bytes.ok()) return Fail(std::string(bytes.status().message()));
  if (absl::Status s = WriteFile(args.out, *bytes); !s.ok()) return Fail(std::string(s.message()));
  const meshopt::TopologyReport topo = meshopt::AnalyzeTopology(*m);
  if (g.json) {
    Json j;
    j["out"] = args.out;
    j["vertices"] = m->vertices.size();
    j["faces"] = m->faces.size();
    j["manifold"] = topo.IsManifold();
    j["closed"] = topo.IsClosedManifold();
    j["decode_ms"] = ms;
    std::printf("%s\n", j.dump().c_str());
  } else {
    std::printf("wrote %s: %zu vertices, %zu faces (%s), decoded in %.1f ms\n", args.out.c_str(),
                m->vertices.size(), m->faces.size(),
                topo.IsManifold() ? (topo.boundary_edges ? "manifold with boundary" : "closed manifold")
                                  : "NOT manifold",
                ms);
  }
  return 0;
}

int RunStream(const Globals& g, const ProgressiveArgs& args) {
  if (absl::Status s = PrepareOutput(args.out); !s.ok()) return Fail(std::string(s.message()));
  absl::StatusOr<std::string> data = ReadFile(args.input);
  if (!data.ok()) return Fail(std::string(data.status().message()));
  v1::StreamProgressiveRequest req;
  if (Ext(args.input) == ".lbpm") {
    req.set_lbpm(std::move(*data));
  } else {
    req.mutable_mesh()->set_data(std::move(*data));
    req.mutable_mesh()->set_filename(fs::path(args.input).filename().string());
  }
  req.set_base_faces(args.base_faces);
  req.set_pace_ms(args.pace_ms);
  auto ctx = CallContext(g, kMeshSeconds);
  const auto start = Clock::now();
  auto reader = Stub(g)->StreamProgressive(ctx.get(), req);
  meshopt::ProgressiveDecoder decoder;
  v1::StreamProgressiveResponse msg;
  size_t level = 0, bytes = 0;
  bool all_manifold = true;
  while (reader->Read(&msg)) {
    if (msg.has_progress()) {
      if (!g.json) {
        std::fprintf(stderr, "encoding: %s %.0f%%\n", msg.progress().stage().c_str(),
                     100 * msg.progress().fraction());
      }
      continue;
    }
    bytes += msg.data().size();
    if (absl::Status s = decoder.Feed(msg.data()); !s.ok()) {
      ctx->TryCancel();
      return Fail(absl::StrCat("stream: ", s.message()));
    }
    const mesh::TriangleMesh m = decoder.Mesh();
    const meshopt::TopologyReport topo = meshopt::AnalyzeTopology(m);
    all_manifold = all_manifold && topo.IsManifold();
    if (g.json) {
      Json j;
      j["level"] = level;
      j["bytes"] = bytes;
      j["vertices"] = m.vertices.size();
      j["faces"] = m.faces.size();
      j["manifold"] = topo.IsManifold();
      j["ms"] = MsSince(start);
      if (msg.has_stats()) j["stats"] = StatsJson(msg.stats());
      std::printf("%s\n", j.dump().c_str());
    } else {
      std::printf("level %3zu: %9zu bytes  %8zu vertices  %8zu faces  %s  %8.1f ms\n", level, bytes,
                  m.vertices.size(), m.faces.size(), topo.IsManifold() ? "manifold" : "NOT manifold",
                  MsSince(start));
    }
    std::fflush(stdout);
    ++level;
  }
  const grpc::Status status = reader->Finish();
  if (!status.ok()) return Fail(status, "progressive stream");
  if (absl::Status s = decoder.Finish(); !s.ok()) return Fail(absl::StrCat("stream: ", s.message()));
  if (!args.out.empty()) {
    absl::StatusOr<std::string> out = meshopt::EncodeMesh(decoder.Mesh(), meshopt::FormatForPath(args.out));
    if (!out.ok()) return Fail(std::string(out.status().message()));
    if (absl::Status s = WriteFile(args.out, *out); !s.ok()) return Fail(std::string(s.message()));
  }
  if (!all_manifold) return Fail("a streamed level was not manifold");
  return 0;
}

}  // namespace

void AddReconstructCommands(CLI::App& app, Globals& globals, std::vector<Command>& commands) {
  // Each command's arguments live in a shared_ptr its run closure holds.
  auto rec_args = std::make_shared<ReconstructArgs>();
  auto* rec_cmd = app.add_subcommand(
      "reconstruct",
      "Merge range scans of one object (poses unknown) into one closed mesh on "
      "lightbone-reconstruct and print the report (per-scan pose and residual, pairs, "
      "timings). Inputs: scan directories (scans.json with depth PNGs + intrinsics, or every "
      "*.ply in it) and/or files (.ply point clouds, .png depth images with --intrinsics). "
      "The output (PLY unless --out ends in .off) can be given to `lightbone ingest`.");
  rec_cmd->add_option("inputs", rec_args->inputs, "Scan directories or files")->required();
  rec_cmd->add_option("--out", rec_args->out, "Output mesh file (.ply or .off)")->required();
  rec_cmd->add_option("--method", rec_args->method, "tsdf (default) or poisson")
      ->check(CLI::IsMember({"tsdf", "poisson"}));
  rec_cmd->add_option("--voxel", rec_args->voxel, "TSDF voxel edge in scan units (default: from the data)")
      ->check(CLI::NonNegativeNumber);
  rec_cmd->add_flag("--keep-holes", rec_args->keep_holes, "Do not close holes");
  rec_cmd->add_option("--simplify", rec_args->simplify, "Simplify the result to at most N faces");
  rec_cmd->add_option("--intrinsics", rec_args->intrinsics,
                      "fx,fy,cx,cy,width,height[,depth_scale] for depth PNGs given as files");
  commands.push_back({rec_cmd, [&globals, rec_args] { return RunReconstruct(globals, *rec_args); }});

  auto simp = std::make_shared<SimplifyArgs>();
  auto* simp_cmd = app.add_subcommand(
      "simplify",
      "Quadric-error (Garland-Heckbert) simplification on lightbone-reconstruct to a face "
      "count (--faces) and/or an error bound (--error, fraction of the bounding-box "
      "diagonal); topology is kept and boundaries stay where they are unless --free-boundary.");
  simp_cmd->add_option("mesh", simp->mesh, "Input mesh file")->required();
  simp_cmd->add_option("--faces", simp->faces, "Target face count");
  simp_cmd->add_option("--error", simp->error, "Error bound, fraction of the diagonal (e.g. 0.001)")
      ->check(CLI::Range(0.0, 1.0));
  simp_cmd->add_option("--out", simp->out, "Output mesh (.ply or .off)")->required();
  simp_cmd->add_flag("--free-boundary", simp->free_boundary, "Let boundary edges collapse");
  simp_cmd->add_option("--remesh", simp->remesh,
                       "Then remesh isotropically to this edge length (fraction of the diagonal)")
      ->check(CLI::Range(0.0, 1.0));
  commands.push_back({simp_cmd, [&globals, simp] { return RunSimplify(globals, *simp); }});

  auto* pm_cmd = app.add_subcommand(
      "progressive", "Progressive meshes (LBPM, docs/PROGRESSIVE.md): encode, decode, stream.");
  pm_cmd->require_subcommand(1);
  auto enc = std::make_shared<ProgressiveArgs>();
  auto* enc_cmd = pm_cmd->add_subcommand(
      "encode", "Encode a mesh (an oriented 2-manifold) as a progressive mesh on the service.");
  enc_cmd->add_option("mesh", enc->input, "Input mesh file")->required();
  enc_cmd->add_option("--out", enc->out, "Output .lbpm file")->required();
  enc_cmd->add_option("--base-faces", enc->base_faces, "Coarsest level's face count (default: minimal)");
  commands.push_back({enc_cmd, [&globals, enc] { return RunEncode(globals, *enc); }});

  auto dec = std::make_shared<ProgressiveArgs>();
  auto* dec_cmd = pm_cmd->add_subcommand(
      "decode", "Decode an .lbpm file here (no service), fully or up to --vertices.");
  dec_cmd->add_option("file", dec->input, "Input .lbpm file")->required();
  dec_cmd->add_option("--out", dec->out, "Output mesh (.ply or .off)")->required();
  dec_cmd->add_option("--vertices", dec->vertices, "Stop at this many vertices (default: all)");
  commands.push_back({dec_cmd, [&globals, dec] { return RunDecode(globals, *dec); }});

  auto str = std::make_shared<ProgressiveArgs>();
  auto* str_cmd = pm_cmd->add_subcommand(
      "stream",
      "Stream a mesh (encoded by the service) or an .lbpm file through StreamProgressive and "
      "decode it as it arrives, printing each level (bytes, vertices, faces, manifold).");
  str_cmd->add_option("input", str->input, "Mesh file or .lbpm file")->required();
  str_cmd->add_option("--out", str->out, "Also write the final mesh here");
  str_cmd->add_option("--base-faces", str->base_faces, "Coarsest level's face count (mesh input)");
  str_cmd->add_option("--pace-ms", str->pace_ms, "Server pause between refinements (ms, <= 1000)")
      ->check(CLI::Range(0, 1000));
  commands.push_back({str_cmd, [&globals, str] { return RunStream(globals, *str); }});
}

}  // namespace lightbone::cli
