// lightbone-bench-implicit: RBF fit time, accuracy and evaluation throughput per mesh and
// solver (dense = the paper's LU solve; pu = partition of unity).
//
//   lightbone-bench-implicit [--solver dense,pu] [--basis imq] [--lambda 1e-3] [--c 0]
//       [--subdivide K] [--threads T] [--grid 128] [--probes 300] [--png DIR] MESH...
//
// --png DIR writes the x, y and z mid cross-sections of every fit (sampling.h).
//
// MESH is a path or a name in data/cgal/meshes. --subdivide K splits every triangle into
// four K times (midpoint; 26k-vertex armadillo -> 104k vertices with K = 1) to reach 100k+
// vertices. Per fit it prints: constraints, blocks, wall and CPU seconds, |f| at the
// vertices (max, RMS), the sign accuracy on probes 0.5-3% of the frame away from the
// surface (truth by winding number), the distance of the zero level set (marching
// tetrahedra on a --grid^3 grid) to the mesh as % of the diagonal (mean, 95th pct, max,
// over up to 3000 of its vertices), and evaluation throughput (f+grad, points/s, wall);
// then, through CGAL AABB trees, the zero set -> mesh maximum over all zero-set vertices,
// mesh -> zero set mean / p95 / max over all mesh vertices, the symmetric Hausdorff
// distance (the larger maximum; vertex-sampled, so from below), the partition of unity's
// residual levels and its largest block. Partition-of-unity knobs for experiments:
// --coarse N, --overlap X, --min-points N, --max-points N, --level-ratio X; the coarse
// level's far-field sign check: --far-probes N (0 = off), --far-distance X, --far-margin X,
// --far-value X (the last column counts the constraints it added). --report-far PCT
// prints (to stderr) every 7th zero-set vertex farther than PCT % of the diagonal, in
// frame coordinates.
#include <chrono>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <map>
#include <random>
#include <string>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include "absl/strings/str_split.h"
#include "common/implicit/marching_cubes.h"
#include "common/implicit/rbf.h"
#include "common/implicit/sampling.h"
#include "common/mesh/mesh_io.h"
#include "tests/unit/implicit/geometry_util.h"

using namespace lightbone;
using namespace lightbone::implicit;
using Eigen::Vector3d;

namespace {

double Now() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}
double Cpu() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

mesh::TriangleMesh Subdivide(const mesh::TriangleMesh& m) {
  mesh::TriangleMesh out;
  out.vertices = m.vertices;
  std::map<std::pair<uint32_t, uint32_t>, uint32_t> mid;
  auto midpoint = [&](uint32_t a, uint32_t b) {
    auto key = std::minmax(a, b);
    auto it = mid.find(key);
    if (it != mid.end()) return it->second;
    mesh::Vec3 p;
    for (int k = 0; k < 3; ++k) p[k] = 0.5f * (m.vertices[a][k] + m.vertices[b][k]);
    const uint32_t id = static_cast<uint32_t>(out.vertices.size());
    out.vertices.push_back(p);
    mid.emplace(key, id);
    return id;
  };
  for (const auto& f : m.faces) {
    const uint32_t ab = midpoint(f[0], f[1]), bc = midpoint(f[1], f[2]), ca = midpoint(f[2], f[0]);
    out.faces.push_back({f[0], ab, ca});
    out.faces.push_back({f[1], bc, ab});
    out.faces.push_back({f[2], ca, bc});
    out.faces.push_back({ab, bc, ca});
  }
  return out;
}

// Distances from points to a triangle mesh (CGAL AABB tree; exact point-triangle distance).
class MeshDistance {
 public:
  explicit MeshDistance(const mesh::TriangleMesh& m) {
    for (const auto& f : m.faces) {
      const auto& a = m.vertices[f[0]];
      const auto& b = m.vertices[f[1]];
      const auto& c = m.vertices[f[2]];
      Triangle t(Point(a[0], a[1], a[2]), Point(b[0], b[1], b[2]), Point(c[0], c[1], c[2]));
      if (!t.is_degenerate()) tris_.push_back(t);
    }
    tree_.insert(tris_.begin(), tris_.end());
    tree_.accelerate_distance_queries();
  }
  bool empty() const { return tris_.empty(); }
  double operator()(const Vector3d& p) const {
    return std::sqrt(tree_.squared_distance(Point(p.x(), p.y(), p.z())));
  }

 private:
  using K = CGAL::Simple_cartesian<double>;
  using Point = K::Point_3;
  using Triangle = K::Triangle_3;
  using Primitive = CGAL::AABB_triangle_primitive<K, std::vector<Triangle>::const_iterator>;
  std::vector<Triangle> tris_;
  CGAL::AABB_tree<CGAL::AABB_traits<K, Primitive>> tree_;
};

double Percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[static_cast<size_t>(q * (v.size() - 1))];
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> solvers = {"dense", "pu"};
  RbfOptions base;
  int subdivide = 0, grid_res = 128, probes_n = 300;
  std::vector<std::string> meshes;
  std::string png_dir;
  double report_far = -1;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--solver") solvers = absl::StrSplit(next(), ',');
    else if (a == "--basis") base.basis = *ParseRbfBasis(next());
    else if (a == "--lambda") base.lambda = std::stod(next());
    else if (a == "--c") base.control_radius = std::stod(next());
    else if (a == "--subdivide") subdivide = std::stoi(next());
    else if (a == "--threads") base.threads = std::stoi(next());
    else if (a == "--grid") grid_res = std::stoi(next());
    else if (a == "--probes") probes_n = std::stoi(next());
    else if (a == "--png") png_dir = next();
    else if (a == "--max-vertices") base.max_vertices = std::stoul(next());
    else if (a == "--coarse") base.pu_coarse_vertices = std::stoul(next());
    else if (a == "--max-dense") base.max_dense_constraints = std::stoul(next());
    else if (a == "--overlap") base.pu_overlap = std::stod(next());
    else if (a == "--min-points") base.pu_min_points = std::stoi(next());
    else if (a == "--max-points") base.pu_max_points = std::stoi(next());
    else if (a == "--level-ratio") base.pu_level_ratio = std::stod(next());
    else if (a == "--far-probes") base.pu_far_probes = std::stoi(next());
    else if (a == "--far-distance") base.pu_far_distance = std::stod(next());
    else if (a == "--far-margin") base.pu_far_margin = std::stod(next());
    else if (a == "--far-value") base.pu_far_value = std::stod(next());
    else if (a == "--report-far") report_far = std::stod(next());
    else meshes.push_back(a);
  }
  std::printf("mesh\tvertices\tsolver\tconstraints\tblocks\tfit_wall_s\tfit_cpu_s\tmax|f|\trms|f|\t"
              "sign_ok\tzero_set_mean%%\tzero_set_p95%%\tzero_set_max%%\teval_pts_per_s\t"
              "zero_set_all_max%%\tmesh_to_zs_mean%%\tmesh_to_zs_p95%%\tmesh_to_zs_max%%\t"
              "hausdorff%%\tlevels\tmax_block\tfar_constraints\n");
  for (const std::string& name : meshes) {
    std::string path = name;
    if (name.find('/') == std::string::npos)
      path = std::string(LIGHTBONE_SOURCE_DIR) + "/data/cgal/meshes/" + name;
    auto loaded = mesh::LoadMeshFile(path);
    if (!loaded.ok()) {
      std::fprintf(stderr, "%s: %s\n", name.c_str(), loaded.status().ToString().c_str());
      continue;
    }
    mesh::TriangleMesh m = *loaded;
    for (int k = 0; k < subdivide; ++k) m = Subdivide(m);
    const double diag = testing_util::Diagonal(m);
    const MeshDistance to_mesh(m);
    // Probes for the sign test (fixed seed).
    const mesh::Bounds b = mesh::ComputeBounds(m);
    const double half = 0.5 * std::max({b.max[0] - b.min[0], b.max[1] - b.min[1], b.max[2] - b.min[2]});
    std::mt19937 rng(7);
    std::uniform_real_distribution<double> u(0, 1);
    std::vector<std::pair<Vector3d, bool>> probes;
    // Probes: vertices pushed 0.5-3% of the half extent along +-(area-weighted normal),
    // kept when they are really that far from the surface; truth by winding number.
    std::vector<Vector3d> vn(m.vertices.size(), Vector3d::Zero());
    for (const auto& f : m.faces) {
      const Vector3d n = (testing_util::V(m, f[1]) - testing_util::V(m, f[0]))
                             .cross(testing_util::V(m, f[2]) - testing_util::V(m, f[0]));
      for (uint32_t v : f) vn[v] += n;
    }
    std::uniform_int_distribution<size_t> pick(0, m.vertices.size() - 1);
    for (int t = 0; static_cast<int>(probes.size()) < probes_n && t < probes_n * 20; ++t) {
      const size_t v = pick(rng);
      if (vn[v].norm() == 0) continue;
      const double off = (0.005 + 0.025 * u(rng)) * half * (u(rng) < 0.5 ? -1 : 1);
      const Vector3d p = testing_util::V(m, static_cast<uint32_t>(v)) + off * vn[v].normalized();
      if (testing_util::DistanceToMesh(m, p) < 0.005 * half) continue;
      probes.push_back({p, testing_util::WindingNumber(m, p) > 0.5});
    }
    for (const std::string& solver_name : solvers) {
      RbfOptions o = base;
      o.solver = *ParseRbfSolver(solver_name);
      auto fit = FitRbf(m, o);
      if (!fit.ok()) {
        std::printf("%s\t%zu\t%s\t-\t-\t-\t-\t%s\n", name.c_str(), m.vertices.size(),
                    solver_name.c_str(), fit.status().ToString().c_str());
        continue;
      }
      const RbfFitStats& st = fit->stats();
      int ok = 0;
      for (const auto& [p, inside] : probes) ok += (fit->Value(p) > 0) == inside;
      // Zero level set vs the mesh.
      GridOptions g;
      g.resolution = grid_res;
      auto grid = SampleImplicit(*fit, g);
      // Zero set -> mesh: every zero-set vertex (the table's mean / p95 / max keep the
      // historical subset of up to 3000 of them); mesh -> zero set: every mesh vertex.
      // Symmetric Hausdorff (vertex-sampled) = the larger of the two maxima.
      std::vector<double> dist;
      double zs_all_max = -1, mesh_zs_max = -1, mesh_zs_mean = -1, mesh_zs_p95 = -1;
      if (grid.ok()) {
        auto iso = ExtractIsosurface(*grid, 0.0);
        if (iso.ok() && !iso->vertices.empty()) {
          const size_t stride = std::max<size_t>(1, iso->vertices.size() / 3000);
          zs_all_max = 0;
          for (size_t i = 0; i < iso->vertices.size(); ++i) {
            const double d = 100 * to_mesh(testing_util::V(*iso, static_cast<uint32_t>(i))) / diag;
            zs_all_max = std::max(zs_all_max, d);
            if (report_far >= 0 && d > report_far && i % 7 == 0) {
              const Vector3d w = testing_util::V(*iso, static_cast<uint32_t>(i));
              const Vector3d q = fit->frame().ToFrame(w);
              std::fprintf(stderr, "far %s %.3f%% frame (%.3f %.3f %.3f)\n", name.c_str(), d,
                           q.x(), q.y(), q.z());
            }
            if (i % stride == 0) dist.push_back(d);
          }
          MeshDistance to_zero_set(*iso);
          if (!to_zero_set.empty()) {
            std::vector<double> back;
            back.reserve(m.vertices.size());
            for (size_t v = 0; v < m.vertices.size(); ++v)
              back.push_back(100 * to_zero_set(testing_util::V(m, static_cast<uint32_t>(v))) / diag);
            mesh_zs_mean = 0;
            for (double d : back) mesh_zs_mean += d;
            mesh_zs_mean /= std::max<size_t>(back.size(), 1);
            mesh_zs_p95 = Percentile(back, 0.95);
            mesh_zs_max = Percentile(back, 1.0);
          }
        }
      }
      double mean = 0;
      for (double d : dist) mean += d;
      mean /= std::max<size_t>(dist.size(), 1);
      // Throughput: 100k points in the box, f and gradient, all threads.
      std::vector<Vector3d> pts(100000);
      for (auto& p : pts)
        for (int a = 0; a < 3; ++a) p[a] = b.min[a] + u(rng) * (b.max[a] - b.min[a]);
      std::vector<double> f;
      std::vector<Vector3d> gr;
      const double t0 = Now();
      fit->Evaluate(pts, &f, &gr);
      const double eval = Now() - t0;
      std::printf("%s\t%zu\t%s\t%zu\t%zu\t%.2f\t%.2f\t%.4f\t%.4f\t%d/%zu\t%.3f\t%.3f\t%.3f\t%.0f"
                  "\t%.3f\t%.3f\t%.3f\t%.3f\t%.3f\t%zu\t%zu\t%zu\n",
                  name.c_str(), m.vertices.size(), RbfSolverName(st.solver), st.constraints,
                  st.blocks, st.fit_seconds, st.fit_cpu_seconds, st.max_abs_surface_value,
                  st.rms_surface_value, ok, probes.size(), mean, Percentile(dist, 0.95),
                  Percentile(dist, 1.0), pts.size() / eval, zs_all_max, mesh_zs_mean,
                  mesh_zs_p95, mesh_zs_max, std::max(zs_all_max, mesh_zs_max), st.levels,
                  st.max_block_size, st.far_constraints);
      std::fflush(stdout);
      if (!png_dir.empty()) {
        for (int axis = 0; axis < 3; ++axis) {
          CrossSectionOptions cs;
          cs.axis = axis;
          cs.size = 384;
          auto png = RenderCrossSectionPng(*fit, cs);
          if (!png.ok()) continue;
          const std::string base = name.substr(name.find_last_of('/') + 1);
          FILE* out = std::fopen((png_dir + "/" + base + "." + solver_name + ".axis" +
                                  std::to_string(axis) + ".png").c_str(), "wb");
          if (out) {
            std::fwrite(png->data(), 1, png->size(), out);
            std::fclose(out);
          }
        }
      }
    }
  }
  return 0;
}
