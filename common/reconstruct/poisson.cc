// File: poisson.cc
//
// Poisson surface reconstruction (Kazhdan, Bolitho, Hoppe 2006): CGAL's implicit function
// (Delaunay refinement of the input points, the Poisson equation solved with Eigen's
// conjugate gradient, shifted so the median at the input points is 0, negative inside),
// then its zero set on a regular grid by common/implicit's marching tetrahedra.
//
// Why not CGAL's surface mesher: it spent 2.3-3.7 s on the armadillo (mostly point location
// in the refined triangulation, from random seeds), gave a different mesh from run to run,
// and its 0.25-spacing distance bound alone cost about 0.015 % of the diagonal in Chamfer.
// The grid samples the function only in a band around the input points, visited in index
// order so that each point location walks from the previous sample's cell, and the band
// grows wherever the zero set reaches its edge, so the extracted surface is closed.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Eigen_solver_traits.h>
#include <CGAL/Poisson_reconstruction_function.h>
#include <CGAL/property_map.h>

#include "absl/strings/str_cat.h"
#include "common/implicit/marching_cubes.h"
#include "common/reconstruct/mesh_tools.h"

namespace lightbone::reconstruct {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point = K::Point_3;
using Vector = K::Vector_3;
using Pwn = std::pair<Point, Vector>;
using PoissonFunction = CGAL::Poisson_reconstruction_function<K>;

// The band's cubes (indexed by their lowest corner) and samples on one dense grid.
class Band {
 public:
  Band(implicit::ScalarGrid* grid, const PoissonFunction* f) : g_(*grid), f_(*f) {
    const size_t nx = g_.dims[0], nxy = nx * g_.dims[1];
    const size_t off[8] = {0, 1, nx, nx + 1, nxy, nxy + 1, nxy + nx, nxy + nx + 1};
    std::copy(off, off + 8, corner_);
    g_.values.assign(nxy * g_.dims[2], 0.f);
    g_.known.assign(g_.values.size(), 0);
    requested_.assign(g_.values.size(), 0);
    complete_.assign(g_.values.size(), 0);
  }

  // Requests the cube with lowest corner (x, y, z) unless already requested.
  void Request(int x, int y, int z) {
    const size_t c = g_.Index(x, y, z);
    if (requested_[c]) return;
    requested_[c] = 1;
    pending_.push_back(c);
  }

  // Evaluates the corners of the pending cubes (see Evaluate); then examines every cube
  // that has become complete. A face of a complete cube whose corners lie on both sides
  // of the level set carries surface, so the cube beyond it is requested. Returns false
  // when none was.
  bool EvaluateAndGrow(bool* reached_grid_edge) {
    std::vector<size_t> samples;
    for (size_t c : pending_) {
      for (size_t o : corner_) {
        if (!g_.known[c + o]) {
          g_.known[c + o] = 1;
          samples.push_back(c + o);
        }
      }
    }
    pending_.clear();
    std::sort(samples.begin(), samples.end());
    const int nx = g_.dims[0], ny = g_.dims[1], nz = g_.dims[2];
    Evaluate(samples);
    // The cubes around each new sample that now have all corners.
    std::vector<size_t> fresh;
    for (size_t s : samples) {
      const int x = int(s % nx), y = int((s / nx) % ny), z = int(s / (size_t(nx) * ny));
      for (int k = 0; k < 8; ++k) {
        const int cx = x - (k & 1), cy = y - ((k >> 1) & 1), cz = z - ((k >> 2) & 1);
        if (cx < 0 || cy < 0 || cz < 0 || cx + 1 >= nx || cy + 1 >= ny || cz + 1 >= nz) continue;
        const size_t c = g_.Index(cx, cy, cz);
        if (complete_[c]) continue;
        bool all = true;
        for (size_t o : corner_) all = all && g_.known[c + o];
        if (all) {
          complete_[c] = 1;
          fresh.push_back(c);
        }
      }
    }
    // Faces by corner bits (1 = +x, 2 = +y, 4 = +z): -x, +x, -y, +y, -z, +z.
    static constexpr int kFace[6][4] = {{0, 2, 4, 6}, {1, 3, 5, 7}, {0, 1, 4, 5},
                                        {2, 3, 6, 7}, {0, 1, 2, 3}, {4, 5, 6, 7}};
    static constexpr int kStep[6][3] = {{-1, 0, 0}, {1, 0, 0}, {0, -1, 0},
                                        {0, 1, 0},  {0, 0, -1}, {0, 0, 1}};
    for (size_t c : fresh) {
      const int x = int(c % nx), y = int((c / nx) % ny), z = int(c / (size_t(nx) * ny));
      for (int f = 0; f < 6; ++f) {
        // The extraction's rule: value <= level is inside (the field is negative inside).
        int inside = 0;
        for (int k = 0; k < 4; ++k) inside += g_.values[c + corner_[kFace[f][k]]] <= 0.f;
        if (inside == 0 || inside == 4) continue;
        const int ax = x + kStep[f][0], ay = y + kStep[f][1], az = z + kStep[f][2];
        if (ax < 0 || ay < 0 || az < 0 || ax + 1 >= nx || ay + 1 >= ny || az + 1 >= nz) {
          *reached_grid_edge = true;
          continue;
        }
        Request(ax, ay, az);
      }
    }
    return !pending_.empty();
  }

 private:
  // The function at the samples (sorted indices). Many samples (the seed band): each cell
  // of the triangulation gives the samples inside it its linear interpolation of the
  // vertices' values, which is what the function's operator() computes once it has located
  // a point, without any point location. A sample that no cell claims (outside the
  // triangulation, or missed by rounding on a shared face) and the few samples of a growth
  // step are located, in index order (x fastest) so that each walk starts from the
  // previous sample's cell.
  void Evaluate(const std::vector<size_t>& samples) {
    const int nx = g_.dims[0], ny = g_.dims[1];
    auto position = [&](size_t s) {
      return g_.Position(int(s % nx), int((s / nx) % ny), int(s / (size_t(nx) * ny)));
    };
    const auto& tr = f_.tr();
    // A point location costs about as much as visiting 20 cells.
    if (samples.size() * 20 > tr.number_of_finite_cells()) {
      if (want_.empty()) want_.assign(g_.values.size(), 0);
      for (size_t s : samples) want_[s] = 1;
      const double inv_h = 1 / g_.spacing;
      for (auto c = tr.finite_cells_begin(); c != tr.finite_cells_end(); ++c) {
        Eigen::Vector3d v[4];
        double fv[4];
        for (int k = 0; k < 4; ++k) {
          const Point& p = c->vertex(k)->point();
          v[k] = Eigen::Vector3d(p.x(), p.y(), p.z());
          fv[k] = c->vertex(k)->f();
        }
        const Eigen::Vector3d lo = ((v[0].cwiseMin(v[1]).cwiseMin(v[2]).cwiseMin(v[3]) - g_.origin) * inv_h);
        const Eigen::Vector3d hi = ((v[0].cwiseMax(v[1]).cwiseMax(v[2]).cwiseMax(v[3]) - g_.origin) * inv_h);
        int i0[3], i1[3];
        long count = 1;
        for (int a = 0; a < 3; ++a) {
          i0[a] = std::max(0, int(std::ceil(lo[a])));
          i1[a] = std::min(g_.dims[a] - 1, int(std::floor(hi[a])));
          count *= std::max(0, i1[a] - i0[a] + 1);
        }
        // Large cells lie away from the points; their few band samples are located.
        if (count == 0 || count > 512) continue;
        Eigen::Matrix3d m;
        m << v[1] - v[0], v[2] - v[0], v[3] - v[0];
        bool invertible = false;
        Eigen::Matrix3d inv;
        m.computeInverseWithCheck(inv, invertible, 1e-30);
        if (!invertible) continue;
        for (int z = i0[2]; z <= i1[2]; ++z) {
          for (int y = i0[1]; y <= i1[1]; ++y) {
            for (int x = i0[0]; x <= i1[0]; ++x) {
              const size_t s = g_.Index(x, y, z);
              if (!want_[s]) continue;
              const Eigen::Vector3d l = inv * (g_.Position(x, y, z) - v[0]);
              const double l0 = 1 - l.sum();
              if (std::min(l0, l.minCoeff()) < -1e-9) continue;
              g_.values[s] = float(l0 * fv[0] + l.x() * fv[1] + l.y() * fv[2] + l.z() * fv[3]);
              want_[s] = 0;
            }
          }
        }
      }
      for (size_t s : samples) {
        if (!want_[s]) continue;
        want_[s] = 0;
        const Eigen::Vector3d p = position(s);
        g_.values[s] = float(f_(Point(p.x(), p.y(), p.z())));
      }
      return;
    }
    for (size_t s : samples) {
      const Eigen::Vector3d p = position(s);
      g_.values[s] = float(f_(Point(p.x(), p.y(), p.z())));
    }
  }

  implicit::ScalarGrid& g_;
  const PoissonFunction& f_;
  size_t corner_[8];
  std::vector<uint8_t> requested_, complete_, want_;
  std::vector<size_t> pending_;
};

}  // namespace

absl::StatusOr<mesh::TriangleMesh> PoissonReconstruct(const std::vector<Eigen::Vector3f>& points,
                                                      const std::vector<Eigen::Vector3f>& normals,
                                                      double grid_spacing) {
  if (points.size() < 10 || points.size() != normals.size()) {
    return absl::InvalidArgumentError("Poisson needs at least 10 oriented points");
  }
  if (!(grid_spacing > 0) || !std::isfinite(grid_spacing)) {
    return absl::InvalidArgumentError("Poisson grid spacing must be finite and > 0");
  }
  std::vector<Pwn> pwn;
  pwn.reserve(points.size());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = Eigen::Vector3d::Constant(-1e300);
  for (size_t i = 0; i < points.size(); ++i) {
    pwn.emplace_back(Point(points[i].x(), points[i].y(), points[i].z()),
                     Vector(normals[i].x(), normals[i].y(), normals[i].z()));
    lo = lo.cwiseMin(points[i].cast<double>());
    hi = hi.cwiseMax(points[i].cast<double>());
  }
  if (!lo.allFinite() || !hi.allFinite()) return absl::InvalidArgumentError("non-finite points");
  PoissonFunction function(pwn.begin(), pwn.end(), CGAL::First_of_pair_property_map<Pwn>(),
                           CGAL::Second_of_pair_property_map<Pwn>());
  try {
    // CGAL's default solver (conjugate gradient, diagonal preconditioner), stopped at a
    // relative residual of 1e-10 instead of Eigen's default of machine epsilon, which
    // it reaches only after about 1.5 times the iterations: the samples are stored as
    // floats, and on the armadillo the output is the same to the last bit.
    using Solver = CGAL::Eigen_solver_traits<
        Eigen::ConjugateGradient<CGAL::Eigen_sparse_symmetric_matrix<double>::EigenType>>;
    Solver solver;
    solver.solver().setTolerance(1e-10);
    if (!function.compute_implicit_function(solver, /*smoother_hole_filling=*/false)) {
      return absl::InternalError("Poisson reconstruction failed (solver)");
    }
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("Poisson reconstruction failed: ", e.what()));
  }

  // The grid: the points' box with a margin of a few cells. Where the surface leaves it
  // (wide holes in the data that Poisson closes with a bulge), try once more with a margin
  // of the box's own size on every side; what still leaves that grid stays open there.
  const double h = grid_spacing;
  const Eigen::Vector3d extent = hi - lo;
  for (int attempt = 0; attempt < 2; ++attempt) {
    implicit::ScalarGrid grid;
    grid.spacing = h;
    Eigen::Vector3d margin = Eigen::Vector3d::Constant(4 * h);
    if (attempt > 0) margin += extent;
    grid.origin = lo - margin;
    double samples = 1;
    for (int a = 0; a < 3; ++a) {
      const double n = std::ceil((extent[a] + 2 * margin[a]) / h) + 1;
      samples *= n;
      grid.dims[a] = int(std::min(n, 1e6));
    }
    // The retry's grid is 27 times larger; it gets a smaller cap (8 bytes per sample).
    if (samples > (attempt == 0 ? 2e8 : 5e7)) {
      if (attempt == 0) {
        return absl::ResourceExhaustedError(
            absl::StrCat("Poisson grid of ", samples, " samples exceeds 200 M"));
      }
      break;
    }
    Band band(&grid, &function);
    // The seed band: every cube holding an input point and its 26 neighbours.
    for (const auto& p : points) {
      const Eigen::Vector3d q = (p.cast<double>() - grid.origin) / h;
      const int cx = int(q.x()), cy = int(q.y()), cz = int(q.z());
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) band.Request(cx + dx, cy + dy, cz + dz);
    }
    bool reached_edge = false;
    while (band.EvaluateAndGrow(&reached_edge)) {
    }
    if (reached_edge && attempt == 0) continue;
    implicit::IsosurfaceOptions o;
    o.inside_is_greater = false;  // CGAL's function is negative inside
    return implicit::ExtractIsosurface(grid, 0.0, o);
  }
  return absl::ResourceExhaustedError(
      "the Poisson surface leaves the points' box and a grid around it would be too large "
      "(data too incomplete)");
}

}  // namespace lightbone::reconstruct
