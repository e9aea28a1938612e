// File: dcg.cc
//
// The Domain Connected Graph skeleton pipeline; see dcg.h for the stages.
#include "common/skeleton/dcg.h"

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <limits>
#include <map>
#include <numeric>
#include <queue>
#include <random>
#include <tuple>
#include <unordered_map>

#include <Eigen/Geometry>

#include "absl/strings/str_cat.h"
#include "common/mesh/topology.h"
#include "common/mesh/union_find.h"
#include "common/meshopt/prongs.h"
#include "common/skeleton/centring.h"
#include "common/skeleton/dcg_bvh.h"
#include "common/skeleton/dcg_internal.h"

namespace lightbone::skeleton {
namespace {

using dcg_internal::MeshOracle;
using Eigen::Vector3d;
using Clock = std::chrono::steady_clock;

constexpr double kInf = std::numeric_limits<double>::infinity();

using mesh::UnionFind;

absl::Status CheckOptions(const DcgOptions& o) {
  auto bad = [](const std::string& what) { return absl::InvalidArgumentError(what); };
  if (!(o.smoothness_ratio > 0 && o.smoothness_ratio <= 1))
    return bad(absl::StrCat("smoothness_ratio ", o.smoothness_ratio, " is outside (0, 1]"));
  if (o.surface_samples < 100 || o.surface_samples > 2'000'000)
    return bad(absl::StrCat("surface_samples ", o.surface_samples, " is outside [100, 2000000]"));
  if (o.geodesic_sources < 1 || o.geodesic_sources > 4096)
    return bad(absl::StrCat("geodesic_sources ", o.geodesic_sources, " is outside [1, 4096]"));
  if (!(o.min_separation_angle_deg >= 0 && o.min_separation_angle_deg < 180))
    return bad(absl::StrCat("min_separation_angle_deg ", o.min_separation_angle_deg,
                            " is outside [0, 180)"));
  if (!(o.ball_spacing > 0 && o.ball_spacing <= 100))
    return bad(absl::StrCat("ball_spacing ", o.ball_spacing, " is outside (0, 100]"));
  if (o.force_rays < 6 || o.force_rays > 1000)
    return bad(absl::StrCat("force_rays ", o.force_rays, " is outside [6, 1000]"));
  if (!(o.force_exponent > 0 && o.force_exponent <= 100))
    return bad(absl::StrCat("force_exponent ", o.force_exponent, " is outside (0, 100]"));
  if (o.force_iterations < 0 || o.force_iterations > 1000)
    return bad(absl::StrCat("force_iterations ", o.force_iterations, " is outside [0, 1000]"));
  if (!(o.merge_fraction >= 0 && o.merge_fraction <= 10))
    return bad(absl::StrCat("merge_fraction ", o.merge_fraction, " is outside [0, 10]"));
  if (!(o.end_radius_fraction >= 0 && o.end_radius_fraction <= 1))
    return bad(absl::StrCat("end_radius_fraction ", o.end_radius_fraction, " is outside [0, 1]"));
  if (o.snake_rays < 6 || o.snake_rays > 1000)
    return bad(absl::StrCat("snake_rays ", o.snake_rays, " is outside [6, 1000]"));
  if (!(o.prong_min_peak >= 0 && o.prong_min_peak <= 1))
    return bad(absl::StrCat("prong_min_peak ", o.prong_min_peak, " is outside [0, 1]"));
  if (o.centring_iterations < 0 || o.centring_iterations > 1000)
    return bad(absl::StrCat("centring_iterations ", o.centring_iterations, " is outside [0, 1000]"));
  if (o.snake_iterations < 0 || o.snake_iterations > 1000)
    return bad(absl::StrCat("snake_iterations ", o.snake_iterations, " is outside [0, 1000]"));
  if (!(o.snake_w1 >= 0 && o.snake_w1 <= 1) || !(o.snake_w2 >= 0 && o.snake_w2 <= 10))
    return bad("snake weights must be w1 in [0, 1], w2 in [0, 10]");
  if (!(o.polyline_spacing > 0 && o.polyline_spacing <= 1))
    return bad(absl::StrCat("polyline_spacing ", o.polyline_spacing, " is outside (0, 1]"));
  return absl::OkStatus();
}

// Resamples a polyline at roughly `step` (both ends kept), at most `max_points` points.
std::vector<Vector3d> Resample(const std::vector<Vector3d>& line, double step, int max_points) {
  double length = 0;
  for (size_t i = 1; i < line.size(); ++i) length += (line[i] - line[i - 1]).norm();
  int segments = static_cast<int>(std::ceil(length / step));
  segments = std::clamp(segments, 1, std::max(1, max_points - 1));
  std::vector<Vector3d> out;
  out.reserve(segments + 1);
  out.push_back(line.front());
  if (length <= 0) {
    out.push_back(line.back());
    return out;
  }
  const double ds = length / segments;
  size_t seg = 1;
  double seg_start = 0;
  for (int k = 1; k < segments; ++k) {
    const double s = k * ds;
    while (seg + 1 < line.size() && seg_start + (line[seg] - line[seg - 1]).norm() < s) {
      seg_start += (line[seg] - line[seg - 1]).norm();
      ++seg;
    }
    const double len = (line[seg] - line[seg - 1]).norm();
    const double t = len > 0 ? std::clamp((s - seg_start) / len, 0.0, 1.0) : 0.0;
    out.push_back(line[seg - 1] + t * (line[seg] - line[seg - 1]));
  }
  out.push_back(line.back());
  return out;
}

// Centring (after the graph and after the snake, centring.h) on the mesh oracle.
Vector3d CentreWithOracle(const dcg_internal::MeshOracle& oracle, const Vector3d& start,
                          const Vector3d& tangent, double max_move, int iterations,
                          double* distance = nullptr) {
  return skeleton::CentreInPlane(
      [&oracle](const Vector3d& p, Vector3d* closest) { return oracle.Distance(p, closest); },
      [&oracle](const Vector3d& p) { return oracle.Inside(p); }, start, tangent, max_move,
      iterations, distance);
}

struct Ball {
  Vector3d centre;
  double radius = 0;
  double domain_distance = 0;
  double separation = 0;
  uint32_t face = 0;  // primitive visible face
};

struct Link {
  int a = 0, b = 0;        // node indices
  Vector3d mid;            // centroid of the domain-surface boundary between them
  double cost = 0;         // mean |F|
  bool keep = false;
};

double ThreadCpuMs() {
  timespec ts;
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return 1e3 * ts.tv_sec + 1e-6 * ts.tv_nsec;
}

class Timer {
 public:
  explicit Timer(DcgStats* stats) : stats_(stats), last_(Clock::now()), last_cpu_(ThreadCpuMs()) {}
  void Stage(const char* name) {
    const auto now = Clock::now();
    const double cpu = ThreadCpuMs();
    stats_->stage_ms.emplace_back(
        name, std::chrono::duration<double, std::milli>(now - last_).count());
    stats_->stage_cpu_ms.emplace_back(name, cpu - last_cpu_);
    last_ = now;
    last_cpu_ = cpu;
  }

 private:
  DcgStats* stats_;
  Clock::time_point last_;
  double last_cpu_;
};

// The boundary of an open mesh as loops: connected components of the boundary edges
// (edges of one face only, `boundary` as vertex pairs), each as its sorted vertices (two
// loops touching at a vertex are one), the loops sorted.
std::vector<std::vector<uint32_t>> BoundaryLoops(
    const std::vector<std::pair<uint32_t, uint32_t>>& boundary) {
  if (boundary.empty()) return {};
  std::vector<uint32_t> vertices;
  vertices.reserve(2 * boundary.size());
  for (const auto& [a, b] : boundary) {
    vertices.push_back(a);
    vertices.push_back(b);
  }
  std::sort(vertices.begin(), vertices.end());
  vertices.erase(std::unique(vertices.begin(), vertices.end()), vertices.end());
  auto local = [&](uint32_t v) {
    return static_cast<int>(std::lower_bound(vertices.begin(), vertices.end(), v) -
                            vertices.begin());
  };
  UnionFind pieces(vertices.size());
  for (const auto& [a, b] : boundary) pieces.Union(local(a), local(b));
  std::unordered_map<int, size_t> loop_of;
  std::vector<std::vector<uint32_t>> loops;
  for (size_t i = 0; i < vertices.size(); ++i) {  // ascending: each loop comes out sorted
    const int r = pieces.Find(static_cast<int>(i));
    auto [it, added] = loop_of.try_emplace(r, loops.size());
    if (added) loops.emplace_back();
    loops[it->second].push_back(vertices[i]);
  }
  std::sort(loops.begin(), loops.end());
  return loops;
}

}  // namespace

namespace {

absl::StatusOr<Skeleton> ExtractOutward(const mesh::TriangleMesh& mesh, const DcgOptions& options,
                                        const ProgressFn& progress, DcgStats* stats);

}  // namespace

absl::StatusOr<Skeleton> ExtractDcgSkeleton(const mesh::TriangleMesh& mesh,
                                            const DcgOptions& options,
                                            const ProgressFn& progress, DcgStats* stats) {
  if (absl::Status s = mesh::Validate(mesh); !s.ok()) return s;
  if (absl::Status s = CheckOptions(options); !s.ok()) return s;
  // The poles, the inside tests and the force field's rays take the winding as outward:
  // an inside-out surface is turned around first (the skeleton does not depend on it).
  if (mesh::SignedVolume(mesh) < 0) {
    mesh::TriangleMesh outward = mesh;
    mesh::OrientOutward(&outward);
    return ExtractOutward(outward, options, progress, stats);
  }
  return ExtractOutward(mesh, options, progress, stats);
}

namespace {

absl::StatusOr<Skeleton> ExtractOutward(const mesh::TriangleMesh& mesh, const DcgOptions& options,
                                        const ProgressFn& progress, DcgStats* stats) {
  DcgStats local_stats;
  if (stats == nullptr) stats = &local_stats;
  *stats = DcgStats();
  Timer timer(stats);

  const size_t nv = mesh.vertices.size();
  const size_t nf = mesh.faces.size();
  std::vector<Vector3d> V(nv);
  for (size_t i = 0; i < nv; ++i) {
    V[i] = Vector3d(mesh.vertices[i][0], mesh.vertices[i][1], mesh.vertices[i][2]);
  }
  // ---- Topology: edges, closedness, face adjacency, genus.
  std::vector<std::tuple<uint32_t, uint32_t, uint32_t>> edge_faces;
  edge_faces.reserve(nf * 3);
  for (uint32_t i = 0; i < nf; ++i) {
    const mesh::Face& f = mesh.faces[i];
    if (f[0] == f[1] || f[1] == f[2] || f[0] == f[2]) continue;
    for (int k = 0; k < 3; ++k) {
      uint32_t a = f[k], b = f[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      edge_faces.emplace_back(a, b, i);
    }
  }
  std::sort(edge_faces.begin(), edge_faces.end());
  // Face adjacency through edges: (face, face, edge a, edge b).
  struct FacePair { uint32_t f, g, a, b; };
  std::vector<FacePair> adjacent;
  size_t boundary_edges = 0, edges = 0;
  std::vector<std::pair<uint32_t, uint32_t>> boundary_pairs;
  for (size_t i = 0; i < edge_faces.size();) {
    size_t j = i;
    while (j < edge_faces.size() && std::get<0>(edge_faces[j]) == std::get<0>(edge_faces[i]) &&
           std::get<1>(edge_faces[j]) == std::get<1>(edge_faces[i])) {
      ++j;
    }
    ++edges;
    if (j - i == 1) {
      ++boundary_edges;
      boundary_pairs.emplace_back(std::get<0>(edge_faces[i]), std::get<1>(edge_faces[i]));
    }
    for (size_t x = i; x < j; ++x) {
      for (size_t y = x + 1; y < j; ++y) {
        adjacent.push_back({std::get<2>(edge_faces[x]), std::get<2>(edge_faces[y]),
                            std::get<0>(edge_faces[i]), std::get<1>(edge_faces[i])});
      }
    }
    i = j;
  }
  stats->boundary_edges = static_cast<int>(boundary_edges);
  std::vector<std::vector<uint32_t>> face_neighbours(nf);
  for (const FacePair& p : adjacent) {
    face_neighbours[p.f].push_back(p.g);
    face_neighbours[p.g].push_back(p.f);
  }
  UnionFind comps(nf);
  for (const FacePair& p : adjacent) comps.Union(p.f, p.g);
  // Genus from the surface's Euler characteristic, pinched vertices split (topology.h).
  const int genus = mesh::ComputeSurfaceTopology(mesh, mesh::VertexIdentity::kIndex).genus;
  stats->genus = genus;

  const mesh::Bounds bounds = mesh::ComputeBounds(mesh);
  const double diagonal = (Vector3d(bounds.max[0], bounds.max[1], bounds.max[2]) -
                           Vector3d(bounds.min[0], bounds.min[1], bounds.min[2]))
                              .norm();
  if (!(diagonal > 0)) return absl::InvalidArgumentError("mesh has no extent");

  // Face normals and areas; vertex normals.
  std::vector<Vector3d> face_normal(nf, Vector3d::Zero());
  std::vector<double> face_area(nf, 0);
  std::vector<Vector3d> vertex_normal(nv, Vector3d::Zero());
  for (size_t i = 0; i < nf; ++i) {
    const mesh::Face& f = mesh.faces[i];
    const Vector3d c = (V[f[1]] - V[f[0]]).cross(V[f[2]] - V[f[0]]);
    face_area[i] = 0.5 * c.norm();
    if (face_area[i] > 0) face_normal[i] = c.normalized();
    for (int k = 0; k < 3; ++k) vertex_normal[f[k]] += c;
  }
  for (Vector3d& n : vertex_normal) {
    if (n.norm() > 0) n.normalize();
  }
  if (absl::Status s = ReportProgress(progress, 0.02, "voronoi"); !s.ok()) return s;

  absl::StatusOr<std::unique_ptr<MeshOracle>> oracle_or = MeshOracle::Create(mesh);
  if (!oracle_or.ok()) return oracle_or.status();
  const MeshOracle& oracle = **oracle_or;

  // The cuts of an open mesh: each boundary loop spans a disc (centre = the loop's
  // centroid, outward normal = the normal of the fan that would close it, radius = its
  // farthest vertex). The surface ends there, but the solid it bounds does not extend
  // past the disc: an end point moved tipwards must stay end_radius_fraction x its radius
  // away from the disc like from the surface (a limb cut open at its sole ends at the cut),
  // and a domain ball's centre must lie on the solid's side of every disc (a Voronoi
  // pole past a hole is outside the solid, whatever the ray parity near the hole says).
  struct Cut {
    Vector3d centre, normal;
    double radius = 0;
  };
  std::vector<Cut> cuts;
  if (!boundary_pairs.empty()) {
    UnionFind loop_of(nv);
    for (const auto& [a, b] : boundary_pairs) loop_of.Union(a, b);
    std::unordered_map<int, int> cut_of;
    std::vector<int> count;
    for (const auto& [a, b] : boundary_pairs) {
      for (uint32_t v : {a, b}) {
        auto [it, added] = cut_of.try_emplace(loop_of.Find(v), static_cast<int>(cuts.size()));
        if (added) {
          cuts.push_back({Vector3d::Zero(), Vector3d::Zero(), 0});
          count.push_back(0);
        }
      }
    }
    // Centroid over the loop's distinct vertices.
    std::vector<char> counted(nv, 0);
    for (const auto& [a, b] : boundary_pairs) {
      for (uint32_t v : {a, b}) {
        if (counted[v]) continue;
        counted[v] = 1;
        const int c = cut_of[loop_of.Find(v)];
        cuts[c].centre += V[v];
        ++count[c];
      }
    }
    for (size_t c = 0; c < cuts.size(); ++c) cuts[c].centre /= count[c];
    for (size_t i = 0; i < edge_faces.size();) {
      size_t j = i;
      while (j < edge_faces.size() && std::get<0>(edge_faces[j]) == std::get<0>(edge_faces[i]) &&
             std::get<1>(edge_faces[j]) == std::get<1>(edge_faces[i])) {
        ++j;
      }
      if (j - i == 1) {
        const mesh::Face& f = mesh.faces[std::get<2>(edge_faces[i])];
        const uint32_t ea = std::get<0>(edge_faces[i]), eb = std::get<1>(edge_faces[i]);
        Cut& cut = cuts[cut_of[loop_of.Find(ea)]];
        for (int k = 0; k < 3; ++k) {
          const uint32_t p = f[k], q = f[(k + 1) % 3];
          if ((p == ea && q == eb) || (p == eb && q == ea)) {
            // The closing fan's triangle (q, p, centre), oriented like the faces.
            cut.normal += (V[p] - V[q]).cross(cut.centre - V[q]);
            break;
          }
        }
        cut.radius = std::max({cut.radius, (V[ea] - cut.centre).norm(), (V[eb] - cut.centre).norm()});
      }
      i = j;
    }
    // A loop whose fan has no normal (it folds onto itself) spans no disc.
    cuts.erase(std::remove_if(cuts.begin(), cuts.end(),
                              [](const Cut& cut) { return !(cut.normal.norm() > 0); }),
               cuts.end());
    for (Cut& cut : cuts) cut.normal.normalize();
  }
  // Distance from y to the nearest cut's disc on the solid's side (-1 when y lies past
  // a disc, within a disc radius of it; +inf without cuts), exact whenever it is <= limit
  // (every use compares it with a limit): a sphere tree over the discs (dcg_bvh.h), so an
  // open scan with thousands of holes does not scan every disc for every pole.
  std::vector<dcg_internal::CutDisc> discs;
  discs.reserve(cuts.size());
  for (const Cut& cut : cuts) discs.push_back({cut.centre, cut.normal, cut.radius});
  const dcg_internal::DiscTree disc_tree(std::move(discs));
  const auto cut_distance = [&disc_tree](const Vector3d& y, double limit) {
    return disc_tree.DistanceBelow(y, limit);
  };
  // ---- 1. Samples and inner poles.
  std::vector<Vector3d> samples, normals;
  {
    samples.reserve(std::max<size_t>(nv, options.surface_samples));
    normals.reserve(samples.capacity());
    std::vector<char> used(nv, 0);
    for (const mesh::Face& f : mesh.faces) used[f[0]] = used[f[1]] = used[f[2]] = 1;
    for (size_t i = 0; i < nv; ++i) {
      if (used[i] && vertex_normal[i].norm() > 0) {
        samples.push_back(V[i]);
        normals.push_back(vertex_normal[i]);
      }
    }
    const size_t extra = options.surface_samples > static_cast<int>(samples.size())
                             ? options.surface_samples - samples.size()
                             : 0;
    if (extra > 0) {
      std::vector<double> cdf(nf);
      double total = 0;
      for (size_t i = 0; i < nf; ++i) cdf[i] = (total += face_area[i]);
      std::mt19937_64 rng(options.seed);
      std::uniform_real_distribution<double> uni(0.0, 1.0);
      for (size_t s = 0; s < extra; ++s) {
        const double x = uni(rng) * total;
        const size_t fi = std::min<size_t>(
            nf - 1, std::lower_bound(cdf.begin(), cdf.end(), x) - cdf.begin());
        double u = uni(rng), v = uni(rng);
        if (u + v > 1) {
          u = 1 - u;
          v = 1 - v;
        }
        const mesh::Face& f = mesh.faces[fi];
        samples.push_back(V[f[0]] + u * (V[f[1]] - V[f[0]]) + v * (V[f[2]] - V[f[0]]));
        normals.push_back(face_normal[fi]);
      }
    }
  }
  stats->surface_samples = static_cast<int>(samples.size());
  absl::StatusOr<std::vector<dcg_internal::PoleCandidate>> poles =
      dcg_internal::InnerPoles(samples, normals);
  if (!poles.ok()) return poles.status();
  timer.Stage("voronoi");
  if (absl::Status s = ReportProgress(progress, 0.15, "prongs"); !s.ok()) return s;

  // ---- 3 (needed by 2 for the domain distance). Scale function and prongs.
  absl::StatusOr<std::vector<double>> scale =
      meshopt::GeodesicScaleFunction(mesh, options.geodesic_sources);
  if (!scale.ok()) return scale.status();
  absl::StatusOr<std::vector<meshopt::Prong>> prongs =
      meshopt::WatershedProngs(mesh, *scale, options.smoothness_ratio);
  if (!prongs.ok()) return prongs.status();
  *prongs = meshopt::DropLowProngs(std::move(*prongs), options.prong_min_peak);
  stats->prongs = static_cast<int>(prongs->size());
  timer.Stage("prongs");
  if (absl::Status s = ReportProgress(progress, 0.25, "essential_balls"); !s.ok()) return s;

  // ---- 2. Essential domain balls.
  // Greedy in priority order (radius, domain distance, separation angle), lexicographic:
  // the radius decides, the others break ties. (Comparing radii coarsely, so that the
  // domain distance decides more often, made the result depend on rounding noise: the
  // farthest-point sources of the scale function move with it.) A ball is inserted while
  // it stays disjoint from every inserted one (centres at least ball_spacing x (r_i + r_j)
  // apart).
  // Lazily, in the same order: a pole's radius (its distance to the surface) is at most
  // its Delaunay radius, the cell's samples being surface points, so the poles wait in a
  // max-heap keyed by that bound and get their distance and inside test only when they
  // reach the top; they go back in with the exact radius. A pole whose centre lies within
  // ball_spacing x r_b of an inserted ball b with r_b above its bound would come after b
  // and fail the gap test whatever its radius: it is dropped untested (most poles are;
  // they lie deep inside the large balls). The inserted balls are those of sorting every
  // inside pole.
  struct HeapEntry {
    double key;  // radius if exact, else the Delaunay radius (an upper bound)
    bool exact;
    int pole;
  };
  std::vector<Ball> evaluated(poles->size());
  const auto later = [&evaluated](const HeapEntry& x, const HeapEntry& y) {
    if (x.key != y.key) return x.key < y.key;
    if (x.exact != y.exact) return x.exact;  // a bound first: its radius may tie
    if (!x.exact) return x.pole > y.pole;
    const Ball& a = evaluated[x.pole];
    const Ball& b = evaluated[y.pole];
    return std::tie(a.radius, a.domain_distance, a.separation, y.pole) <
           std::tie(b.radius, b.domain_distance, b.separation, x.pole);
  };
  std::vector<HeapEntry> heap;
  heap.reserve(poles->size());
  for (size_t i = 0; i < poles->size(); ++i) {
    const dcg_internal::PoleCandidate& pc = (*poles)[i];
    if (pc.separation_deg < options.min_separation_angle_deg) continue;
    // Widened past rounding: a face sample lies on its triangle only to rounding.
    heap.push_back({pc.delaunay_radius * (1 + 1e-9) + 1e-12 * diagonal, false,
                    static_cast<int>(i)});
  }
  std::make_heap(heap.begin(), heap.end(), later);
  std::vector<Ball> balls;
  for (size_t pops = 0; !heap.empty() && balls.size() < 4000; ++pops) {
    if ((pops & 255) == 0) {
      if (absl::Status s = ReportProgress(
              progress, 0.25 + 0.1 * std::min<double>(1.0, 0.5 * pops / poles->size()),
              "essential_balls");
          !s.ok()) {
        return s;
      }
    }
    std::pop_heap(heap.begin(), heap.end(), later);
    const HeapEntry e = heap.back();
    heap.pop_back();
    const dcg_internal::PoleCandidate& pc = (*poles)[e.pole];
    if (!e.exact) {
      bool swallowed = false;
      for (const Ball& b : balls) {
        if (!(b.radius > e.key)) continue;
        const double reach = options.ball_spacing * b.radius;
        if ((b.centre - pc.centre).squaredNorm() < reach * reach) {
          swallowed = true;
          break;
        }
      }
      if (swallowed) continue;
      Ball b;
      b.centre = pc.centre;
      Vector3d closest;
      b.radius = oracle.Distance(pc.centre, &closest, &b.face);
      if (!(b.radius > 1e-6 * diagonal)) continue;
      if (!oracle.Inside(pc.centre)) continue;
      if (!cuts.empty()) {
        const double dc = cut_distance(pc.centre, 1e-6 * diagonal);
        if (!(dc > 1e-6 * diagonal)) continue;
      }
      const mesh::Face& f = mesh.faces[b.face];
      b.domain_distance = std::max({(*scale)[f[0]], (*scale)[f[1]], (*scale)[f[2]]});
      b.separation = pc.separation_deg;
      ++stats->candidates;
      evaluated[e.pole] = b;
      heap.push_back({b.radius, true, e.pole});
      std::push_heap(heap.begin(), heap.end(), later);
      continue;
    }
    const Ball& c = evaluated[e.pole];
    bool free = true;
    for (const Ball& b : balls) {
      const double gap = options.ball_spacing * (b.radius + c.radius);
      if ((b.centre - c.centre).squaredNorm() < gap * gap) {
        free = false;
        break;
      }
    }
    if (free) balls.push_back(c);
  }
  if (balls.empty()) {
    return absl::InvalidArgumentError(
        "no Voronoi pole lies inside the mesh: is it closed and consistently oriented "
        "(outward normals)? The RBF method (method rbf) also takes open soups of parts");
  }
  stats->essential_balls = static_cast<int>(balls.size());
  timer.Stage("essential_balls");
  if (absl::Status s = ReportProgress(progress, 0.4, "joints"); !s.ok()) return s;

  // ---- 5a. Domain surfaces: competitive region growing over face adjacency.
  const int nb = static_cast<int>(balls.size());
  std::vector<int> face_label(nf, -1);
  {
    std::vector<Vector3d> centroid(nf);
    for (size_t i = 0; i < nf; ++i) {
      const mesh::Face& f = mesh.faces[i];
      centroid[i] = (V[f[0]] + V[f[1]] + V[f[2]]) / 3.0;
    }
    using Item = std::tuple<double, uint32_t, int>;
    std::priority_queue<Item, std::vector<Item>, std::greater<Item>> heap;
    auto cost = [&](uint32_t face, int l) {
      return (centroid[face] - balls[l].centre).norm() - balls[l].radius;
    };
    for (int l = 0; l < nb; ++l) heap.emplace(cost(balls[l].face, l), balls[l].face, l);
    while (!heap.empty()) {
      const auto [c, face, l] = heap.top();
      heap.pop();
      if (face_label[face] >= 0) continue;
      face_label[face] = l;
      for (uint32_t g : face_neighbours[face]) {
        if (face_label[g] < 0) heap.emplace(cost(g, l), g, l);
      }
    }
  }

  // ---- 3b. End points: the domain point whose surface holds a prong tip.
  std::vector<std::vector<uint32_t>> vertex_faces(nv);
  for (uint32_t i = 0; i < nf; ++i) {
    for (int k = 0; k < 3; ++k) vertex_faces[mesh.faces[i][k]].push_back(i);
  }
  std::vector<int> end_tip(nb, -1);  // ball -> tip vertex
  for (const meshopt::Prong& p : *prongs) {
    int l = -1;
    for (uint32_t f : vertex_faces[p.tip]) {
      if (face_label[f] >= 0) {
        l = face_label[f];
        break;
      }
    }
    if (l >= 0 && end_tip[l] < 0) end_tip[l] = static_cast<int>(p.tip);
  }
  // Open meshes: a boundary loop is where the surface was cut off. A loop that cuts
  // across a limb (the open soles of CGAL's pig) leaves that limb without a tip, and the
  // geodesics of the scale function run round its rim, so a short limb there is no prong
  // (the pig's hind legs: valley / peak 0.92-0.97 next to the rump). Such a loop is an end
  // like a prong tip. It cuts across the limb when it is about as wide as the limb: its
  // mean distance from its centroid is at least half the radius of the largest ball
  // holding a face along it (a full cross-section of a tube of radius r gives r, a crack
  // in the surface next to 0; the pig's cracks: 0.03 against balls of 0.15). The end is
  // the ball holding the loop's vertex of highest scale function, as for a prong.
  for (const std::vector<uint32_t>& loop : BoundaryLoops(boundary_pairs)) {
    Vector3d centroid = Vector3d::Zero();
    for (uint32_t v : loop) centroid += V[v];
    centroid /= static_cast<double>(loop.size());
    double spread = 0;
    for (uint32_t v : loop) spread += (V[v] - centroid).norm();
    spread /= static_cast<double>(loop.size());
    uint32_t tip = loop[0];  // the loop vertex farthest from the shape's centre
    for (uint32_t v : loop) {
      if ((*scale)[v] > (*scale)[tip]) tip = v;
    }
    // The limb's width there: the largest ball holding a face along the loop (a small
    // ball next to the surface may hold a few of them).
    double width = 0;
    for (uint32_t v : loop) {
      for (uint32_t f : vertex_faces[v]) {
        if (face_label[f] >= 0) width = std::max(width, balls[face_label[f]].radius);
      }
    }
    int l = -1;
    for (uint32_t f : vertex_faces[tip]) {
      if (face_label[f] >= 0) {
        l = face_label[f];
        break;
      }
    }
    if (l < 0 || end_tip[l] >= 0 || spread < 0.5 * width) continue;
    end_tip[l] = static_cast<int>(tip);
    ++stats->open_ends;
  }
  const std::vector<Vector3d> dirs = dcg_internal::SphereDirections(options.force_rays);
  const std::vector<Vector3d> snake_dirs = dcg_internal::SphereDirections(options.snake_rays);
  const double n_exp = options.force_exponent;

  // ---- 4. Connection points: descend |F| inside the own ball; end points move tipwards.
  std::vector<Vector3d> position(nb);
  for (int l = 0; l < nb; ++l) {
    if ((l & 15) == 0) {
      if (absl::Status s = ReportProgress(progress, 0.45 + 0.15 * l / nb, "connection_points");
          !s.ok()) {
        return s;
      }
    }
    const Ball& b = balls[l];
    Vector3d x = b.centre;
    if (end_tip[l] >= 0) {
      const Vector3d tip = V[end_tip[l]];
      const Vector3d d = tip - b.centre;
      const double len = d.norm();
      if (len > 0) {
        const Vector3d u = d / len;
        const double step = 0.1 * b.radius;
        for (double s = step; s < len; s += step) {
          const Vector3d y = b.centre + s * u;
          if (oracle.Distance(y) < options.end_radius_fraction * b.radius) break;
          if (!oracle.Inside(y)) break;
          const double limit = options.end_radius_fraction * b.radius;
          if (cut_distance(y, limit) < limit) break;
          x = y;
        }
      }
    } else {
      Vector3d f = oracle.Force(x, dirs, n_exp);
      double step = 0.15 * b.radius;
      for (int it = 0; it < options.force_iterations && f.norm() > 0; ++it) {
        const Vector3d y = x + step * f.normalized();
        if ((y - b.centre).norm() > 0.9 * b.radius) break;
        const Vector3d fy = oracle.Force(y, dirs, n_exp);
        if (fy.norm() >= f.norm()) {
          step *= 0.5;
          if (step < 0.02 * b.radius) break;
          continue;
        }
        x = y;
        f = fy;
      }
    }
    position[l] = x;
  }
  // Merge connection points that met.
  UnionFind merged(nb);
  for (int i = 0; i < nb; ++i) {
    if (end_tip[i] >= 0) continue;
    for (int j = i + 1; j < nb; ++j) {
      if (end_tip[j] >= 0) continue;
      const double lim = options.merge_fraction * std::min(balls[i].radius, balls[j].radius);
      if ((position[i] - position[j]).squaredNorm() < lim * lim) merged.Union(i, j);
    }
  }
  // Node per merged group (the representative is the lowest index = largest ball).
  std::vector<int> node_of(nb, -1);
  std::vector<int> node_ball;
  for (int l = 0; l < nb; ++l) {
    const int r = merged.Find(l);
    if (node_of[r] < 0) {
      node_of[r] = static_cast<int>(node_ball.size());
      node_ball.push_back(r);
    }
    node_of[l] = node_of[r];
  }
  const int nn = static_cast<int>(node_ball.size());
  std::vector<int> node_faces(nn, 0);
  for (size_t i = 0; i < nf; ++i) {
    if (face_label[i] >= 0) ++node_faces[node_of[face_label[i]]];
  }
  std::vector<Vector3d> node_pos(nn);
  std::vector<char> node_end(nn, 0);
  for (int k = 0; k < nn; ++k) {
    node_pos[k] = position[node_ball[k]];
    node_end[k] = end_tip[node_ball[k]] >= 0;
  }
  stats->end_points = static_cast<int>(std::count(node_end.begin(), node_end.end(), 1));
  stats->connection_points = nn - stats->end_points;
  timer.Stage("connection_points");
  if (absl::Status s = ReportProgress(progress, 0.6, "joints"); !s.ok()) return s;

  // ---- 5b. Domain point connectivity (Definition 5): one link per connected piece of
  // the boundary between two domain surfaces.
  std::vector<Link> links;
  {
    std::map<std::pair<int, int>, std::vector<std::pair<uint32_t, uint32_t>>> boundary;
    for (const FacePair& p : adjacent) {
      const int la = face_label[p.f], lb = face_label[p.g];
      if (la < 0 || lb < 0) continue;
      int a = node_of[la], b = node_of[lb];
      if (a == b) continue;
      if (a > b) std::swap(a, b);
      boundary[{a, b}].emplace_back(p.a, p.b);
    }
    std::unordered_map<uint32_t, int> local;
    for (const auto& [pair, list] : boundary) {
      local.clear();
      for (const auto& e : list) {
        local.emplace(e.first, static_cast<int>(local.size()));
        local.emplace(e.second, static_cast<int>(local.size()));
      }
      UnionFind pieces(local.size());
      for (const auto& e : list) pieces.Union(local[e.first], local[e.second]);
      std::map<int, std::pair<Vector3d, double>> sums;  // piece -> (weighted sum, length)
      for (const auto& e : list) {
        const int r = pieces.Find(local[e.first]);
        const double len = (V[e.first] - V[e.second]).norm();
        auto& s = sums.try_emplace(r, Vector3d::Zero(), 0.0).first->second;
        s.first += 0.5 * len * (V[e.first] + V[e.second]);
        s.second += len;
      }
      for (const auto& [piece, s] : sums) {
        Link link;
        link.a = pair.first;
        link.b = pair.second;
        link.mid = s.second > 0 ? Vector3d(s.first / s.second)
                                : Vector3d(0.5 * (node_pos[link.a] + node_pos[link.b]));
        links.push_back(link);
      }
    }
  }
  stats->links_before_pruning = static_cast<int>(links.size());
  // Link cost: mean |F| along a -> mid -> b; a sample outside the mesh costs a lot.
  for (size_t i = 0; i < links.size(); ++i) {
    if ((i & 31) == 0) {
      if (absl::Status s = ReportProgress(progress, 0.6 + 0.1 * i / links.size(), "cycles");
          !s.ok()) {
        return s;
      }
    }
    Link& link = links[i];
    const Vector3d pa = node_pos[link.a], pb = node_pos[link.b];
    const Vector3d pts[3] = {0.5 * (pa + link.mid), link.mid, 0.5 * (link.mid + pb)};
    double sum = 0;
    for (const Vector3d& q : pts) {
      if (!oracle.Inside(q)) {
        sum += 1e6 / diagonal;
      } else {
        sum += oracle.Force(q, dirs, n_exp).norm();
      }
    }
    link.cost = sum / 3.0;
  }
  // ---- 6. Cycle pruning: minimum spanning forest by cost, then genus cycles back.
  std::vector<int> order(links.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](int x, int y) { return links[x].cost < links[y].cost; });
  {
    UnionFind forest(nn);
    std::vector<std::vector<std::pair<int, int>>> tree(nn);  // (neighbour, link)
    std::vector<int> rejected;
    for (int i : order) {
      if (forest.Union(links[i].a, links[i].b)) {
        links[i].keep = true;
        tree[links[i].a].emplace_back(links[i].b, i);
        tree[links[i].b].emplace_back(links[i].a, i);
      } else {
        rejected.push_back(i);
      }
    }
    int kept_cycles = 0;
    if (options.keep_genus_cycles) {
      for (int i : rejected) {
        if (kept_cycles >= genus) break;
        // Cycle = tree path a..b (BFS over kept links) + this link.
        const int a = links[i].a, b = links[i].b;
        std::vector<int> prev(nn, -2), prev_link(nn, -1);
        std::queue<int> q;
        q.push(a);
        prev[a] = -1;
        while (!q.empty() && prev[b] == -2) {
          const int x = q.front();
          q.pop();
          for (const auto& [y, li] : tree[x]) {
            if (prev[y] != -2) continue;
            prev[y] = x;
            prev_link[y] = li;
            q.push(y);
          }
        }
        if (prev[b] == -2) continue;
        std::vector<Vector3d> loop;
        for (int x = b; x != a; x = prev[x]) {
          loop.push_back(node_pos[x]);
          loop.push_back(links[prev_link[x]].mid);
        }
        loop.push_back(node_pos[a]);
        loop.push_back(links[i].mid);
        Vector3d o = Vector3d::Zero();
        for (const Vector3d& p : loop) o += p;
        o /= static_cast<double>(loop.size());
        // Contractible inside the shape if the fan from the centroid stays inside.
        bool outside = !oracle.Inside(o);
        for (size_t k = 0; k < loop.size() && !outside; ++k) {
          const Vector3d& p = loop[k];
          const Vector3d& r = loop[(k + 1) % loop.size()];
          for (int s = 1; s <= 4 && !outside; ++s) {
            for (int t = 0; t <= 4 - s && !outside; ++t) {
              const double u = s / 5.0, v = t / 5.0;
              outside = !oracle.Inside(o + u * (p - o) + v * (r - o));
            }
          }
        }
        if (!outside) continue;
        links[i].keep = true;
        tree[a].emplace_back(b, i);
        tree[b].emplace_back(a, i);
        ++kept_cycles;
      }
    }
    stats->cycles = kept_cycles;
  }
  // Leaves that are not end points are pruned (their surfaces join the neighbour).
  std::vector<int> degree(nn, 0);
  std::vector<std::vector<int>> node_links(nn);
  for (size_t i = 0; i < links.size(); ++i) {
    if (!links[i].keep) continue;
    ++degree[links[i].a];
    ++degree[links[i].b];
    node_links[links[i].a].push_back(static_cast<int>(i));
    node_links[links[i].b].push_back(static_cast<int>(i));
  }
  std::vector<char> alive(nn, 1);
  for (int k = 0; k < nn; ++k) alive[k] = node_faces[k] > 0;
  {
    std::vector<int> stack;
    for (int k = 0; k < nn; ++k) {
      if (degree[k] == 1 && !node_end[k]) stack.push_back(k);
    }
    while (!stack.empty()) {
      const int k = stack.back();
      stack.pop_back();
      if (!alive[k] || degree[k] != 1 || node_end[k]) continue;
      alive[k] = 0;
      for (int li : node_links[k]) {
        if (!links[li].keep) continue;
        links[li].keep = false;
        const int other = links[li].a == k ? links[li].b : links[li].a;
        --degree[k];
        --degree[other];
        if (degree[other] == 1 && !node_end[other]) stack.push_back(other);
      }
    }
  }
  // A node left without links is dropped unless it is alone in its mesh component (a
  // sphere-like part has a one-point skeleton).
  {
    std::vector<int> linked_in(nf, 0);
    for (int k = 0; k < nn; ++k) {
      if (alive[k] && degree[k] > 0) linked_in[comps.Find(balls[node_ball[k]].face)] = 1;
    }
    std::vector<int> single_in(nf, 0);
    for (int k = 0; k < nn; ++k) {
      if (!alive[k] || degree[k] > 0) continue;
      const int c = comps.Find(balls[node_ball[k]].face);
      if (linked_in[c] || single_in[c]) {
        alive[k] = 0;
      } else {
        single_in[c] = 1;
      }
    }
  }
  // A connection point (two links) lies where its ball's descent stopped, inside its own
  // ball: the small balls that fill the gaps next to the surface between large ones leave
  // their points near the surface, and a prong's ball that kept two links stays moved
  // tipwards. Each is centred in the plane normal to the line between its two
  // neighbours (CentreInPlane, no bound on the move: every step stays inside the current
  // empty ball). Joints and end points stay.
  if (options.centring_iterations > 0) {
    for (int k = 0; k < nn; ++k) {
      if (!alive[k] || degree[k] != 2) continue;
      Vector3d neighbour[2];
      int found = 0;
      for (int li : node_links[k]) {
        if (!links[li].keep || found == 2) continue;
        neighbour[found++] = node_pos[links[li].a == k ? links[li].b : links[li].a];
      }
      if (found != 2) continue;
      node_pos[k] = CentreWithOracle(oracle, node_pos[k], neighbour[1] - neighbour[0], kInf,
                                     options.centring_iterations);
    }
  }
  // A node left outside goes back to its ball's centre, inside when the ball was chosen.
  // On an open mesh a joint's or an end's place (a domain-surface centroid, a tipward
  // move) can lie where |winding number| < 1/2 with no surface in between: in the mouth
  // of a hole.
  for (int k = 0; k < nn; ++k) {
    if (!alive[k] || oracle.Inside(node_pos[k])) continue;
    const Vector3d& centre = balls[node_ball[k]].centre;
    if (oracle.Inside(centre)) {
      node_pos[k] = centre;
      ++stats->nodes_moved_inside;
    }
  }
  timer.Stage("joints_and_cycles");
  if (absl::Status s = ReportProgress(progress, 0.75, "refinement"); !s.ok()) return s;

  // ---- 7. Refinement: snake on planes perpendicular to each link.
  const double spacing = options.polyline_spacing * diagonal;
  Skeleton skeleton;
  skeleton.method = "dcg";
  std::vector<int> out_index(nn, -1);
  for (int k = 0; k < nn; ++k) {
    if (!alive[k]) continue;
    out_index[k] = static_cast<int>(skeleton.nodes.size());
    SkeletonNode node;
    node.position = node_pos[k];
    node.radius = oracle.Distance(node_pos[k]);
    skeleton.nodes.push_back(node);
  }
  int kept_links = 0;
  for (size_t i = 0; i < links.size(); ++i) {
    if (!links[i].keep) continue;
    ++kept_links;
    if ((kept_links & 7) == 0) {
      if (absl::Status s = ReportProgress(
              progress, 0.75 + 0.2 * kept_links / std::max<size_t>(1, links.size()), "refinement");
          !s.ok()) {
        return s;
      }
    }
    const Link& link = links[i];
    // The boundary centroid is the link's cutting-plane point when it lies well inside
    // (a ring around a limb); a boundary arc on a large part has its centroid near the
    // surface, and the straight segment is the better start for the snake.
    const double r_min = std::min(oracle.Distance(node_pos[link.a]), oracle.Distance(node_pos[link.b]));
    const bool via_mid = oracle.Inside(link.mid) && oracle.Distance(link.mid) >= 0.5 * r_min;
    // Sample spacing: the global one, finer on thin links (at most the smaller radius).
    const double link_spacing = std::max(1e-3 * diagonal, std::min(spacing, r_min));
    std::vector<Vector3d> line =
        via_mid ? Resample({node_pos[link.a], link.mid, node_pos[link.b]}, 2 * link_spacing, 64)
                : Resample({node_pos[link.a], node_pos[link.b]}, 2 * link_spacing, 64);
    for (int it = 0; it < options.snake_iterations && line.size() > 2; ++it) {
      std::vector<Vector3d> next = line;
      for (size_t j = 1; j + 1 < line.size(); ++j) {
        const Vector3d t = (line[j + 1] - line[j - 1]).normalized();
        const double d = oracle.Distance(line[j]);
        const Vector3d internal = 0.5 * (line[j - 1] + line[j + 1]) - line[j];
        const Vector3d external = oracle.Force(line[j], snake_dirs, n_exp) * (1.5 * d * d);
        Vector3d delta = options.snake_w1 * internal + options.snake_w2 * external;
        delta -= delta.dot(t) * t;
        const double len = delta.norm();
        if (len > 0.5 * d) delta *= 0.5 * d / len;
        next[j] = line[j] + delta;
      }
      line.swap(next);
    }
    // Centring: every interior point climbs the distance in its normal plane, at most its
    // own distance d away (it stays in its empty ball, so it cannot leave the limb for a
    // neighbouring part), then one pass of the snake's tension evens out the points'
    // independent moves (at most half the distance, as in the snake: it stays inside).
    const std::vector<Vector3d> snake_line = line;
    if (options.centring_iterations > 0 && line.size() > 2) {
      std::vector<Vector3d> moved = line;
      std::vector<double> moved_d(line.size(), 0);
      for (size_t j = 1; j + 1 < line.size(); ++j) {
        moved[j] = CentreWithOracle(oracle, line[j], line[j + 1] - line[j - 1],
                                    oracle.Distance(line[j]), options.centring_iterations,
                                    &moved_d[j]);
      }
      line = moved;
      for (size_t j = 1; j + 1 < line.size(); ++j) {
        const Vector3d t = (moved[j + 1] - moved[j - 1]).normalized();
        Vector3d delta = options.snake_w1 * (0.5 * (moved[j - 1] + moved[j + 1]) - moved[j]);
        delta -= delta.dot(t) * t;
        const double len = delta.norm();
        if (len > 0.5 * moved_d[j]) delta *= 0.5 * moved_d[j] / len;
        line[j] = moved[j] + delta;
      }
    }
    // Dense output and the final inside check. Every output point is inside at distance
    // d_i > 0 from the surface, and consecutive points are at most d_i + d_{i+1} apart,
    // so each segment lies in the union of two inside balls: the whole polyline (and any
    // resampling of it) is inside.
    std::vector<Vector3d> dense = Resample(line, 0.25 * link_spacing, 2000);
    const double r_end = std::max(1e-9 * diagonal,
                                  std::min(balls[node_ball[link.a]].radius,
                                           balls[node_ball[link.b]].radius));
    const double margin = 1e-3 * r_end;
    // Returns the point's distance after moving it inside if needed (0 if it failed).
    const Vector3d node_a = node_pos[link.a], node_b = node_pos[link.b];
    // The radius of a point's empty ball: its distance to the surface and, on an open
    // mesh, to the holes' discs (the inside test is |winding number| >= 1/2, whose level
    // 1/2 spans a planar hole exactly on its disc), 0 past a disc.
    auto clearance = [&](const Vector3d& p, double d) {
      const double dc = cut_distance(p, d);
      return dc < 0 ? 0.0 : std::min(d, dc);
    };
    auto make_inside = [&](Vector3d* p) {
      Vector3d closest;
      uint32_t face = 0;
      const double d = clearance(*p, oracle.Distance(*p, &closest, &face));
      if (d >= margin && oracle.Inside(*p)) return d;
      ++stats->moved_inside;
      // Inwards along the closest face's normal, else towards either end node (both
      // inside), in growing steps.
      const Vector3d dirs_in[3] = {-face_normal[face], (node_a - closest).normalized(),
                                   (node_b - closest).normalized()};
      const double reach[3] = {r_end, (node_a - closest).norm(), (node_b - closest).norm()};
      for (int k = 0; k < 3; ++k) {
        if (!dirs_in[k].allFinite()) continue;
        for (double delta = 0.005 * r_end; delta <= reach[k]; delta *= 1.5) {
          const Vector3d q = closest + delta * dirs_in[k];
          const double dq = clearance(q, oracle.Distance(q));
          if (dq >= (k == 0 ? 0.5 * delta : margin) && oracle.Inside(q)) {
            *p = q;
            return dq;
          }
        }
      }
      return 0.0;
    };
    // Covers a polyline (see above); returns the points and how many segments could not
    // be covered (0: the whole polyline is inside).
    auto cover = [&](std::vector<Vector3d> dense, int* give_ups) {
      *give_ups = 0;
      std::vector<double> dist(dense.size());
      dist.front() = clearance(dense.front(), oracle.Distance(dense.front()));
      dist.back() = clearance(dense.back(), oracle.Distance(dense.back()));
      std::vector<char> ok(dense.size(), 1);
      for (size_t j = 1; j + 1 < dense.size(); ++j) {
        dist[j] = make_inside(&dense[j]);
        ok[j] = dist[j] > 0;
      }
      std::vector<Vector3d> covered{dense.front()};
      std::vector<double> covered_d{dist.front()};
      for (size_t j = 1; j < dense.size(); ++j) {
        if (!ok[j]) continue;  // could not be moved inside: dropped
        // Bisect the segment from the last kept point until covered (bounded depth).
        std::vector<std::tuple<Vector3d, double, int>> todo{{dense[j], dist[j], 0}};
        while (!todo.empty()) {
          auto [q, dq, depth] = todo.back();
          const Vector3d p = covered.back();
          const double dp = covered_d.back();
          if ((q - p).norm() <= dp + dq) {
            covered.push_back(q);
            covered_d.push_back(dq);
            todo.pop_back();
            continue;
          }
          Vector3d m = 0.5 * (p + q);
          const double dm = depth >= 10 ? 0.0 : make_inside(&m);
          if (dm <= 0) {
            ++*give_ups;
            covered.push_back(q);  // give up on this piece (bounded work)
            covered_d.push_back(dq);
            todo.pop_back();
            continue;
          }
          todo.emplace_back(m, dm, depth + 1);
          std::get<2>(todo[todo.size() - 2]) = depth + 1;
        }
      }
      return covered;
    };
    // The centred polyline; if it cannot be covered, the snake's before centring, the
    // unrefined start, then the straight segment.
    int give_ups = 0;
    std::vector<Vector3d> covered = cover(dense, &give_ups);
    for (int attempt = 0; attempt < 3 && give_ups > 0; ++attempt) {
      if (attempt == 0 && snake_line == line) continue;
      const std::vector<Vector3d> start =
          attempt == 0             ? snake_line
          : attempt == 1 && via_mid ? std::vector<Vector3d>{node_a, link.mid, node_b}
                                    : std::vector<Vector3d>{node_a, node_b};
      int g = 0;
      std::vector<Vector3d> alt = cover(Resample(start, 0.25 * link_spacing, 2000), &g);
      if (g < give_ups) {
        covered.swap(alt);
        give_ups = g;
      }
    }
    stats->uncovered_segments += give_ups;
    dense.swap(covered);
    SkeletonEdge edge;
    edge.a = out_index[link.a];
    edge.b = out_index[link.b];
    edge.polyline = std::move(dense);
    skeleton.edges.push_back(std::move(edge));
  }
  stats->links = kept_links;
  AssignNodeTypes(&skeleton);
  timer.Stage("refinement");
  if (absl::Status s = ReportProgress(progress, 1.0, "done"); !s.ok()) return s;
  return skeleton;
}

}  // namespace

}  // namespace lightbone::skeleton
