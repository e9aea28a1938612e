#include "common/meshopt/remesh.h"

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Polygon_mesh_processing/border.h>
#include <CGAL/Polygon_mesh_processing/remesh.h>
#include <CGAL/Surface_mesh.h>

#include <cmath>
#include <exception>
#include <set>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/meshopt/topology.h"

namespace lightbone::meshopt {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace PMP = CGAL::Polygon_mesh_processing;

}  // namespace

absl::StatusOr<mesh::TriangleMesh> IsotropicRemesh(const mesh::TriangleMesh& input,
                                                   const RemeshOptions& options,
                                                   const ProgressFn& progress) {
  if (absl::Status s = mesh::Validate(input); !s.ok()) return s;
  if (options.iterations < 1 || options.iterations > 20) {
    return absl::InvalidArgumentError(
        absl::StrCat("iterations must be in 1..20, got ", options.iterations));
  }
  if (!(options.target_edge_length >= 0) || !(options.target_edge_length < 1)) {
    return absl::InvalidArgumentError(absl::StrCat(
        "target_edge_length must be in [0, 1) of the diagonal, got ", options.target_edge_length));
  }
  const TopologyReport topo = AnalyzeTopology(input);
  if (!topo.IsManifold()) {
    return absl::InvalidArgumentError("remeshing needs an oriented 2-manifold: " + topo.Summary());
  }
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> vi(input.vertices.size());
  for (size_t i = 0; i < input.vertices.size(); ++i) {
    const auto& p = input.vertices[i];
    vi[i] = sm.add_vertex(Kernel::Point_3(p[0], p[1], p[2]));
  }
  double edge_sum = 0;
  for (const mesh::Face& f : input.faces) {
    if (sm.add_face(vi[f[0]], vi[f[1]], vi[f[2]]) == SurfaceMesh::null_face()) {
      return absl::InvalidArgumentError("remeshing: a face could not be added (non-manifold)");
    }
    for (int k = 0; k < 3; ++k) {
      const auto& a = input.vertices[f[k]];
      const auto& b = input.vertices[f[(k + 1) % 3]];
      edge_sum += std::sqrt((a[0] - b[0]) * (a[0] - b[0]) + (a[1] - b[1]) * (a[1] - b[1]) +
                            (a[2] - b[2]) * (a[2] - b[2]));
    }
  }
  const mesh::Bounds box = mesh::ComputeBounds(input);
  const double dx = box.max[0] - box.min[0], dy = box.max[1] - box.min[1],
               dz = box.max[2] - box.min[2];
  const double diagonal = std::sqrt(dx * dx + dy * dy + dz * dz);
  const double target = options.target_edge_length > 0 ? options.target_edge_length * diagonal
                                                       : edge_sum / (3.0 * input.faces.size());
  if (!(target > 0)) return absl::InvalidArgumentError("remeshing: the mesh has no extent");
  // Refuse outputs that would explode in size (area / target^2 triangles).
  double area = 0;
  for (const mesh::Face& f : input.faces) {
    const auto& a = input.vertices[f[0]];
    const auto& b = input.vertices[f[1]];
    const auto& c = input.vertices[f[2]];
    const double ux = b[0] - a[0], uy = b[1] - a[1], uz = b[2] - a[2];
    const double vx = c[0] - a[0], vy = c[1] - a[1], vz = c[2] - a[2];
    area += 0.5 * std::sqrt(std::pow(uy * vz - uz * vy, 2) + std::pow(uz * vx - ux * vz, 2) +
                            std::pow(ux * vy - uy * vx, 2));
  }
  const double expected_faces = 2.3 * area / (target * target);
  if (expected_faces > 20e6) {
    return absl::InvalidArgumentError(absl::StrCat(
        "remeshing at edge length ", target, " would make about ", expected_faces, " faces"));
  }
  std::set<SurfaceMesh::Edge_index> border;
  for (auto e : sm.edges()) {
    if (sm.is_border(e)) border.insert(e);
  }
  try {
    for (int it = 0; it < options.iterations; ++it) {
      if (absl::Status s = ReportProgress(progress, double(it) / options.iterations, "remesh");
          !s.ok()) {
        return s;
      }
      PMP::isotropic_remeshing(faces(sm), target, sm,
                               CGAL::parameters::number_of_iterations(1)
                                   .protect_constraints(options.protect_boundary)
                                   .edge_is_constrained_map(CGAL::make_boolean_property_map(border)));
    }
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("remeshing failed: ", e.what()));
  }
  sm.collect_garbage();
  mesh::TriangleMesh out;
  out.vertices.reserve(sm.number_of_vertices());
  for (auto v : sm.vertices()) {
    const auto& p = sm.point(v);
    out.vertices.push_back({float(p.x()), float(p.y()), float(p.z())});
  }
  for (auto f : sm.faces()) {
    mesh::Face t;
    int k = 0;
    for (auto v : vertices_around_face(sm.halfedge(f), sm)) {
      if (k < 3) t[k] = static_cast<uint32_t>(v.idx());
      ++k;
    }
    if (k == 3) out.faces.push_back(t);
  }
  return out;
}

}  // namespace lightbone::meshopt
