// File: features.cc
//
// Per-silhouette features of the LightField descriptor (Chen et al. 2003, sec. 2.4),
// the integrated region + contour descriptor of Zhang & Lu (2002):
//
// Zernike moments. A_nm = (n+1)/pi * sum over shape pixels of R_nm(rho) e^{-i m theta}
// * (pixel area in the unit disc), with the disc centered at the shape's centroid and of
// radius the farthest shape pixel (translation and scale invariance; |A_nm| is rotation
// invariant). Instead of evaluating 36 radial polynomials per pixel, the image is reduced
// to the centered, scaled geometric moments G_ab = sum u^a v^b (a + b <= 10): the shape
// is scanned once into horizontal runs, each run's sum of u^a is a difference of column
// prefix sums, and each row adds its sums times v^b. The complex moments
// sum zbar^m |z|^{2q} are expanded from G binomially, and A_nm is a fixed combination of
// those (R_nm is a polynomial in rho^2 times rho^m). Exact up to rounding; the cost is
// per run and per row, not per pixel (~20 us for a 256 x 256 silhouette).
//
// Fourier descriptor of the centroid distance. Silhouettes of several parts are first
// joined (sec. 2.4, fig. 6): the shape is dilated (the paper's erosion of the background)
// one to kMaxDilations times until it is one 8-connected part, then the added pixels are
// thinned away again except where they are needed to keep the parts connected (sequential
// removal of simple points; shape pixels are never removed). If the parts are still apart
// after kMaxDilations, the groups the dilations did join are thinned back likewise and
// joined to each other by straight one-pixel bridges between close contour points (a
// spanning tree grown from the largest part). The outer contour of the
// joined shape is traced (OpenCV's border following), resampled to kContourSamples points
// equally spaced by arc length, and the distance to the shape's centroid r(t) is
// transformed: |F_k| / |F_0|, k = 1..10, is invariant to translation, rotation, scale and
// the start point.
//
// Quantization. Each coefficient is mapped linearly onto 0..255 by its own scale (the
// value that maps to 255, larger ones saturate); see kScales.
#include "common/lfd/features.h"

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstring>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

namespace lightbone::lfd {
namespace {

constexpr int kMaxOrder = 10;
constexpr int kMaxDilations = 8;
constexpr int kContourSamples = 128;
constexpr double kPi = 3.14159265358979323846;

// Quantization scales: the value mapped to 255, per coefficient, in the order of the
// record. Measured by `lightbone-lfd-scales data/cgal/meshes/*.off` (tools/lfd/
// lfd_scales.cc) on the CGAL sample meshes, not on the furniture catalogue (the
// evaluation set): the 99th percentile of each coefficient over the 13,800 silhouettes
// of 138 meshes. Scaling each coefficient to its own robust range makes every coefficient
// weigh about equally in the L1 sum (35 Zernike : 10 Fourier). On furniture-dev the
// choice matters little: p95 / p99 / p99.9 per coefficient, one pooled p99 per feature
// group, or Fourier weighted x2 or x0.5 all stay within +-0.015 of each PSB measure.
constexpr float kScales[kCoefficients] = {
    0.9971f, 0.6898f, 0.3274f, 0.1303f, 0.1842f, 0.506f, 0.3417f, 0.2224f, 0.1764f, 0.2594f, 0.1331f, 0.3087f, 0.2334f, 0.2954f, 0.1671f, 0.1638f, 0.1767f, 0.176f, 0.09679f, 0.2657f, 0.199f, 0.2522f, 0.1832f, 0.1294f, 0.1565f, 0.1559f, 0.1786f, 0.1368f, 0.07873f, 0.2103f, 0.166f, 0.1954f, 0.1659f, 0.1431f, 0.1101f,
    0.1493f, 0.3851f, 0.19f, 0.1788f, 0.1097f, 0.07049f, 0.05405f, 0.03978f, 0.03046f, 0.02618f
};

// (n, m) of the 35 stored moments, n ascending then m ascending, (1,1) left out.
struct Order {
  int n, m;
};
constexpr std::array<Order, kZernike> MakeOrders() {
  std::array<Order, kZernike> out{};
  int i = 0;
  for (int n = 0; n <= kMaxOrder; ++n) {
    for (int m = n % 2; m <= n; m += 2) {
      if (n == 1 && m == 1) continue;
      out[i++] = {n, m};
    }
  }
  return out;
}
constexpr std::array<Order, kZernike> kOrders = MakeOrders();

double Factorial(int k) {
  double f = 1;
  for (int i = 2; i <= k; ++i) f *= i;
  return f;
}

double Binomial(int n, int k) { return Factorial(n) / (Factorial(k) * Factorial(n - k)); }

// Coefficients for the reconstruction of A_nm from the complex moments
// C[m][q] = sum zbar^m (z zbar)^q and from C to the geometric moments.
struct ZernikeTables {
  // R_nm(rho) = sum_k radial[i][k] rho^{n-2k}; rho^{n-2k} e^{-im theta} = zbar^m |z|^{2q}
  // with q = (n - m)/2 - k.
  double radial[kZernike][kMaxOrder / 2 + 1];
  // C[m][q] = sum over terms of coef * G[a][b]; (u - iv)^m (u^2 + v^2)^q expanded.
  struct Term {
    int a, b;
    std::complex<double> coef;
  };
  std::vector<Term> expansion[kMaxOrder + 1][kMaxOrder / 2 + 1];

  ZernikeTables() {
    for (int i = 0; i < kZernike; ++i) {
      const int n = kOrders[i].n, m = kOrders[i].m;
      for (int k = 0; k <= kMaxOrder / 2; ++k) radial[i][k] = 0;
      for (int k = 0; k <= (n - m) / 2; ++k) {
        const double sign = (k % 2 == 0) ? 1.0 : -1.0;
        radial[i][k] = sign * Factorial(n - k) /
                       (Factorial(k) * Factorial((n + m) / 2 - k) * Factorial((n - m) / 2 - k));
      }
    }
    const std::complex<double> minus_i(0, -1);
    for (int m = 0; m <= kMaxOrder; ++m) {
      for (int q = 0; m + 2 * q <= kMaxOrder; ++q) {
        std::vector<Term>& terms = expansion[m][q];
        for (int j = 0; j <= m; ++j) {
          std::complex<double> ij = std::pow(minus_i, j);
          for (int l = 0; l <= q; ++l) {
            const int a = m - j + 2 * l, b = j + 2 * (q - l);
            const std::complex<double> c = Binomial(m, j) * Binomial(q, l) * ij;
            auto it = std::find_if(terms.begin(), terms.end(),
                                   [&](const Term& t) { return t.a == a && t.b == b; });
            if (it == terms.end()) {
              terms.push_back({a, b, c});
            } else {
              it->coef += c;
            }
          }
        }
      }
    }
  }
};

const ZernikeTables& Tables() {
  static const ZernikeTables tables;
  return tables;
}

// A horizontal run of shape pixels [x0, x1] in row y.
struct Run {
  int y, x0, x1;
};

// Shape pixel runs, count and centroid (pixel centers at integer coordinates). The scan
// skips 8 bytes at a time through background and through interior.
struct Shape {
  std::vector<Run> runs;
  int64_t count = 0;
  double cx = 0, cy = 0;
  int xmin = 0, xmax = -1;
};

inline uint64_t Load64(const uint8_t* p) {
  uint64_t v;
  std::memcpy(&v, p, 8);
  return v;
}

// True when no byte of v is zero.
inline bool NoZeroByte(uint64_t v) {
  return ((v - 0x0101010101010101ull) & ~v & 0x8080808080808080ull) == 0;
}

Shape ScanShape(const uint8_t* image, int size) {
  Shape s;
  if (size <= 0) return s;
  double sx = 0, sy = 0;
  s.xmin = size;
  for (int y = 0; y < size; ++y) {
    const uint8_t* row = image + static_cast<size_t>(y) * size;
    int x = 0;
    int64_t row_count = 0, row_sum = 0;
    while (x < size) {
      while (x + 8 <= size && Load64(row + x) == 0) x += 8;
      while (x < size && row[x] == 0) ++x;
      if (x >= size) break;
      const int x0 = x;
      while (x + 8 <= size && NoZeroByte(Load64(row + x))) x += 8;
      while (x < size && row[x] != 0) ++x;
      const int x1 = x - 1;
      s.runs.push_back({y, x0, x1});
      const int64_t len = x1 - x0 + 1;
      row_count += len;
      row_sum += (int64_t{x0} + x1) * len / 2;
      s.xmin = std::min(s.xmin, x0);
      s.xmax = std::max(s.xmax, x1);
    }
    s.count += row_count;
    sx += static_cast<double>(row_sum);
    sy += static_cast<double>(row_count) * y;
  }
  if (s.count > 0) {
    s.cx = sx / s.count;
    s.cy = sy / s.count;
  }
  return s;
}

}  // namespace

std::array<float, kZernike> ZernikeMagnitudes(const uint8_t* image, int size,
                                              const FeatureOptions& options) {
  std::array<float, kZernike> out{};
  std::vector<uint8_t> filled;
  if (options.zernike_fill_holes && size > 0) {
    cv::Mat in(size, size, CV_8U, const_cast<uint8_t*>(image));
    std::vector<std::vector<cv::Point>> outer;
    cv::findContours(in.clone(), outer, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_SIMPLE);
    filled.assign(static_cast<size_t>(size) * size, 0);
    cv::Mat f(size, size, CV_8U, filled.data());
    cv::drawContours(f, outer, -1, cv::Scalar(255), cv::FILLED);
    cv::bitwise_or(f, in, f);
    image = filled.data();
  }
  Shape sh = ScanShape(image, size);
  if (sh.count == 0) return out;

  double radius;
  if (options.zernike_rms_radius > 0) {
    // c times the RMS pixel distance to the centroid; runs clipped to the disc.
    double sum2 = 0;
    for (const Run& r : sh.runs) {
      const double dy = r.y - sh.cy;
      const double len = r.x1 - r.x0 + 1;
      // sum over x in [x0, x1] of (x - cx)^2 = sum x^2 - 2 cx sum x + len cx^2.
      auto s1 = [](double n) { return n * (n + 1) / 2; };
      auto s2 = [](double n) { return n * (n + 1) * (2 * n + 1) / 6; };
      const double sx = s1(r.x1) - s1(r.x0 - 1), sxx = s2(r.x1) - s2(r.x0 - 1);
      sum2 += sxx - 2 * sh.cx * sx + len * sh.cx * sh.cx + len * dy * dy;
    }
    radius = std::max(options.zernike_rms_radius * std::sqrt(sum2 / sh.count), 0.5);
    std::vector<Run> clipped;
    clipped.reserve(sh.runs.size());
    int xmin = size, xmax = -1;
    for (const Run& r : sh.runs) {
      const double dy = r.y - sh.cy;
      const double h2 = radius * radius - dy * dy;
      if (h2 < 0) continue;
      const double h = std::sqrt(h2);
      const int x0 = std::max(r.x0, static_cast<int>(std::ceil(sh.cx - h)));
      const int x1 = std::min(r.x1, static_cast<int>(std::floor(sh.cx + h)));
      if (x0 > x1) continue;
      clipped.push_back({r.y, x0, x1});
      xmin = std::min(xmin, x0);
      xmax = std::max(xmax, x1);
    }
    if (clipped.empty()) return out;
    sh.runs.swap(clipped);
    sh.xmin = xmin;
    sh.xmax = xmax;
  } else {
    // Radius: the farthest shape pixel, always an end of a run.
    double r2max = 0;
    for (const Run& r : sh.runs) {
      const double dy = r.y - sh.cy, dl = r.x0 - sh.cx, dr = r.x1 - sh.cx;
      r2max = std::max(r2max, std::max(dl * dl, dr * dr) + dy * dy);
    }
    radius = std::max(std::sqrt(r2max), 0.5);
  }
  const double inv_r = 1.0 / radius;

  // Geometric moments G_ab = sum u^a v^b of the centered, scaled coordinates
  // u = (x - cx)/R, v = (y - cy)/R. Row sums of u^a over a run come from prefix sums of
  // u^a over the shape's columns (|u| <= 1 there, so the differences stay accurate).
  const int width = sh.xmax - sh.xmin + 1;
  std::vector<double> prefix(static_cast<size_t>(kMaxOrder + 1) * (width + 1));
  auto pre = [&](int a, int i) -> double& { return prefix[static_cast<size_t>(a) * (width + 1) + i]; };
  for (int a = 0; a <= kMaxOrder; ++a) pre(a, 0) = 0;
  for (int i = 0; i < width; ++i) {
    const double u = (sh.xmin + i - sh.cx) * inv_r;
    double p = 1;
    for (int a = 0; a <= kMaxOrder; ++a) {
      pre(a, i + 1) = pre(a, i) + p;
      p *= u;
    }
  }
  double g[kMaxOrder + 1][kMaxOrder + 1] = {};
  for (size_t i = 0; i < sh.runs.size();) {
    const int y = sh.runs[i].y;
    double su[kMaxOrder + 1] = {};
    for (; i < sh.runs.size() && sh.runs[i].y == y; ++i) {
      const int i0 = sh.runs[i].x0 - sh.xmin, i1 = sh.runs[i].x1 - sh.xmin + 1;
      for (int a = 0; a <= kMaxOrder; ++a) su[a] += pre(a, i1) - pre(a, i0);
    }
    const double v = (y - sh.cy) * inv_r;
    double pv = 1;
    for (int b = 0; b <= kMaxOrder; ++b) {
      for (int a = 0; a + b <= kMaxOrder; ++a) g[a][b] += su[a] * pv;
      pv *= v;
    }
  }

  const ZernikeTables& t = Tables();
  std::complex<double> c[kMaxOrder + 1][kMaxOrder / 2 + 1];
  for (int m = 0; m <= kMaxOrder; ++m) {
    for (int q = 0; m + 2 * q <= kMaxOrder; ++q) {
      std::complex<double> sum = 0;
      for (const auto& term : t.expansion[m][q]) sum += term.coef * g[term.a][term.b];
      c[m][q] = sum;
    }
  }
  // Pixel area in the unit disc is 1/R^2.
  const double area = inv_r * inv_r;
  for (int i = 0; i < kZernike; ++i) {
    const int n = kOrders[i].n, m = kOrders[i].m;
    std::complex<double> a = 0;
    for (int k = 0; k <= (n - m) / 2; ++k) a += t.radial[i][k] * c[m][(n - m) / 2 - k];
    out[i] = static_cast<float>(std::abs(a) * (n + 1) / kPi * area);
  }
  return out;
}

namespace {

// Yokoi's 8-connectivity number of the pixel at p (1 = simple for a border pixel: it can
// be removed without changing the connectivity of the shape or its background).
int ConnectivityNumber8(const cv::Mat& m, int x, int y) {
  // Neighbours in order E, NE, N, NW, W, SW, S, SE; outside the image is background.
  static const int dx[8] = {1, 1, 0, -1, -1, -1, 0, 1};
  static const int dy[8] = {0, -1, -1, -1, 0, 1, 1, 1};
  int nb[9];
  for (int k = 0; k < 8; ++k) {
    const int xx = x + dx[k], yy = y + dy[k];
    const bool in = xx >= 0 && yy >= 0 && xx < m.cols && yy < m.rows && m.at<uint8_t>(yy, xx) != 0;
    nb[k] = in ? 0 : 1;  // complement, as in Yokoi's formula for 8-connectivity
  }
  nb[8] = nb[0];
  int n = 0;
  for (int k = 0; k < 8; k += 2) n += nb[k] - nb[k] * nb[k + 1] * nb[(k + 2) % 8];
  return n;
}

// Removes pixels of `mask` that are not in `keep`, as long as they are simple points,
// in alternating directional sub-passes until nothing changes. `keep` pixels stay.
void ThinAdded(const cv::Mat& keep, cv::Mat* mask) {
  std::vector<cv::Point> added;
  for (int y = 0; y < mask->rows; ++y) {
    const uint8_t* mr = mask->ptr<uint8_t>(y);
    const uint8_t* kr = keep.ptr<uint8_t>(y);
    for (int x = 0; x < mask->cols; ++x) {
      if (mr[x] != 0 && kr[x] == 0) added.push_back({x, y});
    }
  }
  static const int sx[4] = {0, 1, 0, -1};  // N, E, S, W
  static const int sy[4] = {-1, 0, 1, 0};
  auto background = [&](int x, int y) {
    return x < 0 || y < 0 || x >= mask->cols || y >= mask->rows || mask->at<uint8_t>(y, x) == 0;
  };
  bool changed = true;
  while (changed && !added.empty()) {
    changed = false;
    for (int dir = 0; dir < 4; ++dir) {
      size_t kept = 0;
      for (size_t i = 0; i < added.size(); ++i) {
        const cv::Point p = added[i];
        if (background(p.x + sx[dir], p.y + sy[dir]) && ConnectivityNumber8(*mask, p.x, p.y) == 1) {
          mask->at<uint8_t>(p.y, p.x) = 0;
          changed = true;
        } else {
          added[kept++] = p;
        }
      }
      added.resize(kept);
    }
  }
}

int CountParts(const cv::Mat& mask, cv::Mat* labels) {
  return cv::connectedComponents(mask, *labels, 8, CV_32S) - 1;
}

// Joins the parts of `mask` by straight bridges: Prim's spanning tree grown from the
// largest part, each step adding the part closest to the joined set (distance between
// outer contour points). Contours are subsampled to about kBridgePoints points in all,
// which bounds the work at O(kBridgePoints^2) whatever the number of parts; bridges need
// not be the shortest possible.
void Bridge(cv::Mat* mask) {
  constexpr size_t kBridgePoints = 2048;
  std::vector<std::vector<cv::Point>> parts;
  cv::findContours(*mask, parts, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  const size_t k = parts.size();
  if (k < 2) return;
  const size_t per_part = std::max<size_t>(4, kBridgePoints / k);
  for (auto& c : parts) {
    if (c.size() > per_part) {
      std::vector<cv::Point> sub;
      const double step = static_cast<double>(c.size()) / per_part;
      for (size_t i = 0; i < per_part; ++i) sub.push_back(c[static_cast<size_t>(i * step)]);
      c.swap(sub);
    }
  }
  struct Link {
    int64_t d2 = INT64_MAX;
    cv::Point from, to;
  };
  auto closest = [](const std::vector<cv::Point>& a, const std::vector<cv::Point>& b, Link* l) {
    for (const cv::Point& p : a) {
      for (const cv::Point& q : b) {
        const int64_t dx = p.x - q.x, dy = p.y - q.y;
        const int64_t d2 = dx * dx + dy * dy;
        if (d2 < l->d2) *l = {d2, p, q};
      }
    }
  };
  size_t largest = 0;
  for (size_t i = 1; i < k; ++i) {
    if (cv::contourArea(parts[i]) > cv::contourArea(parts[largest])) largest = i;
  }
  std::vector<bool> joined(k, false);
  std::vector<Link> best(k);
  joined[largest] = true;
  for (size_t j = 0; j < k; ++j) {
    if (!joined[j]) closest(parts[largest], parts[j], &best[j]);
  }
  for (size_t step = 1; step < k; ++step) {
    size_t next = k;
    for (size_t j = 0; j < k; ++j) {
      if (!joined[j] && (next == k || best[j].d2 < best[next].d2)) next = j;
    }
    joined[next] = true;
    cv::line(*mask, best[next].from, best[next].to, cv::Scalar(255), 1, cv::LINE_8);
    for (size_t j = 0; j < k; ++j) {
      if (!joined[j]) closest(parts[next], parts[j], &best[j]);
    }
  }
}

// Number of 8-connected parts, by union-find over the runs (runs of consecutive rows
// touch when their column ranges overlap after widening by one).
int CountPartsFromRuns(const std::vector<Run>& runs) {
  std::vector<int> parent(runs.size());
  for (size_t i = 0; i < runs.size(); ++i) parent[i] = static_cast<int>(i);
  auto find = [&](int i) {
    while (parent[i] != i) i = parent[i] = parent[parent[i]];
    return i;
  };
  int parts = static_cast<int>(runs.size());
  size_t prev_begin = 0, prev_end = 0;  // runs of the previous row
  for (size_t i = 0; i < runs.size();) {
    const int y = runs[i].y;
    size_t end = i;
    while (end < runs.size() && runs[end].y == y) ++end;
    if (prev_end > prev_begin && runs[prev_begin].y == y - 1) {
      size_t p = prev_begin;
      for (size_t c = i; c < end; ++c) {
        while (p < prev_end && runs[p].x1 + 1 < runs[c].x0) ++p;
        for (size_t q = p; q < prev_end && runs[q].x0 <= runs[c].x1 + 1; ++q) {
          const int a = find(static_cast<int>(c)), b = find(static_cast<int>(q));
          if (a != b) {
            parent[a] = b;
            --parts;
          }
        }
      }
    }
    prev_begin = i;
    prev_end = end;
    i = end;
  }
  return parts;
}

// `image` (nonzero inside) with its parts joined (see the file comment); nonzero inside.
// A shape of one part is returned as is, without a copy.
cv::Mat Joined(const Shape& shape, const uint8_t* image, int size) {
  const cv::Mat original(size, size, CV_8U, const_cast<uint8_t*>(image));
  if (CountPartsFromRuns(shape.runs) <= 1) return original;
  cv::Mat labels;
  cv::Mat grown = original.clone();
  const cv::Mat kernel = cv::getStructuringElement(cv::MORPH_RECT, cv::Size(3, 3));
  for (int i = 0; i < kMaxDilations; ++i) {
    cv::dilate(grown, grown, kernel);
    if (CountParts(grown, &labels) == 1) {
      ThinAdded(original, &grown);
      return grown;
    }
  }
  // Still apart: keep what the dilations joined (thinned back), bridge the rest.
  ThinAdded(original, &grown);
  Bridge(&grown);
  return grown;
}

}  // namespace

std::array<float, kFourier> FourierCoefficients(const uint8_t* image, int size,
                                               const FeatureOptions& options) {
  std::array<float, kFourier> out{};
  const Shape st = ScanShape(image, size);
  if (st.count == 0) return out;

  const cv::Mat joined = Joined(st, image, size);
  std::vector<std::vector<cv::Point>> contours;
  cv::findContours(joined, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  if (contours.empty()) return out;
  size_t best = 0;
  for (size_t i = 1; i < contours.size(); ++i) {
    if (contours[i].size() > contours[best].size()) best = i;
  }
  const std::vector<cv::Point>& traced = contours[best];
  const size_t n = traced.size();
  std::vector<cv::Point2d> c(n);
  for (size_t i = 0; i < n; ++i) c[i] = cv::Point2d(traced[i].x, traced[i].y);
  if (options.contour_sigma > 0 && n > 2) {
    // Circular Gaussian smoothing of the closed contour's coordinates.
    const double sigma = options.contour_sigma;
    const int half = static_cast<int>(std::ceil(3 * sigma));
    std::vector<double> w(2 * half + 1);
    double wsum = 0;
    for (int k = -half; k <= half; ++k) wsum += w[k + half] = std::exp(-0.5 * k * k / (sigma * sigma));
    std::vector<cv::Point2d> sm(n);
    for (size_t i = 0; i < n; ++i) {
      cv::Point2d acc(0, 0);
      for (int k = -half; k <= half; ++k) {
        const int64_t j = ((static_cast<int64_t>(i) + k) % static_cast<int64_t>(n) + n) % n;
        acc += w[k + half] * c[j];
      }
      sm[i] = acc / wsum;
    }
    c.swap(sm);
  }

  // Arc-length resampling of the closed polyline.
  std::vector<double> cum(n + 1, 0.0);
  for (size_t i = 0; i < n; ++i) {
    const cv::Point2d d = c[(i + 1) % n] - c[i];
    cum[i + 1] = cum[i] + std::hypot(d.x, d.y);
  }
  const double length = cum[n];
  double r[kContourSamples];
  if (length <= 0) {
    // A single pixel: a constant signature.
    for (double& v : r) v = std::hypot(c[0].x - st.cx, c[0].y - st.cy);
  } else {
    size_t seg = 0;
    for (int s = 0; s < kContourSamples; ++s) {
      const double target = length * s / kContourSamples;
      while (seg + 1 < n && cum[seg + 1] <= target) ++seg;
      const double seg_len = cum[seg + 1] - cum[seg];
      const double t = seg_len > 0 ? (target - cum[seg]) / seg_len : 0.0;
      const cv::Point2d& p0 = c[seg];
      const cv::Point2d& p1 = c[(seg + 1) % n];
      const double x = p0.x + t * (p1.x - p0.x), y = p0.y + t * (p1.y - p0.y);
      r[s] = std::hypot(x - st.cx, y - st.cy);
    }
  }
  // DFT of the real signature: only |F_0| .. |F_10| are needed.
  double f0 = 0;
  for (double v : r) f0 += v;
  if (f0 <= 0) return out;
  static const auto* twiddle = [] {
    auto* t = new std::array<std::array<double, 2>, kContourSamples>;
    for (int s = 0; s < kContourSamples; ++s) {
      const double a = -2.0 * kPi * s / kContourSamples;
      (*t)[s] = {std::cos(a), std::sin(a)};
    }
    return t;
  }();
  for (int k = 1; k <= kFourier; ++k) {
    double re = 0, im = 0;
    for (int s = 0; s < kContourSamples; ++s) {
      const auto& w = (*twiddle)[(k * s) % kContourSamples];
      re += r[s] * w[0];
      im += r[s] * w[1];
    }
    out[k - 1] = static_cast<float>(std::hypot(re, im) / f0);
  }
  return out;
}

namespace internal {

std::vector<uint8_t> JoinParts(const uint8_t* image, int size) {
  if (size <= 0) return {};
  const cv::Mat j = Joined(ScanShape(image, size), image, size);
  std::vector<uint8_t> out(static_cast<size_t>(size) * size);
  for (size_t i = 0; i < out.size(); ++i) out[i] = j.data[i] != 0 ? 255 : 0;
  return out;
}

const float* StoredScales() { return kScales; }

uint8_t Quantize(float value, float scale) {
  const float q = value / scale * 255.0f + 0.5f;
  if (!(q > 0)) return 0;
  return q >= 255.0f ? 255 : static_cast<uint8_t>(q);
}

}  // namespace internal

void ImageRecord(const uint8_t* image, int size, uint8_t* record, const FeatureOptions& options) {
  cv::Mat dilated;
  if (options.dilation > 0 && size > 0) {
    const cv::Mat in(size, size, CV_8U, const_cast<uint8_t*>(image));
    const int d = 2 * options.dilation + 1;
    cv::dilate(in, dilated, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(d, d)));
    image = dilated.data;
  }
  cv::Mat eroded;
  if (options.erosion > 0 && size > 0) {
    const cv::Mat in(size, size, CV_8U, const_cast<uint8_t*>(image));
    const int d = 2 * options.erosion + 1;
    cv::erode(in, eroded, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(d, d)));
    if (cv::countNonZero(eroded) > 0) image = eroded.data;
  }
  const std::array<float, kZernike> z = ZernikeMagnitudes(image, size, options);
  const std::array<float, kFourier> f = FourierCoefficients(image, size, options);
  const float* scale = options.scales != nullptr ? options.scales : kScales;
  for (int i = 0; i < kZernike; ++i) record[i] = internal::Quantize(z[i], scale[i]);
  for (int i = 0; i < kFourier; ++i) record[kZernike + i] = internal::Quantize(f[i], scale[kZernike + i]);
  std::memset(record + kCoefficients, 0, kImageStride - kCoefficients);
}

}  // namespace lightbone::lfd
