// The `lightbone` commands of the shape service (lightbone-shape): implicit, skeleton,
// curvature, silhouette, prongs. See docs/SHAPE.md.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <string>
#include <vector>

#include "CLI/CLI.hpp"
#include "absl/strings/numbers.h"
#include "absl/strings/str_cat.h"
#include "absl/strings/str_format.h"
#include "absl/strings/str_split.h"
#include "clients/cli/client_common.h"
#include "lightbone/v1/shape.grpc.pb.h"
#include "nlohmann/json.hpp"

namespace lightbone::cli {
namespace {

namespace fs = std::filesystem;

std::unique_ptr<v1::ShapeService::Stub> ShapeStub(const Globals& globals) {
  return v1::ShapeService::NewStub(Channel(ServiceAddress(globals, globals.shape, kShapePortOffset)));
}

absl::Status ReadMesh(const std::string& path, v1::MeshFile* out) {
  auto data = ReadFile(path);
  if (!data.ok()) return data.status();
  out->set_data(std::move(*data));
  out->set_filename(fs::path(path).filename().string());
  return absl::OkStatus();
}

std::string Stem(const std::string& path) { return fs::path(path).stem().string(); }

absl::Status EnsureDir(const std::string& dir) {
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) return absl::InvalidArgumentError(absl::StrCat("cannot create ", dir, ": ", ec.message()));
  return absl::OkStatus();
}

// Progress lines on stderr (not with --json): one per stage change or every 10 %.
class ProgressPrinter {
 public:
  explicit ProgressPrinter(bool enabled) : enabled_(enabled) {}
  void Show(const v1::Progress& p) {
    if (!enabled_) return;
    const int decile = static_cast<int>(p.fraction() * 10);
    if (p.stage() == stage_ && decile == decile_) return;
    stage_ = p.stage();
    decile_ = decile;
    std::fprintf(stderr, "  %3.0f%% %s\n", 100 * p.fraction(), p.stage().c_str());
  }

 private:
  bool enabled_;
  std::string stage_;
  int decile_ = -1;
};

// Reads a streaming call of progress events and one result (FitImplicitStream,
// ExtractSkeletonStream): progress goes to stderr, the result into *result. Exit code 0,
// or 1 after printing why (the call failed, or ended without a result).
template <typename Event, typename Result>
int ReadProgressStream(grpc::ClientReaderInterface<Event>* reader, bool show_progress,
                       const char* what, Result* result) {
  ProgressPrinter printer(show_progress);
  Event event;
  bool have_result = false;
  while (reader->Read(&event)) {
    if (event.has_progress()) printer.Show(event.progress());
    if (event.has_result()) {
      *result = event.result();
      have_result = true;
    }
  }
  const grpc::Status status = reader->Finish();
  if (!status.ok()) return Fail(status, what);
  if (!have_result) return Fail(absl::StrCat(what, ": the service sent no result"));
  return 0;
}

// ------------------------------------------------------------------ implicit

struct ImplicitArgs {
  std::string mesh;
  std::string basis = "imq";
  double c = 0;
  double lambda = std::numeric_limits<double>::quiet_NaN();  // NaN: the service default
  std::string solver = "auto";
  std::string levels = "0";
  int grid = 96;
  int size = 384;
  std::string out;
};

absl::Status FillRbf(const std::string& basis, double c, double lambda, const std::string& solver,
                     v1::RbfParams* p) {
  if (basis == "tps") p->set_basis(v1::RBF_BASIS_THIN_PLATE);
  else if (basis == "gaussian") p->set_basis(v1::RBF_BASIS_GAUSSIAN);
  else if (basis == "imq") p->set_basis(v1::RBF_BASIS_INVERSE_MULTIQUADRIC);
  else return absl::InvalidArgumentError("--basis must be tps, gaussian or imq");
  if (solver == "auto") p->set_solver(v1::RBF_SOLVER_AUTO);
  else if (solver == "dense") p->set_solver(v1::RBF_SOLVER_DENSE);
  else if (solver == "pu" || solver == "scalable") p->set_solver(v1::RBF_SOLVER_PARTITION_OF_UNITY);
  else return absl::InvalidArgumentError("--solver must be auto, dense or pu");
  p->set_control_radius(c);
  if (!std::isnan(lambda)) p->set_lambda(lambda);  // the service checks the range
  return absl::OkStatus();
}

nlohmann::ordered_json StatsJson(const v1::FitStats& s) {
  nlohmann::ordered_json j;
  j["solver"] = s.solver();
  j["vertices_used"] = s.vertices_used();
  j["constraints"] = s.constraints();
  j["blocks"] = s.blocks();
  j["control_radius"] = s.control_radius();
  j["max_abs_surface_value"] = s.max_abs_surface_value();
  j["rms_surface_value"] = s.rms_surface_value();
  j["mean_normal_value"] = s.mean_normal_value();
  j["fit_seconds"] = s.fit_seconds();
  j["fit_cpu_seconds"] = s.fit_cpu_seconds();
  return j;
}

int RunImplicit(const Globals& globals, const ImplicitArgs& args) {
  v1::FitImplicitRequest request;
  if (absl::Status s = ReadMesh(args.mesh, request.mutable_mesh()); !s.ok())
    return Fail(std::string(s.message()));
  if (absl::Status s = FillRbf(args.basis, args.c, args.lambda, args.solver, request.mutable_rbf());
      !s.ok())
    return Fail(std::string(s.message()));
  if (!args.out.empty()) {
    for (absl::string_view part : absl::StrSplit(args.levels, ',', absl::SkipEmpty())) {
      double level;
      if (!absl::SimpleAtod(part, &level)) return Fail(absl::StrCat("--levels: bad number '", part, "'"));
      request.add_mesh_levels(level);
    }
    request.set_cross_section_size(args.size);
  }
  request.set_grid_resolution(args.grid);
  if (!args.out.empty()) {  // the folder before the long call, so no result is lost to it
    if (absl::Status s = EnsureDir(args.out); !s.ok()) return Fail(std::string(s.message()));
  }
  auto stub = ShapeStub(globals);
  auto ctx = CallContext(globals, 600);
  auto reader = stub->FitImplicitStream(ctx.get(), request);
  v1::FitImplicitResponse response;
  if (int rc = ReadProgressStream(reader.get(), !globals.json, "implicit", &response); rc != 0) return rc;
  std::vector<std::string> written;
  if (!args.out.empty()) {
    for (const auto& m : response.meshes()) {
      const std::string path =
          (fs::path(args.out) / absl::StrFormat("%s.level_%g.off", Stem(args.mesh), m.level())).string();
      if (absl::Status s = WriteFile(path, m.off()); !s.ok()) return Fail(std::string(s.message()));
      written.push_back(path);
    }
    const char* axis_name[3] = {"x", "y", "z"};
    for (const auto& cs : response.cross_sections()) {
      const std::string path = (fs::path(args.out) / absl::StrFormat("%s.section_%s.png", Stem(args.mesh),
                                                                      axis_name[cs.axis() % 3]))
                                   .string();
      if (absl::Status s = WriteFile(path, cs.png()); !s.ok()) return Fail(std::string(s.message()));
      written.push_back(path);
    }
  }
  if (globals.json) {
    nlohmann::ordered_json j;
    j["mesh"] = args.mesh;
    j["stats"] = StatsJson(response.stats());
    nlohmann::ordered_json levels = nlohmann::ordered_json::array();
    for (const auto& m : response.meshes()) {
      levels.push_back({{"level", m.level()},
                        {"vertices", m.vertex_count()},
                        {"faces", m.face_count()},
                        {"closed_manifold", m.closed_manifold()},
                        {"euler_characteristic", m.euler_characteristic()},
                        {"components", m.components()}});
    }
    j["level_sets"] = levels;
    j["files"] = written;
    std::cout << j.dump(2) << "\n";
  } else {
    const v1::FitStats& s = response.stats();
    std::cout << absl::StrFormat(
        "%s: %s solver, %d constraints (%d centres), %d blocks, c = %g\n"
        "  fit %.2f s wall, %.2f s CPU; |f| at the vertices: max %.4f, RMS %.4f; mean f at "
        "the normal constraints %.3f\n",
        args.mesh, s.solver(), s.constraints(), s.vertices_used(), s.blocks(), s.control_radius(),
        s.fit_seconds(), s.fit_cpu_seconds(), s.max_abs_surface_value(), s.rms_surface_value(),
        s.mean_normal_value());
    for (const auto& m : response.meshes()) {
      std::cout << absl::StrFormat("  level %g: %d vertices, %d faces, %s, Euler characteristic %d, %d component(s)\n",
                                   m.level(), m.vertex_count(), m.face_count(),
                                   m.closed_manifold() ? "closed manifold" : "open", m.euler_characteristic(),
                                   m.components());
    }
    for (const auto& w : written) std::cout << "  wrote " << w << "\n";
  }
  return 0;
}

// ------------------------------------------------------------------ skeleton

struct SkeletonArgs {
  std::string mesh;
  std::string method = "rbf";
  std::string out;
  double w1 = 0, w2 = 0;
  int png_size = 512;
  bool skip_quality = false;
};

int RunSkeleton(const Globals& globals, const SkeletonArgs& args) {
  v1::ExtractSkeletonRequest request;
  if (absl::Status s = ReadMesh(args.mesh, request.mutable_mesh()); !s.ok())
    return Fail(std::string(s.message()));
  if (args.method == "rbf") request.set_method(v1::SKELETON_METHOD_RBF);
  else if (args.method == "dcg") request.set_method(v1::SKELETON_METHOD_DCG);
  else return Fail("--method must be rbf or dcg");
  request.set_w1(args.w1);
  request.set_w2(args.w2);
  request.set_png_size(args.png_size);
  request.set_skip_quality(args.skip_quality);
  if (!args.out.empty()) {  // the folder before the long call, so no result is lost to it
    if (absl::Status s = EnsureDir(args.out); !s.ok()) return Fail(std::string(s.message()));
  }
  auto stub = ShapeStub(globals);
  auto ctx = CallContext(globals, 900);
  auto reader = stub->ExtractSkeletonStream(ctx.get(), request);
  v1::ExtractSkeletonResponse response;
  if (int rc = ReadProgressStream(reader.get(), !globals.json, "skeleton", &response); rc != 0) return rc;
  std::vector<std::string> written;
  if (!args.out.empty()) {
    const std::string base = (fs::path(args.out) / (Stem(args.mesh) + "." + response.method())).string();
    const std::pair<std::string, const std::string*> files[] = {
        {base + ".json", &response.json()},
        {base + ".ma", &response.maya_ascii()},
        {base + ".obj", &response.obj()},
        {base + ".png", &response.png()}};
    for (const auto& [path, data] : files) {
      if (absl::Status s = WriteFile(path, *data); !s.ok()) return Fail(std::string(s.message()));
      written.push_back(path);
    }
  }
  const v1::SkeletonQuality& q = response.quality();
  if (globals.json) {
    nlohmann::ordered_json j;
    j["mesh"] = args.mesh;
    j["method"] = response.method();
    j["nodes"] = response.node_count();
    j["edges"] = response.edge_count();
    j["seconds"] = response.seconds();
    if (!response.implicit_solver().empty()) {
      j["implicit_solver"] = response.implicit_solver();
      j["pu_fallback"] = response.pu_fallback();
    }
    if (response.has_quality()) {
      j["quality"] = {{"appendix_b_rms", q.appendix_b_rms()},
                      {"appendix_b_median", q.appendix_b_median()},
                      {"appendix_b_p95", q.appendix_b_p95()},
                      {"inside_fraction", q.inside_fraction()},
                      {"max_outside_distance", q.max_outside_distance()},
                      {"cycles", q.cycles()},
                      {"genus", q.genus()},
                      {"end_points", q.end_points()},
                      {"joints", q.joints()},
                      {"connections", q.connections()}};
    }
    j["files"] = written;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << absl::StrFormat("%s: %s skeleton, %d nodes, %d edges, %.2f s\n", args.mesh,
                                 response.method(), response.node_count(), response.edge_count(),
                                 response.seconds());
    if (response.pu_fallback()) {
      std::cout << "  fit: partition of unity (the dense fit could not reproduce the surface: "
                   "walls thinner than its normal offset)\n";
    }
    if (response.has_quality()) {
      std::cout << absl::StrFormat(
          "  Appendix B error: RMS %.2f%%, median %.2f%%, p95 %.2f%%\n"
          "  inside: %.1f%% of the samples (farthest outside %.2f%% of the diagonal)\n"
          "  cycles %d, mesh genus %d; %d end points, %d joints, %d connection points\n",
          100 * q.appendix_b_rms(), 100 * q.appendix_b_median(), 100 * q.appendix_b_p95(),
          100 * q.inside_fraction(), 100 * q.max_outside_distance(), q.cycles(), q.genus(),
          q.end_points(), q.joints(), q.connections());
    }
    for (const auto& w : written) std::cout << "  wrote " << w << "\n";
  }
  return 0;
}

// ------------------------------------------------------------------ curvature, silhouette, prongs

struct CurvatureArgs {
  std::string mesh;
  std::string out;
  int smoothing = 0;
};

int RunCurvature(const Globals& globals, const CurvatureArgs& args) {
  v1::CurvatureRequest request;
  if (absl::Status s = ReadMesh(args.mesh, request.mutable_mesh()); !s.ok())
    return Fail(std::string(s.message()));
  request.set_smoothing_passes(static_cast<uint32_t>(std::max(0, args.smoothing)));
  v1::CurvatureResponse response;
  if (absl::Status s = PrepareOutput(args.out); !s.ok()) return Fail(std::string(s.message()));
  auto ctx = CallContext(globals, 120);
  const grpc::Status status = ShapeStub(globals)->Curvature(ctx.get(), request, &response);
  if (!status.ok()) return Fail(status, "curvature");
  if (!args.out.empty()) {
    std::string tsv = "vertex\tmean\tgaussian\tk1\tk2\tdir1_x\tdir1_y\tdir1_z\tdir2_x\tdir2_y\tdir2_z\n";
    for (int i = 0; i < response.mean_size(); ++i) {
      absl::StrAppendFormat(&tsv, "%d\t%.6g\t%.6g\t%.6g\t%.6g\t%.5f\t%.5f\t%.5f\t%.5f\t%.5f\t%.5f\n", i,
                            response.mean(i), response.gaussian(i), response.k1(i), response.k2(i),
                            response.dir1(3 * i), response.dir1(3 * i + 1), response.dir1(3 * i + 2),
                            response.dir2(3 * i), response.dir2(3 * i + 1), response.dir2(3 * i + 2));
    }
    if (absl::Status s = WriteFile(args.out, tsv); !s.ok()) return Fail(std::string(s.message()));
  }
  if (globals.json) {
    nlohmann::ordered_json j;
    j["mesh"] = args.mesh;
    j["vertices"] = response.mean_size();
    j["mean_abs_mean_curvature"] = response.mean_abs_mean();
    j["mean_gaussian_curvature"] = response.mean_gaussian();
    if (!args.out.empty()) j["file"] = args.out;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << absl::StrFormat("%s: %d vertices; mean |H| %.4g, mean K %.4g (1/mesh units)\n", args.mesh,
                                 response.mean_size(), response.mean_abs_mean(), response.mean_gaussian());
    if (!args.out.empty()) std::cout << "  wrote " << args.out << "\n";
  }
  return 0;
}

struct SilhouetteArgs {
  std::string mesh;
  std::string view = "0,0,-1";
  std::string out;
  int size = 512;
};

int RunSilhouette(const Globals& globals, const SilhouetteArgs& args) {
  v1::SilhouetteRequest request;
  if (absl::Status s = ReadMesh(args.mesh, request.mutable_mesh()); !s.ok())
    return Fail(std::string(s.message()));
  std::vector<std::string> parts = absl::StrSplit(args.view, ',');
  double v[3];
  if (parts.size() != 3 || !absl::SimpleAtod(parts[0], &v[0]) || !absl::SimpleAtod(parts[1], &v[1]) ||
      !absl::SimpleAtod(parts[2], &v[2]))
    return Fail("--view must be x,y,z");
  request.set_view_x(v[0]);
  request.set_view_y(v[1]);
  request.set_view_z(v[2]);
  request.set_size(args.size);
  v1::SilhouetteResponse response;
  if (absl::Status s = PrepareOutput(args.out); !s.ok()) return Fail(std::string(s.message()));
  auto ctx = CallContext(globals, 120);
  const grpc::Status status = ShapeStub(globals)->Silhouette(ctx.get(), request, &response);
  if (!status.ok()) return Fail(status, "silhouette");
  if (!args.out.empty()) {
    if (absl::Status s = WriteFile(args.out, response.png()); !s.ok()) return Fail(std::string(s.message()));
  }
  if (globals.json) {
    nlohmann::ordered_json j;
    j["mesh"] = args.mesh;
    j["silhouette_edges"] = response.edges_size() / 2;
    j["boundary_edges"] = response.boundary_edges();
    if (!args.out.empty()) j["file"] = args.out;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << absl::StrFormat("%s: %d silhouette edges (%d on the boundary) seen along %s\n", args.mesh,
                                 response.edges_size() / 2, response.boundary_edges(), args.view);
    if (!args.out.empty()) std::cout << "  wrote " << args.out << "\n";
  }
  return 0;
}

struct ProngsArgs {
  std::string mesh;
  double smoothness = 0;
};

int RunProngs(const Globals& globals, const ProngsArgs& args) {
  v1::ProngsRequest request;
  if (absl::Status s = ReadMesh(args.mesh, request.mutable_mesh()); !s.ok())
    return Fail(std::string(s.message()));
  request.set_smoothness_ratio(args.smoothness);
  v1::ProngsResponse response;
  auto ctx = CallContext(globals, 300);
  const grpc::Status status = ShapeStub(globals)->Prongs(ctx.get(), request, &response);
  if (!status.ok()) return Fail(status, "prongs");
  if (globals.json) {
    nlohmann::ordered_json j;
    j["mesh"] = args.mesh;
    nlohmann::ordered_json list = nlohmann::ordered_json::array();
    for (const auto& p : response.prongs()) {
      list.push_back({{"tip", p.tip()},
                      {"tip_position", std::vector<double>(p.tip_position().begin(), p.tip_position().end())},
                      {"vertices", p.vertices_size()},
                      {"peak", p.peak()},
                      {"valley", p.valley()}});
    }
    j["prongs"] = list;
    std::cout << j.dump(2) << "\n";
  } else {
    std::cout << absl::StrFormat("%s: %d prongs\n", args.mesh, response.prongs_size());
    for (const auto& p : response.prongs()) {
      std::cout << absl::StrFormat("  tip %d at (%.4g, %.4g, %.4g): %d vertices, peak %.3f, valley %.3f\n",
                                   p.tip(), p.tip_position(0), p.tip_position(1), p.tip_position(2),
                                   p.vertices_size(), p.peak(), p.valley());
    }
  }
  return 0;
}

}  // namespace

void AddShapeCommands(CLI::App& app, Globals& globals, std::vector<Command>& commands) {
  auto implicit_args = std::make_shared<ImplicitArgs>();
  auto* implicit = app.add_subcommand(
      "implicit", "Fit the RBF implicit surface of a mesh (lightbone-shape); print the fit "
                  "statistics, write level-set meshes and cross-section PNGs with --out.");
  implicit->add_option("mesh", implicit_args->mesh, "Mesh file")->required();
  implicit->add_option("--basis", implicit_args->basis, "tps | gaussian | imq (default imq)");
  implicit->add_option("--c", implicit_args->c, "Control radius in the 2x2x2 frame (0 = auto)");
  implicit->add_option("--lambda", implicit_args->lambda, "Regularization (default 1e-4; 0 interpolates)");
  implicit->add_option("--solver", implicit_args->solver, "auto | dense | pu (partition of unity)");
  implicit->add_option("--levels", implicit_args->levels, "Level sets to extract with --out, comma-separated (default 0)");
  implicit->add_option("--grid", implicit_args->grid, "Grid samples per axis for the level sets (default 96)");
  implicit->add_option("--size", implicit_args->size, "Cross-section image size (default 384)");
  implicit->add_option("--out", implicit_args->out, "Directory for <mesh>.level_<L>.off and <mesh>.section_{x,y,z}.png");
  commands.push_back({implicit, [&globals, implicit_args] { return RunImplicit(globals, *implicit_args); }});

  auto skeleton_args = std::make_shared<SkeletonArgs>();
  auto* skeleton = app.add_subcommand(
      "skeleton", "Extract a mesh's skeleton (lightbone-shape); print its quality measures, "
                  "write <mesh>.<method>.{json,ma,obj,png} with --out.");
  skeleton->add_option("mesh", skeleton_args->mesh, "Mesh file")->required();
  skeleton->add_option("--method", skeleton_args->method, "rbf | dcg (default rbf)");
  skeleton->add_option("--out", skeleton_args->out, "Output directory");
  skeleton->add_option("--w1", skeleton_args->w1, "RBF snake weight w1 (external; 0 = default)");
  skeleton->add_option("--w2", skeleton_args->w2, "RBF snake weight w2 (internal; 0 = default)");
  skeleton->add_option("--png-size", skeleton_args->png_size, "PNG height in pixels (default 512)");
  skeleton->add_flag("--skip-quality", skeleton_args->skip_quality, "Do not compute the quality measures");
  commands.push_back({skeleton, [&globals, skeleton_args] { return RunSkeleton(globals, *skeleton_args); }});

  auto curvature_args = std::make_shared<CurvatureArgs>();
  auto* curvature = app.add_subcommand("curvature", "Per-vertex mean, Gaussian and principal curvatures.");
  curvature->add_option("mesh", curvature_args->mesh, "Mesh file")->required();
  curvature->add_option("--out", curvature_args->out, "Write a per-vertex TSV here");
  curvature->add_option("--smoothing", curvature_args->smoothing, "One-ring smoothing passes (default 0)");
  commands.push_back({curvature, [&globals, curvature_args] { return RunCurvature(globals, *curvature_args); }});

  auto silhouette_args = std::make_shared<SilhouetteArgs>();
  auto* silhouette = app.add_subcommand("silhouette", "View-dependent silhouette edges and their image.");
  silhouette->add_option("mesh", silhouette_args->mesh, "Mesh file")->required();
  silhouette->add_option("--view", silhouette_args->view, "View direction x,y,z (default 0,0,-1)");
  silhouette->add_option("--out", silhouette_args->out, "Write the PNG here");
  silhouette->add_option("--size", silhouette_args->size, "Image size (default 512)");
  commands.push_back({silhouette, [&globals, silhouette_args] { return RunSilhouette(globals, *silhouette_args); }});

  auto prongs_args = std::make_shared<ProngsArgs>();
  auto* prongs = app.add_subcommand("prongs", "Prong features (geodesic scale function + watershed).");
  prongs->add_option("mesh", prongs_args->mesh, "Mesh file")->required();
  prongs->add_option("--smoothness", prongs_args->smoothness, "Smoothness ratio (0 = 0.85)");
  commands.push_back({prongs, [&globals, prongs_args] { return RunProngs(globals, *prongs_args); }});
}

}  // namespace lightbone::cli
