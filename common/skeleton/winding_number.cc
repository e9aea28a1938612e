// File: winding_number.cc
#include "common/skeleton/winding_number.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include <Eigen/Geometry>

#include "common/mesh/topology.h"
#include "common/skeleton/dcg_bvh.h"

namespace lightbone::skeleton {
namespace {

constexpr int kLeafSize = 16;

Eigen::Vector3d V(const mesh::Vec3& v) { return Eigen::Vector3d(v[0], v[1], v[2]); }

// Signed solid angle of triangle (a, b, c) seen from the origin (Van Oosterom and
// Strackee): positive when the triangle's normal (b - a) x (c - a) points away from it.
inline double SolidAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                         const Eigen::Vector3d& c) {
  const double la = a.norm(), lb = b.norm(), lc = c.norm();
  const double det = a.dot(b.cross(c));
  const double den = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
  return 2 * std::atan2(det, den);
}

// atan2(y, x) in [-pi, pi] without branches (so that a loop of them vectorizes): octant
// reduction to t = min / max in [0, 1], then t > tan(pi/8) to (t - 1) / (t + 1) (plus
// pi/4), where atan(t) = t + t^3 P(t^2) with P of degree 5, fitted here by weighted least
// squares on Chebyshev nodes of [0, tan^2(pi/8)]: relative error below 3e-11 over the
// range (std::atan as the reference), far below the far-field expansion's (>= 7e-6 at
// beta = 8). atan2(0, 0) = 0.
inline double FastAtan2(double y, double x) {
  constexpr double kTanPi8 = 0.41421356237309503;
  const double ay = std::abs(y), ax = std::abs(x);
  const double hi = std::max(ay, ax), lo = std::min(ay, ax);
  const double t0 = lo / std::max(hi, std::numeric_limits<double>::min());  // 0 / tiny = 0
  const double t1 = (t0 - 1) / (t0 + 1);  // both computed: a select, not a branch
  const bool shift = t0 > kTanPi8;
  const double t = shift ? t1 : t0;
  const double u = t * t;
  double poly = 0.047345510917283652;
  poly = poly * u - 0.084713367406351353;
  poly = poly * u + 0.11043730597356963;
  poly = poly * u - 0.14281921623883342;
  poly = poly * u + 0.19999900460292572;
  poly = poly * u - 0.33333332452206388;
  double r = t + t * u * poly + (shift ? M_PI / 4 : 0.0);
  r = ay > ax ? M_PI / 2 - r : r;
  r = x < 0 ? M_PI - r : r;
  return std::copysign(r, y);
}

// Symmetric 3x3 storage: xx yy zz xy xz yz.
inline int Sym(int j, int k) {
  static constexpr int kIndex[3][3] = {{0, 3, 4}, {3, 1, 5}, {4, 5, 2}};
  return kIndex[j][k];
}

}  // namespace

double BruteForceWindingNumber(const mesh::TriangleMesh& m, const Eigen::Vector3d& p) {
  double sum = 0;
  for (const mesh::Face& f : m.faces) {
    sum += SolidAngle(V(m.vertices[f[0]]) - p, V(m.vertices[f[1]]) - p, V(m.vertices[f[2]]) - p);
  }
  return sum / (4 * M_PI);
}

WindingNumber::WindingNumber(const mesh::TriangleMesh& mesh, double beta)
    : mesh_(&mesh), beta_(beta > 1 ? beta : 2.0) {
  const size_t nf = mesh.faces.size();
  a_.resize(nf);
  b_.resize(nf);
  c_.resize(nf);
  for (size_t f = 0; f < nf; ++f) {
    a_[f] = V(mesh.vertices[mesh.faces[f][0]]);
    b_[f] = V(mesh.vertices[mesh.faces[f][1]]);
    c_[f] = V(mesh.vertices[mesh.faces[f][2]]);
  }
  order_.resize(nf);
  std::iota(order_.begin(), order_.end(), 0u);
  if (nf == 0) return;
  centroid_.resize(nf);
  for (size_t f = 0; f < nf; ++f) centroid_[f] = (a_[f] + b_[f] + c_[f]) / 3;
  // Median splits leave at least kLeafSize / 2 faces in a leaf.
  nodes_.reserve(2 * (nf / (kLeafSize / 2) + 1));
  Build(0, static_cast<int>(nf));
  centroid_.clear();
  centroid_.shrink_to_fit();
  // Leaf-ordered coordinates, one array per coordinate (ax, ay, az, bx, ..., cz).
  leaf_xyz_.resize(9 * nf);
  for (size_t i = 0; i < nf; ++i) {
    const uint32_t f = order_[i];
    for (int k = 0; k < 3; ++k) {
      leaf_xyz_[k * nf + i] = a_[f][k];
      leaf_xyz_[(3 + k) * nf + i] = b_[f][k];
      leaf_xyz_[(6 + k) * nf + i] = c_[f][k];
    }
  }
  // The per-face copies served the build only; queries read leaf_xyz_.
  for (std::vector<Eigen::Vector3d>* v : {&a_, &b_, &c_}) {
    v->clear();
    v->shrink_to_fit();
  }
}

int WindingNumber::Build(int begin, int end) {
  const int index = static_cast<int>(nodes_.size());
  nodes_.emplace_back();
  if (end - begin <= kLeafSize) {
    Node node;
    node.first = begin;
    node.count = end - begin;
    // Area-weighted centre (the plain mean of the centroids if every triangle is
    // degenerate).
    Eigen::Vector3d weighted = Eigen::Vector3d::Zero(), plain = Eigen::Vector3d::Zero();
    double area = 0;
    for (int i = begin; i < end; ++i) {
      const uint32_t f = order_[i];
      const Eigen::Vector3d centroid = (a_[f] + b_[f] + c_[f]) / 3;
      const double af = 0.5 * (b_[f] - a_[f]).cross(c_[f] - a_[f]).norm();
      weighted += af * centroid;
      plain += centroid;
      area += af;
    }
    node.area = area;
    node.centre = area > 0 ? Eigen::Vector3d(weighted / area)
                           : Eigen::Vector3d(plain / std::max(1, end - begin));
    std::fill(std::begin(node.n), std::end(node.n), 0.0);
    std::fill(std::begin(node.m), std::end(node.m), 0.0);
    std::fill(std::begin(node.q), std::end(node.q), 0.0);
    for (int i = begin; i < end; ++i) {
      const uint32_t f = order_[i];
      const Eigen::Vector3d e[3] = {a_[f] - node.centre, b_[f] - node.centre, c_[f] - node.centre};
      for (const Eigen::Vector3d& x : e) node.radius = std::max(node.radius, x.norm());
      // Area vector a_t n_t; int_t d = a_t (centroid - p); int_t d d^T = (a_t / 12)
      // (sum_v e_v e_v^T + s s^T) with e_v = v - p and s = sum_v e_v.
      const Eigen::Vector3d an = 0.5 * (e[1] - e[0]).cross(e[2] - e[0]);
      const Eigen::Vector3d s = e[0] + e[1] + e[2];
      Eigen::Matrix3d c2 = s * s.transpose();
      for (const Eigen::Vector3d& x : e) c2 += x * x.transpose();
      const double af = an.norm();
      c2 *= af / 12;
      const Eigen::Vector3d first = (af / 3) * s;  // a_t (centroid - p)
      for (int j = 0; j < 3; ++j) {
        node.n[j] += an[j];
        for (int k = 0; k < 3; ++k) node.m[3 * j + k] += first[j] * (af > 0 ? an[k] / af : 0);
      }
      if (af > 0) {
        const Eigen::Vector3d unit = an / af;
        for (int i2 = 0; i2 < 3; ++i2)
          for (int j = 0; j < 3; ++j)
            for (int k = j; k < 3; ++k) node.q[6 * i2 + Sym(j, k)] += unit[i2] * c2(j, k);
      }
    }
    nodes_[index] = node;
    return index;
  }
  // Median split of the centroids along the longest axis of their box.
  Eigen::AlignedBox3d box;
  for (int i = begin; i < end; ++i) box.extend(centroid_[order_[i]]);
  int axis = 0;
  box.diagonal().maxCoeff(&axis);
  const int mid = begin + (end - begin) / 2;
  std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                   [&](uint32_t x, uint32_t y) { return centroid_[x][axis] < centroid_[y][axis]; });
  const int left = Build(begin, mid);
  const int right = Build(mid, end);
  const Node& l = nodes_[left];
  const Node& r = nodes_[right];
  Node node;
  node.first = right;
  node.count = 0;
  node.area = l.area + r.area;
  node.centre = node.area > 0 ? Eigen::Vector3d((l.area * l.centre + r.area * r.centre) / node.area)
                              : Eigen::Vector3d(0.5 * (l.centre + r.centre));
  node.radius = std::max((l.centre - node.centre).norm() + l.radius,
                         (r.centre - node.centre).norm() + r.radius);
  std::fill(std::begin(node.n), std::end(node.n), 0.0);
  std::fill(std::begin(node.m), std::end(node.m), 0.0);
  std::fill(std::begin(node.q), std::end(node.q), 0.0);
  // Moments about the new centre: with delta = child centre - centre,
  //   M'_jk = M_jk + delta_j N_k,
  //   Q'_ijk = Q_ijk + delta_k M_ji + delta_j M_ki + delta_j delta_k N_i.
  for (const Node* child : {&l, &r}) {
    const Eigen::Vector3d delta = child->centre - node.centre;
    for (int i = 0; i < 3; ++i) node.n[i] += child->n[i];
    for (int j = 0; j < 3; ++j)
      for (int k = 0; k < 3; ++k) node.m[3 * j + k] += child->m[3 * j + k] + delta[j] * child->n[k];
    for (int i = 0; i < 3; ++i)
      for (int j = 0; j < 3; ++j)
        for (int k = j; k < 3; ++k) {
          node.q[6 * i + Sym(j, k)] += child->q[6 * i + Sym(j, k)] +
                                       delta[k] * child->m[3 * j + i] +
                                       delta[j] * child->m[3 * k + i] +
                                       delta[j] * delta[k] * child->n[i];
        }
  }
  nodes_[index] = node;
  return index;
}

double WindingNumber::Evaluate(const Eigen::Vector3d& p) const { return Evaluate(p, beta_); }

double WindingNumber::Evaluate(const Eigen::Vector3d& p, double beta) const {
  if (nodes_.empty()) return 0;
  double sum = 0;  // solid angle
  // Median splits: depth <= log2(faces) + 1, and the stack holds at most depth + 1.
  int stack[256];
  int top = 0;
  stack[top++] = 0;
  const double beta2 = beta * beta;
  while (top > 0) {
    const Node& node = nodes_[stack[--top]];
    const Eigen::Vector3d r = node.centre - p;  // from the point to the cluster
    const double d2 = r.squaredNorm();
    if (d2 > beta2 * node.radius * node.radius) {
      // Far field: Taylor expansion of g(r + d) = (r + d) / |r + d|^3 about d = 0, dotted
      // with the normals and integrated: g(r).N + Dg(r) : M + 1/2 D2g(r) : Q.
      const double inv = 1 / std::sqrt(d2);
      const double inv2 = inv * inv;
      const double inv3 = inv2 * inv;
      const double inv5 = inv3 * inv2;
      const double inv7 = inv5 * inv2;
      const double rn = r[0] * node.n[0] + r[1] * node.n[1] + r[2] * node.n[2];
      double trace_m = node.m[0] + node.m[4] + node.m[8];
      double rmr = 0;
      for (int j = 0; j < 3; ++j)
        for (int k = 0; k < 3; ++k) rmr += r[j] * node.m[3 * j + k] * r[k];
      double diag = 0, trace_q = 0, rqr = 0;
      for (int i = 0; i < 3; ++i) {
        const double* q = node.q + 6 * i;
        const double qr[3] = {q[0] * r[0] + q[3] * r[1] + q[4] * r[2],
                              q[3] * r[0] + q[1] * r[1] + q[5] * r[2],
                              q[4] * r[0] + q[5] * r[1] + q[2] * r[2]};
        diag += qr[i];
        trace_q += r[i] * (q[0] + q[1] + q[2]);
        rqr += r[i] * (r[0] * qr[0] + r[1] * qr[1] + r[2] * qr[2]);
      }
      // With r = centre - p and d = x - centre, x - p = r + d.
      sum += rn * inv3 + (trace_m * inv3 - 3 * rmr * inv5) +
             0.5 * (-3 * inv5 * (2 * diag + trace_q) + 15 * inv7 * rqr);
      continue;
    }
    if (node.count > 0) {
      // The exact solid angles of the leaf's triangles (SolidAngle's formula with
      // FastAtan2), from the leaf-ordered coordinates: a loop the compiler vectorizes.
      const double* v = leaf_xyz_.data();
      const size_t stride = order_.size();
      double angle[kLeafSize];
      const int first = node.first, count = node.count;
      for (int j = 0; j < count; ++j) {
        const int i = first + j;
        const double ax = v[i] - p[0], ay = v[stride + i] - p[1], az = v[2 * stride + i] - p[2];
        const double bx = v[3 * stride + i] - p[0], by = v[4 * stride + i] - p[1],
                     bz = v[5 * stride + i] - p[2];
        const double cx = v[6 * stride + i] - p[0], cy = v[7 * stride + i] - p[1],
                     cz = v[8 * stride + i] - p[2];
        const double la = std::sqrt(ax * ax + ay * ay + az * az);
        const double lb = std::sqrt(bx * bx + by * by + bz * bz);
        const double lc = std::sqrt(cx * cx + cy * cy + cz * cz);
        const double det = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx);
        const double den = la * lb * lc + (ax * bx + ay * by + az * bz) * lc +
                           (ax * cx + ay * cy + az * cz) * lb + (bx * cx + by * cy + bz * cz) * la;
        angle[j] = FastAtan2(det, den);
      }
      double leaf = 0;
      for (int j = 0; j < count; ++j) leaf += angle[j];
      sum += 2 * leaf;
      continue;
    }
    const int index = static_cast<int>(&node - nodes_.data());
    stack[top++] = node.first;
    stack[top++] = index + 1;
  }
  return sum / (4 * M_PI);
}

bool WindingNumber::Inside(const Eigen::Vector3d& p, bool* exact, bool* refined) const {
  if (exact != nullptr) *exact = false;
  if (refined != nullptr) *refined = false;
  const double w = std::abs(Evaluate(p));
  if (std::abs(w - 0.5) >= kExactBand) return w >= 0.5;
  // Near 1/2: again with the stricter acceptance ratio (error ~ beta^-4 smaller), then,
  // if still within kFineBand of 1/2, by brute force.
  if (refined != nullptr) *refined = true;
  const double fine = std::abs(Evaluate(p, std::max(kFineBeta, beta_)));
  if (std::abs(fine - 0.5) >= kFineBand) return fine >= 0.5;
  if (exact != nullptr) *exact = true;
  return std::abs(Exact(p)) >= 0.5;
}

void OpenMeshInside::FanRing(const mesh::TriangleMesh& mesh, const std::vector<uint32_t>& ring) {
  constexpr size_t kFanChunk = 16;
  // Fan triangles close the ring's halfedges ring[i] -> ring[i + 1]: (c, ring[i + 1], ring[i]).
  auto fan = [&](const std::vector<uint32_t>& r) {
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    for (uint32_t v : r) c += V(mesh.vertices[v]);
    c /= static_cast<double>(r.size());
    const uint32_t ci = static_cast<uint32_t>(fans_.vertices.size());
    fans_.vertices.push_back({static_cast<float>(c.x()), static_cast<float>(c.y()), static_cast<float>(c.z())});
    for (size_t i = 0; i < r.size(); ++i) {
      // Fan vertices copy the mesh's (float) positions exactly.
      const uint32_t a = static_cast<uint32_t>(fans_.vertices.size());
      fans_.vertices.push_back(mesh.vertices[r[(i + 1) % r.size()]]);
      fans_.vertices.push_back(mesh.vertices[r[i]]);
      fans_.faces.push_back({ci, a, a + 1});
    }
  };
  if (ring.size() <= kFanChunk) {
    fan(ring);
    return;
  }
  std::vector<uint32_t> coarse;  // the runs' first vertices
  for (size_t start = 0; start < ring.size(); start += kFanChunk) {
    const size_t end = std::min(start + kFanChunk, ring.size());  // run: start .. end (mod n)
    std::vector<uint32_t> run(ring.begin() + start, ring.begin() + end);
    run.push_back(ring[end % ring.size()]);  // closed by the chord end -> start
    fan(run);
    coarse.push_back(ring[start]);
  }
  // The runs' chords run end -> start; the coarse ring's halfedges start -> end cancel them.
  FanRing(mesh, coarse);
}

OpenMeshInside::OpenMeshInside(const mesh::TriangleMesh& mesh) : mesh_(&mesh) {
  const std::vector<uint32_t> id = mesh::PositionVertexIds(mesh);
  // Net multiplicity of every directed edge (u -> v counts +1 for (u, v), -1 for (v, u)).
  std::vector<std::pair<uint64_t, int>> net;
  net.reserve(3 * mesh.faces.size());
  for (const mesh::Face& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const uint32_t u = id[f[k]], v = id[f[(k + 1) % 3]];
      if (u == v) continue;
      net.emplace_back(u < v ? (uint64_t{u} << 32 | v) : (uint64_t{v} << 32 | u), u < v ? 1 : -1);
    }
  }
  std::sort(net.begin(), net.end());
  // An edge of two faces both running u -> v (or v -> u): inconsistent orientation.
  for (size_t i = 0; i < net.size();) {
    size_t j = i;
    int sum = 0;
    while (j < net.size() && net[j].first == net[i].first) sum += net[j++].second;
    if (j - i == 2 && sum != 0) oriented_ = false;
    i = j;
  }
  // Boundary halfedges: |net| copies of the uncancelled direction, as out-lists by vertex.
  std::vector<std::pair<uint32_t, uint32_t>> boundary;  // (from, to)
  for (size_t i = 0; i < net.size();) {
    size_t j = i;
    int sum = 0;
    while (j < net.size() && net[j].first == net[i].first) sum += net[j++].second;
    const uint32_t lo = static_cast<uint32_t>(net[i].first >> 32);
    const uint32_t hi = static_cast<uint32_t>(net[i].first & 0xffffffffu);
    for (int c = 0; c < std::abs(sum); ++c) boundary.emplace_back(sum > 0 ? lo : hi, sum > 0 ? hi : lo);
    i = j;
  }
  std::sort(boundary.begin(), boundary.end());
  // Closed walks along unused boundary halfedges (in-degree = out-degree everywhere: the
  // boundary of a 2-chain is a cycle); each gets a fan (c, to, from) from its centroid,
  // which cancels its halfedges, consecutive spokes cancelling each other.
  std::vector<char> used(boundary.size(), 0);
  std::vector<size_t> next_out(boundary.size());
  auto first_out = [&](uint32_t v) {
    return static_cast<size_t>(std::lower_bound(boundary.begin(), boundary.end(),
                                                std::pair<uint32_t, uint32_t>{v, 0}) -
                               boundary.begin());
  };
  bool closed_walks = true;
  for (size_t start = 0; start < boundary.size() && closed_walks; ++start) {
    if (used[start]) continue;
    std::vector<std::pair<uint32_t, uint32_t>> loop;
    size_t e = start;
    const uint32_t origin = boundary[start].first;
    for (;;) {
      used[e] = 1;
      loop.push_back(boundary[e]);
      const uint32_t at = boundary[e].second;
      if (at == origin) break;
      size_t k = first_out(at);
      while (k < boundary.size() && boundary[k].first == at && used[k]) ++k;
      if (k >= boundary.size() || boundary[k].first != at) {
        closed_walks = false;  // cannot happen for a 2-chain's boundary; kept as a guard
        break;
      }
      e = k;
    }
    if (!closed_walks) break;
    // The loop as a ring of mesh vertices; fanned in chunks so that every fan triangle
    // stays about as small as its chunk (one fan from the centroid of a long loop makes
    // slivers that all meet at one point, and the winding number's hierarchy cannot
    // bound them): a loop of at most kFanChunk edges is fanned from its centroid; a longer
    // one is cut into runs of kFanChunk edges, each closed by its chord and fanned, and
    // the ring of the runs' end points, whose chords cancel the runs', is fanned the
    // same way.
    std::vector<uint32_t> ring;
    ring.reserve(loop.size());
    for (const auto& h : loop) ring.push_back(h.first);
    FanRing(mesh, ring);
  }
  mesh_winding_ = std::make_unique<WindingNumber>(mesh);
  if (!closed_walks) {
    fans_ = {};
    return;
  }
  fan_winding_ = std::make_unique<WindingNumber>(fans_);
  // The closed 2-cycle for the rays: the mesh's faces and the fans, the fan centre in the
  // float position the fan's winding number sees.
  std::vector<Eigen::Vector3d> ta, tb, tc;
  std::vector<uint32_t> tid;
  auto add = [&](const mesh::TriangleMesh& m) {
    for (const mesh::Face& f : m.faces) {
      const Eigen::Vector3d a = V(m.vertices[f[0]]), b = V(m.vertices[f[1]]), c = V(m.vertices[f[2]]);
      if ((b - a).cross(c - a).squaredNorm() == 0) continue;  // no area: never crossed
      ta.push_back(a);
      tb.push_back(b);
      tc.push_back(c);
      tid.push_back(static_cast<uint32_t>(tid.size()));
    }
  };
  add(mesh);
  add(fans_);
  closed_ = std::make_unique<dcg_internal::TriangleBvh>(ta, tb, tc, tid);
}

OpenMeshInside::~OpenMeshInside() = default;

bool OpenMeshInside::Inside(const Eigen::Vector3d& p) const {
  if (closed_ != nullptr) {
    for (int r = 0; r < dcg_internal::kParityRays; ++r) {
      const Eigen::Vector3d& d = dcg_internal::ParityRayDirections()[r];
      int count = 0, winding = 0;
      if (!closed_->Crossings(p, d, &count, &winding)) continue;
      const double fan = fan_winding_->Evaluate(p);
      double w = std::abs(winding - fan);
      if (std::abs(w - 0.5) < WindingNumber::kExactBand) {
        // First the finer hierarchy, as WindingNumber::Inside does (its error bound
        // holds for the fans as for any triangles); still within kFineBand of 1/2, every
        // fan triangle's exact solid angle (no far field: the hierarchy's leaves,
        // vectorized), equal to the brute force's sum within ~1e-10. (The sum alone, for
        // every point within kExactBand, cost O(fan triangles) per point: 43 s for the
        // DCG of a palm of open leaves, 13 s with this step.)
        w = std::abs(winding - fan_winding_->Evaluate(p, WindingNumber::kFineBeta));
        if (!(std::abs(w - 0.5) < WindingNumber::kFineBand)) return w >= 0.5;
        w = std::abs(winding - fan_winding_->Evaluate(p, std::numeric_limits<double>::infinity()));
      }
      return w >= 0.5;
    }
  }
  return mesh_winding_->Inside(p);
}

}  // namespace lightbone::skeleton
