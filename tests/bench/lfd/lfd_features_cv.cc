// File: lfd_features_cv.cc
//
// Offline study "beyond the paper": do further per-silhouette features, or another
// weighting of the LightField descriptor's two feature groups, rank a labelled catalogue
// better? Everything is scored with k-fold cross-validation over the queries (a config
// family's parameter is picked on the other folds' queries, scored on the held-out
// fold; the ranked catalogue is always the whole one).
//
// Per model, the 100 silhouettes are rendered once (as ExtractDescriptor) and described
// by the stored record (features.h) and by candidate features:
//   ecc   eccentricity sqrt(1 - l2/l1) of the second central moments of the region;
//   circ  circularity 4 pi area / perimeter^2 of the outer contour;
//   art   the 35 |F_nm| / |F_00| (n < 3, m < 12, n + m > 0) of the angular radial
//         transform (MPEG-7; the released LightField code's region feature), over the
//         disc at the centroid with radius the farthest pixel, as for the Zernike
//         moments;
//   depth for the depth-buffer features of the characteristic views (Chen et al.'s
//         follow-up, seed report): the depth image of each view (nearest surface,
//         orthographic) is described by its mean and standard deviation of depth over
//         the silhouette and the Zernike-like magnitudes are not recomputed: the two
//         moments go into the record's padding (depth_views.h);
//   depthsym the same averaged with the opposite view direction's (a match pairs views up
//         to sign, so one-sided statistics compare front and back under about half of
//         the alignments).
// Candidate features are quantized on their own 99th percentile over the catalogue
// (unsupervised) and written into the 3 padding bytes of each 48-byte record (or
// replace the Zernike bytes, for ART), so the joint 6,000-alignment match of
// match.h ModelDistance scores them; weights are applied by scaling the quantized
// bytes. No stored descriptor changes: these are experiment-only descriptors.
// Usage: lightbone-lfd-features-cv --tsv furniture-dev.tsv --root data/furniture
//        [--threads 2] [--folds 5] [--cache FILE]
#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <complex>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <map>
#include <numeric>
#include <random>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/eval/psb.h"
#include "common/lfd/cameras.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/features.h"
#include "common/lfd/match.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"
#include "tests/bench/lfd/depth_views.h"
#include "tests/bench/catalogue_tsv.h"

using namespace lightbone;

namespace {

constexpr int kArt = 35;
constexpr double kPi = 3.14159265358979323846;
// Per image: ecc, circ, depth mean, depth sd, then kArt ART magnitudes, then the
// antipode-symmetric depth mean and sd (depth_views.h DepthViewStats symmetric).
constexpr int kSym = 4 + kArt;
constexpr int kExtra = kSym + 2;

using Row = bench::CatalogueRow;

template <typename Fn>
void ParallelFor(size_t n, int threads, Fn fn) {
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      for (size_t i = next++; i < n; i = next++) fn(i);
    });
  }
  for (auto& th : pool) th.join();
}

// Eccentricity and circularity of one silhouette.
void Shape2(const uint8_t* image, int size, float* ecc, float* circ) {
  const cv::Mat img(size, size, CV_8U, const_cast<uint8_t*>(image));
  const cv::Moments m = cv::moments(img, true);
  *ecc = 0;
  *circ = 0;
  if (m.m00 <= 0) return;
  const double a = m.mu20 / m.m00, b = m.mu11 / m.m00, c = m.mu02 / m.m00;
  const double t = std::sqrt((a - c) * (a - c) + 4 * b * b);
  const double l1 = (a + c + t) / 2, l2 = (a + c - t) / 2;
  *ecc = l1 > 0 ? static_cast<float>(std::sqrt(std::max(0.0, 1 - l2 / l1))) : 0.f;
  std::vector<std::vector<cv::Point>> contours;
  cv::Mat copy = img.clone();
  cv::findContours(copy, contours, cv::RETR_EXTERNAL, cv::CHAIN_APPROX_NONE);
  double perimeter = 0;
  for (const auto& ct : contours) perimeter += cv::arcLength(ct, true);
  if (perimeter > 0) *circ = static_cast<float>(std::min(1.0, 4 * kPi * m.m00 / (perimeter * perimeter)));
}

// |F_nm| / |F_00| of the angular radial transform, n = 0..2, m = 0..11, (0,0) left out.
void Art(const uint8_t* image, int size, float* out) {
  double sx = 0, sy = 0, count = 0;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      if (image[y * size + x]) {
        sx += x;
        sy += y;
        ++count;
      }
  std::fill(out, out + kArt, 0.f);
  if (count == 0) return;
  const double cx = sx / count, cy = sy / count;
  double r2 = 0;
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x)
      if (image[y * size + x]) r2 = std::max(r2, (x - cx) * (x - cx) + (y - cy) * (y - cy));
  const double inv_r = 1.0 / std::max(0.5, std::sqrt(r2));
  std::complex<double> f[3][12] = {};
  for (int y = 0; y < size; ++y) {
    for (int x = 0; x < size; ++x) {
      if (!image[y * size + x]) continue;
      const double u = (x - cx) * inv_r, v = (y - cy) * inv_r;
      const double rho = std::sqrt(u * u + v * v);
      const std::complex<double> e = rho > 0 ? std::complex<double>(u / rho, -v / rho) : 1.0;
      const double rad[3] = {1.0, 2 * std::cos(kPi * rho), 2 * std::cos(2 * kPi * rho)};
      std::complex<double> p = 1.0;
      for (int m = 0; m < 12; ++m) {
        for (int n = 0; n < 3; ++n) f[n][m] += rad[n] * p;
        p *= e;
      }
    }
  }
  const double f00 = std::abs(f[0][0]);
  int i = 0;
  for (int n = 0; n < 3; ++n)
    for (int m = 0; m < 12; ++m)
      if (n + m > 0) out[i++] = static_cast<float>(std::abs(f[n][m]) / f00);
}

struct Model {
  lfd::DescriptorBytes record;              // the stored descriptor
  std::vector<float> extra;                 // kImages x kExtra
};

}  // namespace

int main(int argc, char** argv) {
  std::string tsv, root = ".", cache;
  int threads = 2, folds = 5;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--tsv") tsv = next();
    else if (a == "--root") root = next();
    else if (a == "--cache") cache = next();
    else if (a == "--threads") threads = std::max(1, std::atoi(next().c_str()));
    else if (a == "--folds") folds = std::max(2, std::atoi(next().c_str()));
    else {
      std::fprintf(stderr, "usage: %s --tsv FILE --root DIR [--threads N] [--folds K] [--cache FILE]\n", argv[0]);
      return 2;
    }
  }
  std::vector<Row> rows;
  if (std::string error; !bench::ReadCatalogueTsv(tsv, &rows, &error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  const size_t n = rows.size();
  std::vector<Model> models(n);
  std::vector<uint8_t> ok(n, 0);
  bool cached = false;
  if (!cache.empty()) {
    std::ifstream c(cache, std::ios::binary);
    if (c) {
      for (size_t i = 0; i < n; ++i) {
        models[i].record.resize(lfd::kDescriptorBytes);
        models[i].extra.resize(size_t{lfd::kImages} * kExtra);
        c.read(reinterpret_cast<char*>(models[i].record.data()), lfd::kDescriptorBytes);
        c.read(reinterpret_cast<char*>(models[i].extra.data()), models[i].extra.size() * sizeof(float));
        c.read(reinterpret_cast<char*>(&ok[i]), 1);
      }
      cached = static_cast<bool>(c);
    }
  }
  if (!cached) {
    const std::vector<mesh::Vec3> dirs = lfd::AllViewDirections();
    ParallelFor(n, threads, [&](size_t i) {
      auto r = render::ThreadRenderer();
      auto m = mesh::LoadMeshFile(root + "/" + rows[i].model);
      if (!r.ok() || !m.ok()) return;
      // All light fields in the model's frame, so that the depth statistics below see
      // the mesh the silhouettes were rendered from.
      auto norm = lfd::internal::NormalizedForViews(*m, lfd::ViewFrame::kModel);
      if (!norm.ok()) return;
      auto images = lfd::internal::RenderViews(*norm, *r, 0);
      if (!images.ok()) return;
      Model& out = models[i];
      out.record = lfd::internal::DescribeViews(*images);
      out.extra.assign(size_t{lfd::kImages} * kExtra, 0.f);
      const size_t pixels = size_t{lfd::kImageSize} * lfd::kImageSize;
      for (int v = 0; v < lfd::kImages; ++v) {
        const uint8_t* img = images->data() + pixels * v;
        float* e = out.extra.data() + size_t{kExtra} * v;
        Shape2(img, lfd::kImageSize, &e[0], &e[1]);
        Art(img, lfd::kImageSize, e + 4);
      }
      lfd::bench::DepthStats(*norm, dirs, lfd::kImageSize, out.extra.data() + 2, out.extra.data() + 3, kExtra);
      auto sym = lfd::bench::DepthViewStats(*m, lfd::ViewFrame::kModel, 0, /*symmetric=*/true);
      if (!sym.ok()) return;
      for (int v = 0; v < lfd::kImages; ++v) {
        out.extra[size_t{kExtra} * v + kSym] = (*sym)[2 * v];
        out.extra[size_t{kExtra} * v + kSym + 1] = (*sym)[2 * v + 1];
      }
      ok[i] = 1;
    });
    if (!cache.empty()) {
      std::ofstream c(cache, std::ios::binary);
      for (size_t i = 0; i < n; ++i) {
        models[i].record.resize(lfd::kDescriptorBytes);
        models[i].extra.resize(size_t{lfd::kImages} * kExtra);
        c.write(reinterpret_cast<const char*>(models[i].record.data()), lfd::kDescriptorBytes);
        c.write(reinterpret_cast<const char*>(models[i].extra.data()), models[i].extra.size() * sizeof(float));
        c.write(reinterpret_cast<const char*>(&ok[i]), 1);
      }
    }
  }
  std::vector<size_t> idx;
  for (size_t i = 0; i < n; ++i)
    if (ok[i]) idx.push_back(i);
  const size_t m = idx.size();

  // 99th percentile of each extra feature over all images of the catalogue.
  std::vector<float> scale(kExtra, 1.f);
  for (int f = 0; f < kExtra; ++f) {
    std::vector<float> v;
    for (size_t a : idx)
      for (int im = 0; im < lfd::kImages; ++im) v.push_back(models[a].extra[size_t{kExtra} * im + f]);
    std::sort(v.begin(), v.end());
    scale[f] = std::max(1e-6f, v[v.size() * 99 / 100]);
  }

  std::map<std::string, size_t> class_size;
  for (size_t a : idx) ++class_size[rows[a].cls];
  std::vector<size_t> queries;  // positions in idx
  for (size_t qa = 0; qa < m; ++qa) {
    const std::string& cls = rows[idx[qa]].cls;
    if (cls != "misc" && class_size[cls] >= 2) queries.push_back(qa);
  }
  // Folds: queries shuffled once with a fixed seed.
  std::vector<int> fold_of(queries.size());
  {
    std::vector<size_t> perm(queries.size());
    std::iota(perm.begin(), perm.end(), 0);
    std::mt19937_64 rng(12345);
    std::shuffle(perm.begin(), perm.end(), rng);
    for (size_t i = 0; i < perm.size(); ++i) fold_of[perm[i]] = static_cast<int>(i % folds);
  }

  // A config builds the experiment descriptor of a model from its record and extras.
  using Builder = std::function<void(const Model&, uint8_t* out)>;
  auto q8 = [](float v, float s, float w) {
    const float q = std::min(1.f, std::max(0.f, v / s)) * 255.f * w + 0.5f;
    return static_cast<uint8_t>(std::min(255.f, q));
  };
  // Per-query DCG and NN for a config.
  struct Result {
    std::vector<double> dcg, nn;
  };
  auto run = [&](const Builder& build) {
    std::vector<std::vector<uint8_t>> d(m, std::vector<uint8_t>(lfd::kDescriptorBytes));
    for (size_t a = 0; a < m; ++a) build(models[idx[a]], d[a].data());
    std::vector<uint32_t> dist(m * m, 0);
    ParallelFor(m, threads, [&](size_t a) {
      for (size_t b = a + 1; b < m; ++b) {
        const uint32_t v = lfd::ModelDistance(d[a].data(), d[b].data());
        dist[a * m + b] = dist[b * m + a] = v;
      }
    });
    Result r;
    for (size_t qa : queries) {
      std::vector<size_t> order;
      for (size_t b = 0; b < m; ++b)
        if (b != qa) order.push_back(b);
      std::stable_sort(order.begin(), order.end(),
                       [&](size_t x, size_t y) { return dist[qa * m + x] < dist[qa * m + y]; });
      std::vector<bool> rel;
      for (size_t b : order) rel.push_back(rows[idx[b]].cls == rows[idx[qa]].cls);
      const eval::Measures s = eval::ScoreRanking(rel, class_size[rows[idx[qa]].cls] - 1);
      r.dcg.push_back(s.dcg);
      r.nn.push_back(s.nn);
    }
    return r;
  };
  auto mean_where = [&](const std::vector<double>& v, int fold, bool in_fold) {
    double s = 0;
    int c = 0;
    for (size_t i = 0; i < v.size(); ++i) {
      if ((fold_of[i] == fold) == in_fold) {
        s += v[i];
        ++c;
      }
    }
    return c ? s / c : 0.0;
  };
  auto mean = [](const std::vector<double>& v) {
    return std::accumulate(v.begin(), v.end(), 0.0) / std::max<size_t>(1, v.size());
  };

  // Base record transforms.
  auto scaled_record = [](const Model& md, uint8_t* out, float wz, float wf) {
    for (int im = 0; im < lfd::kImages; ++im) {
      const uint8_t* src = md.record.data() + size_t{lfd::kImageStride} * im;
      uint8_t* dst = out + size_t{lfd::kImageStride} * im;
      for (int c = 0; c < lfd::kZernike; ++c) dst[c] = static_cast<uint8_t>(std::lround(src[c] * wz));
      for (int c = lfd::kZernike; c < lfd::kCoefficients; ++c)
        dst[c] = static_cast<uint8_t>(std::lround(src[c] * wf));
      for (int c = lfd::kCoefficients; c < lfd::kImageStride; ++c) dst[c] = 0;
    }
  };
  struct Config {
    std::string family, name;
    Builder build;
  };
  std::vector<Config> configs;
  configs.push_back({"base", "stored descriptor", [&](const Model& md, uint8_t* o) { scaled_record(md, o, 1, 1); }});
  // Weighting between the Zernike and Fourier parts (relative Fourier weight).
  for (auto [wz, wf, name] : std::vector<std::tuple<float, float, const char*>>{
           {1, 0, "F x0"}, {1, 0.5f, "F x0.5"}, {1, 0.75f, "F x0.75"}, {1, 1, "F x1"},
           {0.67f, 1, "F x1.5"}, {0.5f, 1, "F x2"}, {0.33f, 1, "F x3"}, {0, 1, "Z x0"}}) {
    configs.push_back({"weight Z:F", name, [&, wz = wz, wf = wf](const Model& md, uint8_t* o) {
                         scaled_record(md, o, wz, wf);
                       }});
  }
  // Eccentricity + circularity in the padding, weight w (of a full 0..255 coefficient).
  for (float w : {0.25f, 0.5f, 1.0f}) {
    for (float zf : {1.0f, 0.5f}) {
      char name[64];
      std::snprintf(name, sizeof name, "ecc+circ w%.2g%s", w, zf < 1 ? " (Z,F x0.5)" : "");
      configs.push_back({"ecc+circ", name, [&, w, zf](const Model& md, uint8_t* o) {
                           scaled_record(md, o, zf, zf);
                           for (int im = 0; im < lfd::kImages; ++im) {
                             const float* e = md.extra.data() + size_t{kExtra} * im;
                             uint8_t* dst = o + size_t{lfd::kImageStride} * im;
                             dst[45] = q8(e[0], scale[0], w);
                             dst[46] = q8(e[1], scale[1], w);
                           }
                         }});
    }
  }
  // Depth-buffer statistics (mean, sd of depth over the silhouette) in the padding.
  for (float w : {0.25f, 0.5f, 1.0f}) {
    for (float zf : {1.0f, 0.5f}) {
      char name[64];
      std::snprintf(name, sizeof name, "depth w%.2g%s", w, zf < 1 ? " (Z,F x0.5)" : "");
      configs.push_back({"depth", name, [&, w, zf](const Model& md, uint8_t* o) {
                           scaled_record(md, o, zf, zf);
                           for (int im = 0; im < lfd::kImages; ++im) {
                             const float* e = md.extra.data() + size_t{kExtra} * im;
                             uint8_t* dst = o + size_t{lfd::kImageStride} * im;
                             dst[45] = q8(e[2], scale[2], w);
                             dst[46] = q8(e[3], scale[3], w);
                           }
                         }});
    }
  }
  // The antipode-symmetric depth statistics: the same grid as "depth".
  for (float w : {0.25f, 0.5f, 1.0f}) {
    for (float zf : {1.0f, 0.5f, 0.33f, 0.25f}) {
      if (w < 1 && zf < 0.5f) continue;
      char name[64];
      std::snprintf(name, sizeof name, "depthsym w%.2g (Z,F x%.2g)", w, zf);
      configs.push_back({"depthsym", name, [&, w, zf](const Model& md, uint8_t* o) {
                           scaled_record(md, o, zf, zf);
                           for (int im = 0; im < lfd::kImages; ++im) {
                             const float* e = md.extra.data() + size_t{kExtra} * im;
                             uint8_t* dst = o + size_t{lfd::kImageStride} * im;
                             dst[45] = q8(e[kSym], scale[kSym], w);
                             dst[46] = q8(e[kSym + 1], scale[kSym + 1], w);
                           }
                         }});
    }
  }
  // Heavier depth weights (Z and F scaled down further), and depth + eccentricity (all 3
  // padding bytes).
  for (float zf : {0.33f, 0.25f}) {
    char name[64];
    std::snprintf(name, sizeof name, "depth w1 (Z,F x%.2g)", zf);
    configs.push_back({"depth", name, [&, zf](const Model& md, uint8_t* o) {
                         scaled_record(md, o, zf, zf);
                         for (int im = 0; im < lfd::kImages; ++im) {
                           const float* e = md.extra.data() + size_t{kExtra} * im;
                           uint8_t* dst = o + size_t{lfd::kImageStride} * im;
                           dst[45] = q8(e[2], scale[2], 1);
                           dst[46] = q8(e[3], scale[3], 1);
                         }
                       }});
  }
  for (float zf : {1.0f, 0.5f, 0.33f}) {
    char name[64];
    std::snprintf(name, sizeof name, "depth+ecc w1 (Z,F x%.2g)", zf);
    configs.push_back({"depth+ecc", name, [&, zf](const Model& md, uint8_t* o) {
                         scaled_record(md, o, zf, zf);
                         for (int im = 0; im < lfd::kImages; ++im) {
                           const float* e = md.extra.data() + size_t{kExtra} * im;
                           uint8_t* dst = o + size_t{lfd::kImageStride} * im;
                           dst[45] = q8(e[2], scale[2], 1);
                           dst[46] = q8(e[3], scale[3], 1);
                           dst[47] = q8(e[0], scale[0], 1);
                         }
                       }});
  }
  // ART in place of the Zernike moments (the same 35 bytes), Fourier kept.
  for (float wa : {0.5f, 1.0f}) {
    char name[64];
    std::snprintf(name, sizeof name, "ART for Zernike w%.2g", wa);
    configs.push_back({"ART vs Zernike", name, [&, wa](const Model& md, uint8_t* o) {
                         scaled_record(md, o, 0, 1);
                         for (int im = 0; im < lfd::kImages; ++im) {
                           const float* e = md.extra.data() + size_t{kExtra} * im + 4;
                           uint8_t* dst = o + size_t{lfd::kImageStride} * im;
                           for (int c = 0; c < kArt; ++c) dst[c] = q8(e[c], scale[4 + c], wa);
                         }
                       }});
  }
  // Not tried: ART and Zernike together. All 80 bytes do not fit in one record, and
  // putting ART in some light fields' records only would not be a fair test; it would
  // need the sum of two full matches (late fusion), which this tool does not do.

  std::vector<Result> results;
  for (const Config& c : configs) {
    results.push_back(run(c.build));
    std::fprintf(stderr, "%-16s %-28s DCG %.4f NN %.4f\n", c.family.c_str(), c.name.c_str(),
                 mean(results.back().dcg), mean(results.back().nn));
  }
  // Report: every config's mean over all queries and per fold; then the cross-validated
  // choice within each family (base included as a candidate).
  std::printf("models %zu, queries %zu, %d folds\n\n", m, queries.size(), folds);
  std::printf("| family | config | DCG (all) | NN (all) |");
  for (int f = 0; f < folds; ++f) std::printf(" fold %d |", f + 1);
  std::printf("\n|---|---|---|---|");
  for (int f = 0; f < folds; ++f) std::printf("---|");
  std::printf("\n");
  for (size_t c = 0; c < configs.size(); ++c) {
    std::printf("| %s | %s | %.4f | %.4f |", configs[c].family.c_str(), configs[c].name.c_str(),
                mean(results[c].dcg), mean(results[c].nn));
    for (int f = 0; f < folds; ++f) std::printf(" %.4f |", mean_where(results[c].dcg, f, true));
    std::printf("\n");
  }
  std::printf("\ncross-validated (parameter chosen on the other folds' queries, base is a candidate):\n");
  std::printf("| family | held-out DCG per fold (chosen config) | CV DCG | base DCG | gain |\n|---|---|---|---|---|\n");
  std::vector<std::string> families;
  for (const Config& c : configs)
    if (std::find(families.begin(), families.end(), c.family) == families.end() && c.family != "base")
      families.push_back(c.family);
  for (const std::string& fam : families) {
    std::vector<size_t> cand = {0};
    for (size_t c = 0; c < configs.size(); ++c)
      if (configs[c].family == fam) cand.push_back(c);
    std::string cells;
    std::vector<double> held(queries.size());
    for (int f = 0; f < folds; ++f) {
      size_t best = cand[0];
      double best_train = -1;
      for (size_t c : cand) {
        const double t = mean_where(results[c].dcg, f, false);
        if (t > best_train + 1e-12) {
          best_train = t;
          best = c;
        }
      }
      for (size_t i = 0; i < queries.size(); ++i)
        if (fold_of[i] == f) held[i] = results[best].dcg[i];
      char buf[128];
      std::snprintf(buf, sizeof buf, "%s%.4f (%s)", f ? ", " : "", mean_where(results[best].dcg, f, true),
                    configs[best].name.c_str());
      cells += buf;
    }
    const double cv = mean(held), base = mean(results[0].dcg);
    std::printf("| %s | %s | %.4f | %.4f | %+.4f |\n", fam.c_str(), cells.c_str(), cv, base, cv - base);
  }
  return 0;
}
