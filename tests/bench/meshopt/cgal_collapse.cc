#include "tests/bench/meshopt/cgal_collapse.h"

#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/Count_stop_predicate.h>
#include <CGAL/Surface_mesh_simplification/Policies/Edge_collapse/GarlandHeckbert_plane_policies.h>
#include <CGAL/Surface_mesh_simplification/edge_collapse.h>

#include <chrono>
#include <vector>

namespace lightbone::meshopt::bench {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using SurfaceMesh = CGAL::Surface_mesh<Kernel::Point_3>;
namespace SMS = CGAL::Surface_mesh_simplification;

}  // namespace

mesh::TriangleMesh CgalGarlandHeckbert(const mesh::TriangleMesh& input, size_t target_faces,
                                       double* seconds) {
  SurfaceMesh sm;
  std::vector<SurfaceMesh::Vertex_index> vi(input.vertices.size());
  for (size_t i = 0; i < input.vertices.size(); ++i) {
    const auto& p = input.vertices[i];
    vi[i] = sm.add_vertex(Kernel::Point_3(p[0], p[1], p[2]));
  }
  for (const mesh::Face& f : input.faces) sm.add_face(vi[f[0]], vi[f[1]], vi[f[2]]);
  const auto start = std::chrono::steady_clock::now();
  SMS::GarlandHeckbert_plane_policies<SurfaceMesh, Kernel> policies(sm);
  // CGAL 5.5 counts edges; on a closed triangle mesh E = 3F/2.
  SMS::Count_stop_predicate<SurfaceMesh> stop(target_faces * 3 / 2);
  SMS::edge_collapse(sm, stop,
                     CGAL::parameters::get_cost(policies.get_cost())
                         .get_placement(policies.get_placement()));
  *seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  sm.collect_garbage();
  mesh::TriangleMesh out;
  for (auto v : sm.vertices()) {
    const auto& p = sm.point(v);
    out.vertices.push_back({float(p.x()), float(p.y()), float(p.z())});
  }
  for (auto f : sm.faces()) {
    mesh::Face t{};
    int k = 0;
    for (auto v : vertices_around_face(sm.halfedge(f), sm)) {
      if (k < 3) t[k] = static_cast<uint32_t>(v.idx());
      ++k;
    }
    out.faces.push_back(t);
  }
  return out;
}

}  // namespace lightbone::meshopt::bench
