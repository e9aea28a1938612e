// File: signature.cc
#include "common/skeleton/signature.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <utility>

#include "absl/strings/str_cat.h"

namespace lightbone::skeleton {
namespace {

// Median of `v` (upper median of an even count); `fallback` when empty or not positive.
double PositiveMedian(std::vector<double> v, double fallback) {
  if (v.empty()) return fallback;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  const double m = v[v.size() / 2];
  return m > 0 && std::isfinite(m) ? m : fallback;
}

}  // namespace

absl::StatusOr<SkeletonSignature> ComputeSignature(const Skeleton& s, double diagonal) {
  if (!(diagonal > 0) || !std::isfinite(diagonal)) {
    return absl::InvalidArgumentError(
        absl::StrCat("skeleton signature: the mesh diagonal ", diagonal, " is not positive"));
  }
  // Polylines as segments (an edge without points is the straight segment of its nodes).
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector3d>> segs;
  for (const SkeletonEdge& e : s.edges) {
    if (e.a < 0 || e.b < 0 || e.a >= static_cast<int>(s.nodes.size()) ||
        e.b >= static_cast<int>(s.nodes.size())) {
      return absl::InvalidArgumentError("skeleton signature: an edge names a node that does not exist");
    }
    const std::vector<Eigen::Vector3d>& p = e.polyline;
    if (p.size() < 2) {
      segs.push_back({s.nodes[e.a].position, s.nodes[e.b].position});
      continue;
    }
    for (size_t i = 0; i + 1 < p.size(); ++i) segs.push_back({p[i], p[i + 1]});
  }
  double length = 0;
  for (const auto& [a, b] : segs) length += (b - a).norm();
  if (!(length > 0) || !std::isfinite(length)) {
    return absl::InvalidArgumentError("skeleton signature: the skeleton has no length");
  }
  // kSignaturePoints points at equal arc-length steps (mid-step positions).
  std::vector<Eigen::Vector3d> pts;
  pts.reserve(kSignaturePoints);
  const double step = length / kSignaturePoints;
  double at = 0.5 * step, run = 0;
  for (const auto& [a, b] : segs) {
    const double len = (b - a).norm();
    while (at <= run + len && static_cast<int>(pts.size()) < kSignaturePoints) {
      pts.push_back(a + (b - a) * (len > 0 ? (at - run) / len : 0.0));
      at += step;
    }
    run += len;
  }
  SkeletonSignature out;
  std::vector<double> dist;
  dist.reserve(pts.size() * (pts.size() - 1) / 2);
  for (size_t i = 0; i < pts.size(); ++i)
    for (size_t j = i + 1; j < pts.size(); ++j) dist.push_back((pts[i] - pts[j]).norm());
  const double mean =
      dist.empty() ? 0 : std::accumulate(dist.begin(), dist.end(), 0.0) / dist.size();
  if (mean > 0) {
    for (double d : dist) {
      const int b = std::min(kSignatureBins - 1, static_cast<int>(d / mean / 3.0 * kSignatureBins));
      out.d2[b] += 1.0 / dist.size();
    }
  }
  int ends = 0, joints = 0;
  double radius = 0;
  for (const SkeletonNode& n : s.nodes) {
    ends += n.type == NodeType::kEnd;
    joints += n.type == NodeType::kJoint;
    if (std::isfinite(n.radius)) radius += std::max(0.0, n.radius);
  }
  radius /= std::max<size_t>(1, s.nodes.size());
  // Independent cycles: E - V + components (union-find over the node graph).
  std::vector<int> parent(s.nodes.size());
  std::iota(parent.begin(), parent.end(), 0);
  const auto find = [&](int x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  int components = static_cast<int>(s.nodes.size());
  for (const SkeletonEdge& e : s.edges) {
    const int a = find(e.a), b = find(e.b);
    if (a != b) {
      parent[a] = b;
      --components;
    }
  }
  const int cycles =
      static_cast<int>(s.edges.size()) - static_cast<int>(s.nodes.size()) + components;
  out.scalars = {std::log1p(ends), std::log1p(joints), std::log1p(std::max(0, cycles)),
                 std::log(length / diagonal),
                 std::log(std::max(radius, 1e-9 * diagonal) / diagonal)};
  return out;
}

absl::StatusOr<SkeletonSignature> ComputeSignature(const Skeleton& s,
                                                   const mesh::TriangleMesh& mesh) {
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const mesh::Face& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      if (f[k] >= mesh.vertices.size()) {
        return absl::InvalidArgumentError("skeleton signature: a face names a vertex that does not exist");
      }
      const mesh::Vec3& v = mesh.vertices[f[k]];
      const Eigen::Vector3d p(v[0], v[1], v[2]);
      lo = lo.cwiseMin(p);
      hi = hi.cwiseMax(p);
    }
  }
  return ComputeSignature(s, mesh.faces.empty() ? 0.0 : (hi - lo).norm());
}

std::vector<float> EncodeSignature(const SkeletonSignature& s) {
  std::vector<float> v;
  v.reserve(kSignatureValues);
  for (double x : s.d2) v.push_back(static_cast<float>(x));
  for (double x : s.scalars) v.push_back(static_cast<float>(x));
  return v;
}

absl::StatusOr<SkeletonSignature> DecodeSignature(absl::Span<const float> values,
                                                  uint32_t version) {
  if (version != kSignatureVersion) {
    return absl::InvalidArgumentError(absl::StrCat("skeleton signature version ", version,
                                                   " is not ", kSignatureVersion));
  }
  if (values.size() != kSignatureValues) {
    return absl::InvalidArgumentError(absl::StrCat("skeleton signature has ", values.size(),
                                                   " values, not ", kSignatureValues));
  }
  SkeletonSignature s;
  for (int k = 0; k < kSignatureValues; ++k) {
    const double x = values[k];
    if (!std::isfinite(x) || (k < kSignatureBins && (x < 0 || x > 1))) {
      return absl::InvalidArgumentError(
          absl::StrCat("skeleton signature value ", k, " (", x, ") is out of range"));
    }
    (k < kSignatureBins ? s.d2[k] : s.scalars[k - kSignatureBins]) = x;
  }
  return s;
}

std::vector<CombinedDistance> CombinedDistances(const SkeletonSignature& query,
                                                absl::Span<const RankCandidate> candidates,
                                                const CombinedRankOptions& options) {
  const size_t n = candidates.size();
  std::vector<CombinedDistance> out(n);
  std::vector<double> lfd(n);
  for (size_t i = 0; i < n; ++i) lfd[i] = candidates[i].lfd;
  const double lfd_median = PositiveMedian(lfd, 1.0);
  // Scalar scales: standard deviation over the query and the candidates with a signature.
  std::array<double, kSignatureScalars> sd{};
  {
    std::array<double, kSignatureScalars> sum{}, sum2{};
    int count = 0;
    auto add = [&](const SkeletonSignature& s) {
      for (int k = 0; k < kSignatureScalars; ++k) {
        sum[k] += s.scalars[k];
        sum2[k] += s.scalars[k] * s.scalars[k];
      }
      ++count;
    };
    add(query);
    for (const RankCandidate& c : candidates)
      if (c.signature != nullptr) add(*c.signature);
    for (int k = 0; k < kSignatureScalars; ++k) {
      const double mean = sum[k] / count;
      const double var = count > 1 ? sum2[k] / count - mean * mean : 0;
      sd[k] = var > 1e-12 ? std::sqrt(var) : 1.0;  // a constant scalar tells nothing apart
    }
  }
  std::vector<double> hist(n, -1), scal(n, -1), hist_known, scal_known;
  for (size_t i = 0; i < n; ++i) {
    const SkeletonSignature* s = candidates[i].signature;
    if (s == nullptr) continue;
    double h = 0, c = 0;
    for (int k = 0; k < kSignatureBins; ++k) h += std::abs(query.d2[k] - s->d2[k]);
    for (int k = 0; k < kSignatureScalars; ++k)
      c += std::abs(query.scalars[k] - s->scalars[k]) / sd[k];
    hist[i] = h;
    scal[i] = c / kSignatureScalars;
    hist_known.push_back(hist[i]);
    scal_known.push_back(scal[i]);
  }
  const double hist_median = PositiveMedian(std::move(hist_known), 1.0);
  const double scal_median = PositiveMedian(std::move(scal_known), 1.0);
  const double beta = std::max(0.0, options.scalar_share);
  const double wh = 1.0 / (1.0 + beta), ws = beta / (1.0 + beta);
  for (size_t i = 0; i < n; ++i) {
    const double h = hist[i] >= 0 ? hist[i] / hist_median : 1.0;
    const double c = scal[i] >= 0 ? scal[i] / scal_median : 1.0;
    out[i].skeleton = wh * h + ws * c;
    out[i].combined = lfd[i] / lfd_median + options.weight * out[i].skeleton;
  }
  return out;
}

std::vector<CombinedDistance> RerankDistances(const SkeletonSignature& query,
                                              absl::Span<const RankCandidate> candidates,
                                              size_t head, const CombinedRankOptions& options) {
  head = std::min(head, candidates.size());
  std::vector<CombinedDistance> out =
      CombinedDistances(query, candidates.subspan(0, head), options);
  if (head == candidates.size()) return out;
  std::vector<double> head_lfd;
  double base = 0;
  for (size_t i = 0; i < head; ++i) {
    head_lfd.push_back(candidates[i].lfd);
    base = std::max(base, out[i].combined);
  }
  const double median = PositiveMedian(std::move(head_lfd), 1.0);
  for (size_t i = head; i < candidates.size(); ++i) {
    CombinedDistance d;
    d.combined = base + candidates[i].lfd / median;
    d.skeleton = 1;  // not measured: the median term
    out.push_back(d);
  }
  return out;
}

}  // namespace lightbone::skeleton
