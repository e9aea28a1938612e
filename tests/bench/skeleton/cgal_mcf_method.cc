// File: cgal_mcf_method.cc
//
// The reference: CGAL::extract_mean_curvature_flow_skeleton with default parameters,
// converted to a Lightbone Skeleton (one node per CGAL skeleton vertex, one straight edge
// per CGAL skeleton edge; radius = distance to the surface).
#include <time.h>

#include <chrono>
#include <vector>

#include <CGAL/Polygon_mesh_processing/orient_polygon_soup.h>
#include <CGAL/Polygon_mesh_processing/polygon_soup_to_polygon_mesh.h>
#include <CGAL/Polygon_mesh_processing/repair_polygon_soup.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/extract_mean_curvature_flow_skeleton.h>

#include "absl/strings/str_cat.h"
#include "common/skeleton/mesh_query.h"
#include "tests/bench/skeleton/bench_methods.h"

namespace lightbone::skeleton::bench {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using SurfaceMesh = CGAL::Surface_mesh<Point>;
using Skeletonization = CGAL::Mean_curvature_flow_skeletonization<SurfaceMesh>;

double ThreadCpu() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}
double Wall() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

absl::Status RunMcf(const mesh::TriangleMesh& m, MethodRun* run) {
  const double w0 = Wall(), c0 = ThreadCpu();
  std::vector<Point> points;
  for (const mesh::Vec3& v : m.vertices) points.emplace_back(v[0], v[1], v[2]);
  std::vector<std::vector<size_t>> polygons;
  for (const mesh::Face& f : m.faces) polygons.push_back({f[0], f[1], f[2]});
  SurfaceMesh sm;
  Skeletonization::Skeleton skel;
  try {
    namespace PMP = CGAL::Polygon_mesh_processing;
    PMP::repair_polygon_soup(points, polygons);
    PMP::orient_polygon_soup(points, polygons);
    PMP::polygon_soup_to_polygon_mesh(points, polygons, sm);
    // CGAL documents MCF for closed meshes; open ones (pig.off has holes) run anyway.
    run->counters.push_back({"closed", CGAL::is_closed(sm) ? 1.0 : 0.0});
    CGAL::extract_mean_curvature_flow_skeleton(sm, skel);
  } catch (const std::exception& e) {
    return absl::InternalError(absl::StrCat("CGAL MCF: ", e.what()));
  }
  const double w1 = Wall(), c1 = ThreadCpu();
  run->stages.push_back({"mcf", w1 - w0, c1 - c0});
  Skeleton& s = run->skeleton;
  s.method = "cgal_mcf";
  absl::StatusOr<std::unique_ptr<MeshQuery>> q = MeshQuery::Create(m);
  if (!q.ok()) return q.status();
  for (auto v : CGAL::make_range(vertices(skel))) {
    const Point& p = skel[v].point;
    SkeletonNode n;
    n.position = Eigen::Vector3d(p.x(), p.y(), p.z());
    n.radius = (*q)->Distance(n.position);
    s.nodes.push_back(n);
  }
  for (auto e : CGAL::make_range(edges(skel))) {
    SkeletonEdge se;
    se.a = static_cast<int>(source(e, skel));
    se.b = static_cast<int>(target(e, skel));
    se.polyline = {s.nodes[se.a].position, s.nodes[se.b].position};
    s.edges.push_back(se);
  }
  AssignNodeTypes(&s);
  return absl::OkStatus();
}

const bool kRegistered = RegisterMethod("cgal_mcf", RunMcf);

}  // namespace
}  // namespace lightbone::skeleton::bench
