// File: registration.cc
#include "common/reconstruct/registration.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <numeric>
#include <limits>
#include <random>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

namespace lightbone::reconstruct {
namespace {

Eigen::Matrix3d Skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d m;
  m << 0, -v.z(), v.y(), v.z(), 0, -v.x(), -v.y(), v.x(), 0;
  return m;
}

// exp of a twist (omega, v) as a rigid transform (rotation by Rodrigues, translation v
// rotated by the left Jacobian).
Eigen::Matrix4d ExpTwist(const Eigen::Matrix<double, 6, 1>& xi) {
  const Eigen::Vector3d w = xi.head<3>(), v = xi.tail<3>();
  const double th = w.norm();
  Eigen::Matrix3d r = Eigen::Matrix3d::Identity(), jl = Eigen::Matrix3d::Identity();
  if (th > 1e-12) {
    const Eigen::Matrix3d k = Skew(w / th);
    r += std::sin(th) * k + (1 - std::cos(th)) * k * k;
    jl += (1 - std::cos(th)) / th * k + (th - std::sin(th)) / th * k * k;
  }
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = r;
  t.topRightCorner<3, 1>() = jl * v;
  return t;
}

// log of a rigid transform as (omega, t) (translation kept as is: exact enough for the
// small residuals the pose graph sees).
Eigen::Matrix<double, 6, 1> LogApprox(const Eigen::Matrix4d& t) {
  Eigen::AngleAxisd aa(Eigen::Matrix3d(t.topLeftCorner<3, 3>()));
  Eigen::Matrix<double, 6, 1> xi;
  xi.head<3>() = aa.axis() * aa.angle();
  xi.tail<3>() = t.topRightCorner<3, 1>();
  return xi;
}

Eigen::Matrix4d InverseRigid(const Eigen::Matrix4d& t) {
  Eigen::Matrix4d inv = Eigen::Matrix4d::Identity();
  inv.topLeftCorner<3, 3>() = t.topLeftCorner<3, 3>().transpose();
  inv.topRightCorner<3, 1>() = -t.topLeftCorner<3, 3>().transpose() * t.topRightCorner<3, 1>();
  return inv;
}

// Adjoint of T for twists ordered (omega, v).
Eigen::Matrix<double, 6, 6> Adjoint(const Eigen::Matrix4d& t) {
  Eigen::Matrix<double, 6, 6> a = Eigen::Matrix<double, 6, 6>::Zero();
  const Eigen::Matrix3d r = t.topLeftCorner<3, 3>();
  a.topLeftCorner<3, 3>() = r;
  a.bottomRightCorner<3, 3>() = r;
  a.bottomLeftCorner<3, 3>() = Skew(t.topRightCorner<3, 1>()) * r;
  return a;
}

// Least-squares rigid transform mapping src[i] -> dst[i] (Kabsch/Umeyama without scale).
Eigen::Matrix4d Kabsch(const std::vector<Eigen::Vector3d>& src,
                       const std::vector<Eigen::Vector3d>& dst) {
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < src.size(); ++i) {
    cs += src[i];
    cd += dst[i];
  }
  cs /= double(src.size());
  cd /= double(src.size());
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < src.size(); ++i) h += (src[i] - cs) * (dst[i] - cd).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  if ((svd.matrixV() * svd.matrixU().transpose()).determinant() < 0) d(2, 2) = -1;
  const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = r;
  t.topRightCorner<3, 1>() = cd - r * cs;
  return t;
}

}  // namespace

double MedianSpacing(const Cloud& points) {
  if (points.size() < 2) return 0;
  KdTree tree(points);
  std::vector<float> d;
  const size_t step = std::max<size_t>(1, points.size() / 2000);
  std::vector<std::pair<float, int>> nn;
  for (size_t i = 0; i < points.size(); i += step) {
    tree.KNearest(points[i], 2, std::numeric_limits<float>::max(), &nn);
    if (nn.size() == 2) d.push_back(std::sqrt(nn[1].first));
  }
  if (d.empty()) return 0;
  std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
  return d[d.size() / 2];
}

Cloud EstimateNormals(const Cloud& points, const KdTree& tree, int k,
                      const Eigen::Vector3f& viewpoint) {
  Cloud normals(points.size(), Eigen::Vector3f::Zero());
  std::vector<std::pair<float, int>> nn;
  for (size_t i = 0; i < points.size(); ++i) {
    tree.KNearest(points[i], k, std::numeric_limits<float>::max(), &nn);
    Eigen::Vector3f n(0, 0, 1);
    if (nn.size() >= 3) {
      Eigen::Vector3d mean = Eigen::Vector3d::Zero();
      for (const auto& [d2, j] : nn) mean += points[j].cast<double>();
      mean /= double(nn.size());
      Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();
      for (const auto& [d2, j] : nn) {
        const Eigen::Vector3d d = points[j].cast<double>() - mean;
        cov += d * d.transpose();
      }
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es;
      es.computeDirect(cov);
      n = es.eigenvectors().col(0).cast<float>().normalized();
    } else {
      n = (viewpoint - points[i]).normalized();
    }
    if (n.dot(viewpoint - points[i]) < 0) n = -n;
    normals[i] = n;
  }
  return normals;
}

void VoxelDownsample(const Cloud& points, const Cloud& normals, double voxel, Cloud* out_points,
                     Cloud* out_normals) {
  out_points->clear();
  if (out_normals) out_normals->clear();
  if (points.empty()) return;
  Eigen::Vector3f lo = points[0];
  for (const auto& p : points) lo = lo.cwiseMin(p);
  std::vector<std::pair<uint64_t, uint32_t>> keys(points.size());
  const float inv = float(1.0 / voxel);
  for (size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3f q = (points[i] - lo) * inv;
    const uint64_t x = uint64_t(q.x()), y = uint64_t(q.y()), z = uint64_t(q.z());
    keys[i] = {(x << 42) | (y << 21) | z, uint32_t(i)};
  }
  std::sort(keys.begin(), keys.end());
  const bool with_normals = out_normals != nullptr && normals.size() == points.size();
  for (size_t i = 0; i < keys.size();) {
    size_t j = i;
    Eigen::Vector3d sp = Eigen::Vector3d::Zero(), sn = Eigen::Vector3d::Zero();
    while (j < keys.size() && keys[j].first == keys[i].first) {
      sp += points[keys[j].second].cast<double>();
      if (with_normals) sn += normals[keys[j].second].cast<double>();
      ++j;
    }
    out_points->push_back((sp / double(j - i)).cast<float>());
    if (with_normals) {
      out_normals->push_back(sn.norm() > 0 ? Eigen::Vector3f(sn.normalized().cast<float>())
                                           : normals[keys[i].second]);
    }
    i = j;
  }
}

std::vector<Eigen::Matrix<float, 33, 1>> ComputeFpfh(const Cloud& points, const Cloud& normals,
                                                     const KdTree& tree, double radius) {
  using Hist = Eigen::Matrix<float, 33, 1>;
  const size_t n = points.size();
  std::vector<Hist> spfh(n, Hist::Zero());
  std::vector<std::vector<int>> neighbours(n);
  for (size_t i = 0; i < n; ++i) {
    tree.Radius(points[i], float(radius), &neighbours[i]);
    const Eigen::Vector3f& p1 = points[i];
    const Eigen::Vector3f& n1 = normals[i];
    int count = 0;
    for (int j : neighbours[i]) {
      if (j == int(i)) continue;
      Eigen::Vector3f ps = p1, ns = n1, pt = points[j], nt = normals[j];
      Eigen::Vector3f d = pt - ps;
      const float len = d.norm();
      if (len <= 0) continue;
      d /= len;
      // The frame's source is the point whose normal makes the smaller angle with the
      // line (Rusu 2009, sec. III).
      if (std::acos(std::clamp(ns.dot(d), -1.f, 1.f)) >
          std::acos(std::clamp(-nt.dot(d), -1.f, 1.f))) {
        std::swap(ps, pt);
        std::swap(ns, nt);
        d = -d;
      }
      const Eigen::Vector3f u = ns;
      Eigen::Vector3f v = d.cross(u);
      const float vn = v.norm();
      if (vn < 1e-9f) continue;
      v /= vn;
      const Eigen::Vector3f w = u.cross(v);
      const float alpha = v.dot(nt);
      const float phi = u.dot(d);
      const float theta = std::atan2(w.dot(nt), u.dot(nt));
      auto bin = [](float x, float lo, float hi) {
        int b = int(std::floor((x - lo) / (hi - lo) * 11.f));
        return std::clamp(b, 0, 10);
      };
      spfh[i][bin(alpha, -1, 1)] += 1;
      spfh[i][11 + bin(phi, -1, 1)] += 1;
      spfh[i][22 + bin(theta, -float(M_PI), float(M_PI))] += 1;
      ++count;
    }
    if (count > 0) spfh[i] *= 100.f / float(count);
  }
  std::vector<Hist> fpfh(n, Hist::Zero());
  for (size_t i = 0; i < n; ++i) {
    Hist h = spfh[i];
    Hist acc = Hist::Zero();
    double wsum = 0;
    for (int j : neighbours[i]) {
      if (j == int(i)) continue;
      const float dist = (points[j] - points[i]).norm();
      if (dist <= 0) continue;
      acc += spfh[j] / dist;
      wsum += 1.0 / dist;
    }
    if (wsum > 0) h += acc / float(wsum);
    // Each of the three sub-histograms sums to 100.
    for (int s = 0; s < 3; ++s) {
      const float sum = h.segment<11>(11 * s).sum();
      if (sum > 0) h.segment<11>(11 * s) *= 100.f / sum;
    }
    fpfh[i] = h;
  }
  return fpfh;
}

CoarseResult CoarseAlign(const Cloud& source, const std::vector<Eigen::Matrix<float, 33, 1>>& fs,
                         const Cloud& target, const std::vector<Eigen::Matrix<float, 33, 1>>& ft,
                         const KdTree& target_tree, double inlier_dist, int iterations,
                         uint32_t seed) {
  CoarseResult result;
  const int ns = int(source.size()), nt = int(target.size());
  if (ns < 3 || nt < 3) return result;
  // Feature distances by matrix products over blocks of source rows:
  // |a|^2 + |b|^2 - 2 a.b; row and column minima in one contiguous pass.
  Eigen::MatrixXf a(33, ns), b(33, nt);
  for (int i = 0; i < ns; ++i) a.col(i) = fs[i];
  for (int j = 0; j < nt; ++j) b.col(j) = ft[j];
  const Eigen::VectorXf an = a.colwise().squaredNorm().transpose();
  const Eigen::VectorXf bn = b.colwise().squaredNorm().transpose();
  std::vector<int> best_t(ns, 0), best_s(nt, 0);
  std::vector<float> row_min(ns, std::numeric_limits<float>::max());
  std::vector<float> col_min(nt, std::numeric_limits<float>::max());
  constexpr int kBlock = 256;
  Eigen::MatrixXf d;
  for (int i0 = 0; i0 < ns; i0 += kBlock) {
    const int bs = std::min(kBlock, ns - i0);
    d.noalias() = a.middleCols(i0, bs).transpose() * b;  // bs x nt, column-major
    for (int j = 0; j < nt; ++j) {
      const float* col = d.data() + size_t(j) * bs;
      for (int r = 0; r < bs; ++r) {
        const float dist = an[i0 + r] + bn[j] - 2.f * col[r];
        if (dist < row_min[i0 + r]) {
          row_min[i0 + r] = dist;
          best_t[i0 + r] = j;
        }
        if (dist < col_min[j]) {
          col_min[j] = dist;
          best_s[j] = i0 + r;
        }
      }
    }
  }
  std::vector<std::pair<int, int>> matches;
  for (int i = 0; i < ns; ++i) {
    if (best_s[best_t[i]] == i) matches.emplace_back(i, best_t[i]);
  }
  result.matches = int(matches.size());
  if (matches.size() < 3) return result;

  std::mt19937 rng(seed);
  std::shuffle(matches.begin(), matches.end(), rng);
  std::vector<std::pair<Eigen::Vector3f, Eigen::Vector3f>> ms;
  ms.reserve(matches.size());
  for (const auto& [i, j] : matches) ms.emplace_back(source[i], target[j]);
  const float fd2 = float(inlier_dist * inlier_dist);
  std::uniform_int_distribution<int> pick(0, int(matches.size()) - 1);
  const double tuple_ratio = 0.9;
  const double d2 = inlier_dist * inlier_dist;
  int best_count = -1;
  Eigen::Matrix4d best = Eigen::Matrix4d::Identity();
  std::vector<Eigen::Vector3d> s3(3), t3(3);
  for (int it = 0; it < iterations; ++it) {
    int idx[3] = {pick(rng), pick(rng), pick(rng)};
    if (idx[0] == idx[1] || idx[1] == idx[2] || idx[0] == idx[2]) continue;
    bool ok = true;
    for (int k = 0; k < 3 && ok; ++k) {
      s3[k] = source[matches[idx[k]].first].cast<double>();
      t3[k] = target[matches[idx[k]].second].cast<double>();
    }
    for (int k = 0; k < 3 && ok; ++k) {
      const double ls = (s3[k] - s3[(k + 1) % 3]).norm();
      const double lt = (t3[k] - t3[(k + 1) % 3]).norm();
      if (ls < 3 * inlier_dist || lt < 3 * inlier_dist) ok = false;
      else if (std::min(ls, lt) < tuple_ratio * std::max(ls, lt)) ok = false;
    }
    if (!ok) continue;
    const Eigen::Matrix4d t = Kabsch(s3, t3);
    const Eigen::Matrix3f r = t.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f tr = t.topRightCorner<3, 1>().cast<float>();
    // Preemptive scoring: a hypothesis that explains too few of the first 64 (shuffled)
    // matches is not counted on all of them.
    int count = 0;
    const size_t pre = std::min<size_t>(64, ms.size());
    for (size_t m = 0; m < pre; ++m) {
      if ((r * ms[m].first + tr - ms[m].second).squaredNorm() < fd2) ++count;
    }
    if (count < 3 || count * int(ms.size()) < best_count * int(pre) / 2) continue;
    for (size_t m = pre; m < ms.size(); ++m) {
      if ((r * ms[m].first + tr - ms[m].second).squaredNorm() < fd2) ++count;
    }
    if (count > best_count) {
      best_count = count;
      best = t;
    }
  }
  if (best_count < 3) return result;
  // Refine on the matches that agree, then score on the whole downsampled source.
  for (int round = 0; round < 2; ++round) {
    std::vector<Eigen::Vector3d> s, t;
    const Eigen::Matrix3d r = best.topLeftCorner<3, 3>();
    const Eigen::Vector3d tr = best.topRightCorner<3, 1>();
    for (const auto& [i, j] : matches) {
      if ((r * source[i].cast<double>() + tr - target[j].cast<double>()).squaredNorm() < d2) {
        s.push_back(source[i].cast<double>());
        t.push_back(target[j].cast<double>());
      }
    }
    if (s.size() >= 3) best = Kabsch(s, t);
  }
  const Eigen::Matrix3f r = best.topLeftCorner<3, 3>().cast<float>();
  const Eigen::Vector3f tr = best.topRightCorner<3, 1>().cast<float>();
  int inliers = 0;
  for (const auto& p : source) {
    float dd;
    if (target_tree.Nearest(r * p + tr, float(d2), &dd) >= 0) ++inliers;
  }
  result.transform = best;
  result.inliers = inliers;
  result.inlier_fraction = double(inliers) / double(ns);
  return result;
}

IcpResult PointToPlaneIcp(const Cloud& source, const Cloud& source_normals, const Cloud& target,
                          const Cloud& target_normals, const KdTree& target_tree,
                          const Eigen::Matrix4d& initial, double max_dist, int iterations,
                          double tolerance) {
  IcpResult res;
  // Centroid and radius of the source: an update (omega, v) moves a source point p by
  // |omega x p + v| <= |omega x c + v| + |omega| radius.
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : source) centroid += p.cast<double>();
  if (!source.empty()) centroid /= double(source.size());
  double radius2 = 0;
  for (const auto& p : source) radius2 = std::max(radius2, (p.cast<double>() - centroid).squaredNorm());
  const double radius = std::sqrt(radius2);
  Eigen::Matrix4d t = initial;
  const float md2 = float(max_dist * max_dist);
  const float cos_limit = 0.5f;  // 60 degrees
  const bool src_normals = source_normals.size() == source.size();
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  for (int it = 0; it <= iterations; ++it) {
    const Eigen::Matrix3f r = t.topLeftCorner<3, 3>().cast<float>();
    const Eigen::Vector3f tr = t.topRightCorner<3, 1>().cast<float>();
    Mat6 h = Mat6::Zero();
    Vec6 g = Vec6::Zero();
    double sq = 0;
    int count = 0;
    for (size_t i = 0; i < source.size(); ++i) {
      const Eigen::Vector3f p = r * source[i] + tr;
      float d2;
      const int j = target_tree.Nearest(p, md2, &d2);
      if (j < 0) continue;
      const Eigen::Vector3f& n = target_normals[j];
      if (src_normals && (r * source_normals[i]).dot(n) < cos_limit) continue;
      const double e = double((p - target[j]).dot(n));
      Vec6 jac;
      const Eigen::Vector3d pd = p.cast<double>(), nd = n.cast<double>();
      jac.head<3>() = pd.cross(nd);
      jac.tail<3>() = nd;
      h.selfadjointView<Eigen::Lower>().rankUpdate(jac);
      g += jac * e;
      sq += e * e;
      ++count;
    }
    h = h.selfadjointView<Eigen::Lower>();
    res.correspondences = count;
    res.overlap = source.empty() ? 0 : double(count) / double(source.size());
    res.rmse = count > 0 ? std::sqrt(sq / count) : 0;
    res.information = h;
    if (count < 6 || it == iterations) break;
    const Vec6 xi = h.ldlt().solve(-g);
    if (!xi.allFinite()) break;
    const Eigen::Vector3d c = t.topLeftCorner<3, 3>() * centroid + t.topRightCorner<3, 1>();
    const double moved = (xi.head<3>().cross(c) + xi.tail<3>()).norm() + xi.head<3>().norm() * radius;
    t = ExpTwist(xi) * t;
    if (moved < tolerance ||
        (xi.head<3>().norm() < 1e-7 && xi.tail<3>().norm() < 1e-7 * (1 + max_dist))) {
      res.converged = true;
      // One more pass to report the statistics at the final transform.
      iterations = it + 1;
    }
  }
  res.transform = t;
  return res;
}

double OptimizePoseGraph(const std::vector<PoseGraphEdge>& edges,
                         std::vector<Eigen::Matrix4d>* poses, int iterations) {
  const int n = int(poses->size());
  using Mat6 = Eigen::Matrix<double, 6, 6>;
  using Vec6 = Eigen::Matrix<double, 6, 1>;
  auto cost_of = [&](const std::vector<Eigen::Matrix4d>& p) {
    double c = 0;
    for (const auto& e : edges) {
      const Vec6 r = LogApprox(InverseRigid(p[e.a]) * p[e.b] * InverseRigid(e.relative));
      c += r.dot(e.information * r);
    }
    return c;
  };
  double cost = cost_of(*poses);
  if (n <= 1) return cost;
  double lambda = 1e-6;
  for (int it = 0; it < iterations; ++it) {
    Eigen::MatrixXd h = Eigen::MatrixXd::Zero(6 * n, 6 * n);
    Eigen::VectorXd g = Eigen::VectorXd::Zero(6 * n);
    for (const auto& e : edges) {
      const Eigen::Matrix4d ta_inv = InverseRigid((*poses)[e.a]);
      const Vec6 r = LogApprox(ta_inv * (*poses)[e.b] * InverseRigid(e.relative));
      const Mat6 adj = Adjoint(ta_inv);
      // r(delta) ~ r + Ad(T_a^-1) (delta_b - delta_a) for left perturbations in the world.
      const Mat6 jb = adj, ja = -adj;
      const Mat6& info = e.information;
      h.block<6, 6>(6 * e.a, 6 * e.a) += ja.transpose() * info * ja;
      h.block<6, 6>(6 * e.a, 6 * e.b) += ja.transpose() * info * jb;
      h.block<6, 6>(6 * e.b, 6 * e.a) += jb.transpose() * info * ja;
      h.block<6, 6>(6 * e.b, 6 * e.b) += jb.transpose() * info * jb;
      g.segment<6>(6 * e.a) += ja.transpose() * info * r;
      g.segment<6>(6 * e.b) += jb.transpose() * info * r;
    }
    // Node 0 is fixed: solve for the others.
    const int m = 6 * (n - 1);
    Eigen::MatrixXd hr = h.bottomRightCorner(m, m);
    const Eigen::VectorXd gr = g.tail(m);
    bool improved = false;
    for (int tries = 0; tries < 10; ++tries) {
      Eigen::MatrixXd damped = hr;
      damped.diagonal() += lambda * (hr.diagonal().array() + 1e-12).matrix();
      const Eigen::VectorXd dx = damped.ldlt().solve(-gr);
      if (!dx.allFinite()) break;
      std::vector<Eigen::Matrix4d> trial = *poses;
      for (int i = 1; i < n; ++i) trial[i] = ExpTwist(dx.segment<6>(6 * (i - 1))) * trial[i];
      const double c = cost_of(trial);
      if (c < cost) {
        const bool tiny = cost - c < 1e-12 * (1 + cost);
        *poses = trial;
        cost = c;
        lambda = std::max(lambda * 0.1, 1e-12);
        improved = !tiny;
        break;
      }
      lambda *= 10;
    }
    if (!improved) break;
  }
  return cost;
}

}  // namespace lightbone::reconstruct
