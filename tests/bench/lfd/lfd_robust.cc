// File: lfd_robust.cc
//
// Offline robustness study of the LightField descriptor (Chen et al. 2003, sec. 4.3), in
// process (no servers), on a labelled catalogue: the catalogue's descriptors are
// extracted once (optionally cached), then every query row (as `lightbone eval`: class
// not "misc" with 2+ members) is perturbed exactly as `lightbone eval --perturb P --seed
// S` does (common/mesh/perturb.h, seed S + row index), described in up to --max-n query
// orientations (common/lfd/query_orientations.h) and in optional query-side silhouette
// variants, and ranked against the whole catalogue. For each number N of orientations
// (the distance is the smallest over orientations 0..N-1) it prints the PSB measures
// with the original removed from the ranking (as eval --perturb) and how often the
// original is ranked first (ties with it count as first, as eval --perturb).
// Diagnosis (--diagnose): for each query whose original is beaten at N = 1, the winner,
// the distances query-original / query-winner / original-winner (clean), whether N =
// max-n repairs it, and for similarity the rotation error of the drawn rotation to the
// nearest alignment tried (query_orientations.h AlignmentErrorDegrees).
// --perturb similarity+P (P noise, noise-axis or decimate): P, then a random similarity as
// for --perturb similarity, so the query is both altered and in an arbitrary pose.
// --frame model|pca|pca0: the frame the light fields are rendered in (descriptor.h ViewFrame;
// default: ExtractOptions' default), for catalogue and queries alike. Besides "original
// first", it prints "original or an identical duplicate first": every model that beats
// the original has a clean descriptor identical to the original's (distance 0) or the
// same file bytes, so no ranking could tell them apart.
// --features base,rms1.73,sigma2,fill,dilate4,...: feature variants (lfd::FeatureOptions)
// applied to the catalogue AND the queries (unlike --variants, query side only), each
// quantized with scales measured on --scale-meshes (default data/cgal/meshes, *.off; the
// 99th percentile as lightbone-lfd-scales) and printed as "F:name"; tokens joined by '+'
// combine ("rms1.73+sigma2"); "zonly" / "fonly" keep only the Zernike / Fourier bytes.
// "depth": the depth mean and sd of each view (depth_views.h; the views of --frame, in
// the frames RenderModelViews uses) in padding bytes 45, 46, quantized on the 99th
// percentile over the --scale-meshes' views (never the catalogue's); "zfW": the Zernike
// and Fourier bytes multiplied by W (rounded), so "depth+zf0.25" was the depth descriptor
// chosen by lightbone-lfd-features-cv's cross-validation, studied on version 2. Since
// descriptor version 3 the stored records already hold depth in bytes 45, 46 and the
// match weighs those bytes x4: "depth" now replaces the stored depth bytes with the
// reference rasterizer's, and "zfW" scales Zernike and Fourier against depth weighted x4
// (so "base" is version 3 itself, "depth+zf0.25" is no longer its emulation). Variants
// without other tokens
// reuse the stored records (no second feature pass). The catalogue's depth statistics
// are cached in --cache FILE.depth. "depthsym": the same with each view's statistics
// averaged with those of the opposite direction (DepthViewStats symmetric), its own scales.
// --query-scale S (< 1): queries drawn S times smaller in the view volume (resolution).
// --rough-only T: the --variants apply only to queries whose surface is rough, a quarter
// of its edge length folding by more than T degrees (mesh::MeasureRoughness p25); the
// others' variant columns are their plain descriptor's.
// --dump DIR: light field 1 of the first 12 queries, clean above perturbed, as PGM.
// Usage: lightbone-lfd-robust --tsv furniture-dev.tsv --root data/furniture
//        --perturb similarity|noise|noise-axis|decimate|none|similarity+P [--seed 1] [--max-n 8]
//        [--threads 2] [--cache FILE] [--diagnose] [--variants erode1,erode2,...]
//        [--frame model|pca|pca0] [--features base,rms1.73,...] [--scale-meshes DIR]
//        [--query-scale S] [--rough-only T] [--dump DIR]
#include <algorithm>
#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <fstream>
#include <map>
#include <mutex>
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
#include "common/mesh/principal_frame.h"
#include "common/lfd/query_orientations.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/mesh/roughness.h"
#include "common/render/renderer.h"
#include "tests/bench/lfd/depth_views.h"
#include "tests/bench/catalogue_tsv.h"

using namespace lightbone;

namespace {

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

// A query-side silhouette variant: morphological operation of the silhouettes before the
// features ("erodeK", "openK", "closeK", "medianK": radius / aperture K pixels).
struct Variant {
  std::string name;
  int op = 0;  // cv::MORPH_* or -1 for median
  int radius = 0;
};

Variant ParseVariant(const std::string& s) {
  Variant v;
  v.name = s;
  auto num = [&](size_t at) { return std::atoi(s.c_str() + at); };
  if (s.rfind("erode", 0) == 0) v = {s, cv::MORPH_ERODE, num(5)};
  else if (s.rfind("open", 0) == 0) v = {s, cv::MORPH_OPEN, num(4)};
  else if (s.rfind("close", 0) == 0) v = {s, cv::MORPH_CLOSE, num(5)};
  else if (s.rfind("median", 0) == 0) v = {s, -1, num(6)};
  else v.radius = -1;
  return v;
}

void ApplyVariant(const Variant& v, std::vector<uint8_t>* images) {
  const size_t pixels = size_t{lfd::kImageSize} * lfd::kImageSize;
  const cv::Mat kernel = cv::getStructuringElement(
      cv::MORPH_ELLIPSE, cv::Size(2 * v.radius + 1, 2 * v.radius + 1));
  for (int i = 0; i < lfd::kImages; ++i) {
    cv::Mat img(lfd::kImageSize, lfd::kImageSize, CV_8U, images->data() + pixels * i);
    cv::Mat out;
    if (v.op < 0) {
      cv::medianBlur(img, out, 2 * v.radius + 1);
    } else {
      cv::morphologyEx(img, out, v.op, kernel);
    }
    if (cv::countNonZero(out) == 0) continue;  // keep the original rather than nothing
    out.copyTo(img);
  }
}

// A feature variant (features.h FeatureOptions), applied to catalogue and queries alike:
// "base" or '+'-joined tokens "rmsC" (Zernike disc of C x the RMS pixel radius) and
// "sigmaS" (contour smoothed by a Gaussian of S points). Its quantization scales are
// measured as lightbone-lfd-scales does (99th percentile over the silhouettes of the
// --scale-meshes, not the catalogue).
struct FeatureVariant {
  std::string name;
  lfd::FeatureOptions options;
  std::vector<float> scales;
  bool ok = true;
  int only = 0;  // diagnostics: 1 = Zernike bytes only, 2 = Fourier bytes only
  int depth = 0;          // depth mean / sd in padding bytes 45, 46: 1 one-sided, 2 symmetric
  float zf_weight = 1.f;  // Zernike and Fourier bytes multiplied by this
  // No feature option other than the default: the stored records serve.
  bool Plain() const {
    return only == 0 && options.zernike_rms_radius == 0 && !options.zernike_fill_holes &&
           options.dilation == 0 && options.contour_sigma == 0;
  }
  // The experiment descriptor from a record computed with `options` and the model's depth
  // statistics (DepthViewStats; unused without depth).
  lfd::DescriptorBytes Build(const lfd::DescriptorBytes& record,
                             const std::vector<float>* stats,         // [2]: per kind
                             const std::vector<float>* depth_scales) const {
    if (depth) return lfd::bench::WithDepth(record, stats[depth - 1], depth_scales[depth - 1], zf_weight);
    if (zf_weight == 1.f) return record;
    lfd::DescriptorBytes out = record;
    for (int im = 0; im < lfd::kImages; ++im)
      for (int c = 0; c < lfd::kCoefficients; ++c) {
        uint8_t& b = out[size_t{lfd::kImageStride} * im + c];
        b = static_cast<uint8_t>(std::lround(b * zf_weight));
      }
    return out;
  }
};

FeatureVariant ParseFeatureVariant(const std::string& s) {
  FeatureVariant v;
  v.name = s;
  if (s == "base") return v;
  // "base+zonly" etc.: "base" as a token adds nothing.
  for (const std::string& t : bench::SplitFields(s, '+')) {
    if (t == "base") continue;
    if (t.rfind("rms", 0) == 0) v.options.zernike_rms_radius = std::atof(t.c_str() + 3);
    else if (t.rfind("sigma", 0) == 0) v.options.contour_sigma = std::atof(t.c_str() + 5);
    else if (t == "fill") v.options.zernike_fill_holes = true;
    else if (t.rfind("dilate", 0) == 0) v.options.dilation = std::atoi(t.c_str() + 6);
    else if (t == "zonly") v.only = 1;
    else if (t == "fonly") v.only = 2;
    else if (t == "depth") v.depth = 1;
    else if (t == "depthsym") v.depth = 2;
    else if (t.rfind("zf", 0) == 0 && t.size() > 2) {
      v.zf_weight = static_cast<float>(std::atof(t.c_str() + 2));
      v.ok = v.zf_weight > 0 && v.zf_weight <= 1;
    }
    else v.ok = false;
  }
  return v;
}

}  // namespace

int main(int argc, char** argv) {
  std::string tsv, root = ".", cache, perturb_name = "similarity";
  std::vector<Variant> variants;
  int threads = 2, max_n = 8;
  uint64_t seed = 1;
  bool diagnose = false;
  std::string dump_dir, scale_meshes = "data/cgal/meshes";
  std::vector<FeatureVariant> features;
  double query_scale = 1.0;
  double rough_only = -1;  // < 0: variants for every query
  lfd::ExtractOptions options;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string { return i + 1 < argc ? argv[++i] : ""; };
    if (a == "--tsv") tsv = next();
    else if (a == "--root") root = next();
    else if (a == "--cache") cache = next();
    else if (a == "--perturb") perturb_name = next();
    else if (a == "--seed") seed = std::strtoull(next().c_str(), nullptr, 10);
    else if (a == "--max-n") max_n = std::clamp(std::atoi(next().c_str()), 1, lfd::kMaxQueryOrientations);
    else if (a == "--threads") threads = std::max(1, std::atoi(next().c_str()));
    else if (a == "--diagnose") diagnose = true;
    else if (a == "--dump") dump_dir = next();
    else if (a == "--scale-meshes") scale_meshes = next();
    else if (a == "--query-scale") query_scale = std::atof(next().c_str());
    else if (a == "--rough-only") rough_only = std::atof(next().c_str());
    else if (a == "--features") {
      for (const std::string& f : bench::SplitFields(next(), ',')) {
        features.push_back(ParseFeatureVariant(f));
        if (!features.back().ok) {
          std::fprintf(stderr, "unknown feature variant %s\n", f.c_str());
          return 2;
        }
      }
    }
    else if (a == "--frame") {
      auto f = lfd::ParseViewFrame(next());
      if (!f.ok()) {
        std::fprintf(stderr, "%s\n", std::string(f.status().message()).c_str());
        return 2;
      }
      options.frame = *f;
    }
    else if (a == "--variants") {
      for (const std::string& s : bench::SplitFields(next(), ',')) {
        Variant v = ParseVariant(s);
        if (v.radius < 0) {
          std::fprintf(stderr, "unknown variant %s\n", s.c_str());
          return 2;
        }
        variants.push_back(v);
      }
    } else {
      std::fprintf(stderr,
                   "usage: %s --tsv FILE --root DIR --perturb P|none [--seed S] [--max-n N] "
                   "[--threads T] [--cache FILE] [--diagnose] [--variants erode1,open2,...] "
                   "[--frame model|pca|pca0] [--features base,rmsC,sigmaS,fill,dilateK,...] "
                   "[--scale-meshes DIR] [--query-scale S] [--rough-only T] [--dump DIR]\n",
                   argv[0]);
      return 2;
    }
  }
  const bool perturbed = perturb_name != "none";
  // "similarity+P": perturbation P, then a random similarity (as --perturb similarity)
  // of the perturbed mesh: a noisy or decimated query in an arbitrary pose.
  const std::string kThenRotate = "similarity+";
  const bool then_rotate = perturb_name.rfind(kThenRotate, 0) == 0;
  mesh::Perturbation perturbation = mesh::Perturbation::kSimilarity;
  if (perturbed) {
    auto p = mesh::ParsePerturbation(
        then_rotate ? perturb_name.substr(kThenRotate.size()) : perturb_name);
    if (!p.ok()) {
      std::fprintf(stderr, "%s\n", std::string(p.status().message()).c_str());
      return 2;
    }
    perturbation = *p;
  }
  std::vector<Row> rows;
  if (std::string error; !bench::ReadCatalogueTsv(tsv, &rows, &error)) {
    std::fprintf(stderr, "%s\n", error.c_str());
    return 1;
  }
  const size_t n = rows.size();

  // 1. Catalogue descriptors (cached: a header naming the descriptor version, the frame
  // and the row count, then n records of kDescriptorBytes + 1 ok byte). A cache with
  // another header (an older version, the other frame, another catalogue size, or the
  // header-less format before version 2) is rebuilt, never reused.
  const std::string cache_header =
      "lightbone-lfd-robust cache v" + std::to_string(lfd::kDescriptorVersion) + " frame " +
      std::to_string(static_cast<int>(options.frame)) + " rows " + std::to_string(n) + "\n";
  std::vector<lfd::DescriptorBytes> desc(n);
  std::vector<uint8_t> ok(n, 0);
  bool cached = false;
  if (!cache.empty()) {
    std::ifstream c(cache, std::ios::binary);
    std::string got(cache_header.size(), '\0');
    if (c) c.read(got.data(), static_cast<std::streamsize>(got.size()));
    if (c && got != cache_header) {
      std::fprintf(stderr, "cache %s was written for another descriptor version, frame or "
                   "catalogue; rebuilding it\n", cache.c_str());
      c.setstate(std::ios::failbit);
    }
    if (c) {
      for (size_t i = 0; i < n; ++i) {
        desc[i].resize(lfd::kDescriptorBytes);
        c.read(reinterpret_cast<char*>(desc[i].data()), lfd::kDescriptorBytes);
        c.read(reinterpret_cast<char*>(&ok[i]), 1);
      }
      cached = static_cast<bool>(c);
    }
  }
  if (!cached) {
    ParallelFor(n, threads, [&](size_t i) {
      auto r = render::ThreadRenderer();
      auto m = mesh::LoadMeshFile(root + "/" + rows[i].model);
      if (!r.ok() || !m.ok()) return;
      auto d = lfd::ExtractDescriptor(*m, *r, options);
      if (!d.ok()) return;
      desc[i] = std::move(*d);
      ok[i] = 1;
    });
    if (!cache.empty()) {
      std::ofstream c(cache, std::ios::binary);
      c.write(cache_header.data(), static_cast<std::streamsize>(cache_header.size()));
      for (size_t i = 0; i < n; ++i) {
        desc[i].resize(lfd::kDescriptorBytes);
        c.write(reinterpret_cast<const char*>(desc[i].data()), lfd::kDescriptorBytes);
        c.write(reinterpret_cast<const char*>(&ok[i]), 1);
      }
    }
  }
  // Feature variants: scales from the scale meshes, then the catalogue's descriptors.
  const int nf = static_cast<int>(features.size());
  std::vector<std::vector<lfd::DescriptorBytes>> fdesc(nf, std::vector<lfd::DescriptorBytes>(n));
  bool any_depth = false, any_options = false;
  std::array<bool, 2> kind_used = {false, false};  // one-sided, symmetric depth
  for (const FeatureVariant& f : features) {
    any_depth = any_depth || f.depth;
    if (f.depth) kind_used[f.depth - 1] = true;
    any_options = any_options || !f.Plain();
  }
  if (any_depth && query_scale != 1.0) {
    std::fprintf(stderr, "--query-scale is not supported with depth variants\n");
    return 2;
  }
  std::vector<float> depth_scales[2] = {{1.f, 1.f}, {1.f, 1.f}};
  // Catalogue depth statistics (DepthViewStats) per kind.
  std::vector<std::vector<float>> dstats[2] = {std::vector<std::vector<float>>(n),
                                               std::vector<std::vector<float>>(n)};
  if (nf > 0) {
    std::vector<std::string> files;
    {
      std::string cmd = "ls -1 " + scale_meshes + "/*.off";
      FILE* p = popen(cmd.c_str(), "r");
      char buf[4096];
      while (p && std::fgets(buf, sizeof buf, p)) {
        std::string f = buf;
        while (!f.empty() && (f.back() == '\n' || f.back() == '\r')) f.pop_back();
        files.push_back(f);
      }
      if (p) pclose(p);
    }
    std::vector<std::vector<std::vector<float>>> values(
        nf, std::vector<std::vector<float>>(lfd::kCoefficients));
    std::mutex mu;
    std::vector<float> depth_means[2], depth_sds[2];
    const std::vector<mesh::Vec3> dirs = lfd::AllViewDirections();
    ParallelFor(files.size(), threads, [&](size_t i) {
      auto r = render::ThreadRenderer();
      auto m = mesh::LoadMeshFile(files[i]);
      if (!r.ok() || !m.ok() || !mesh::NormalizeToUnitSphere(&*m).ok()) return;
      for (int kind = 0; kind < 2; ++kind) {
        if (!kind_used[kind]) continue;
        std::vector<float> means, sds;
        lfd::bench::AppendScaleSamples(*m, &means, &sds, kind == 1);
        std::lock_guard<std::mutex> lock(mu);
        depth_means[kind].insert(depth_means[kind].end(), means.begin(), means.end());
        depth_sds[kind].insert(depth_sds[kind].end(), sds.begin(), sds.end());
      }
      if (!any_options) return;
      std::vector<uint8_t> images;
      if (!(*r)->RenderSilhouettes(*m, dirs, lfd::kImageSize, &images).ok()) return;
      const size_t px = size_t{lfd::kImageSize} * lfd::kImageSize;
      std::vector<std::vector<std::vector<float>>> local(
          nf, std::vector<std::vector<float>>(lfd::kCoefficients));
      for (int v = 0; v < nf; ++v) {
        if (features[v].Plain()) continue;
        for (int k = 0; k < lfd::kImages; ++k) {
          const uint8_t* image = images.data() + px * k;
          cv::Mat dilated;
          if (features[v].options.dilation > 0) {
            const int d = 2 * features[v].options.dilation + 1;
            cv::dilate(cv::Mat(lfd::kImageSize, lfd::kImageSize, CV_8U, const_cast<uint8_t*>(image)),
                       dilated, cv::getStructuringElement(cv::MORPH_ELLIPSE, cv::Size(d, d)));
            image = dilated.data;
          }
          const auto z = lfd::ZernikeMagnitudes(image, lfd::kImageSize, features[v].options);
          const auto fc = lfd::FourierCoefficients(image, lfd::kImageSize, features[v].options);
          for (int c = 0; c < lfd::kZernike; ++c) local[v][c].push_back(z[c]);
          for (int c = 0; c < lfd::kFourier; ++c) local[v][lfd::kZernike + c].push_back(fc[c]);
        }
      }
      std::lock_guard<std::mutex> lock(mu);
      for (int v = 0; v < nf; ++v)
        for (int c = 0; c < lfd::kCoefficients; ++c)
          values[v][c].insert(values[v][c].end(), local[v][c].begin(), local[v][c].end());
    });
    for (int kind = 0; kind < 2; ++kind) {
      if (!kind_used[kind]) continue;
      for (int k = 0; k < 2; ++k) {
        std::vector<float>& x = k == 0 ? depth_means[kind] : depth_sds[kind];
        std::sort(x.begin(), x.end());
        const float p99 = x.empty() ? 1.f : x[std::min(x.size() - 1, x.size() * 99 / 100)];
        depth_scales[kind][k] = p99 > 0 ? p99 : 1.f;
      }
      std::printf("%s depth scales (99th percentile over %zu views of %s): mean %.4f, sd %.4f\n",
                  kind ? "symmetric" : "one-sided", depth_means[kind].size(), scale_meshes.c_str(),
                  depth_scales[kind][0], depth_scales[kind][1]);
    }
    for (int v = 0; v < nf; ++v) {
      if (features[v].Plain()) {
        std::printf("feature variant %s: the stored records and scales\n", features[v].name.c_str());
        continue;
      }
      double max_rel = 0;
      for (int c = 0; c < lfd::kCoefficients; ++c) {
        std::vector<float>& x = values[v][c];
        std::sort(x.begin(), x.end());
        const float p99 = x.empty() ? 1.f : x[std::min(x.size() - 1, x.size() * 99 / 100)];
        features[v].scales.push_back(p99 > 0 ? p99 : 1.f);
        max_rel = std::max(max_rel, std::abs(p99 / lfd::internal::StoredScales()[c] - 1.0));
      }
      // Diagnostics: the other group quantized to 0 everywhere (a huge scale).
      for (int c = 0; c < lfd::kCoefficients; ++c) {
        if ((features[v].only == 1 && c >= lfd::kZernike) || (features[v].only == 2 && c < lfd::kZernike))
          features[v].scales[c] = 1e30f;
      }
      features[v].options.scales = features[v].scales.data();
      std::printf("feature variant %s: scales from %zu silhouettes of %s, max relative "
                  "difference to the stored scales %.3f\n", features[v].name.c_str(),
                  values[v][0].size(), scale_meshes.c_str(), max_rel);
    }
    // Catalogue depth statistics, cached beside the descriptors' cache.
    std::array<bool, 2> depth_cached = {!kind_used[0], !kind_used[1]};
    std::array<std::string, 2> depth_cache, depth_header;
    for (int kind = 0; kind < 2; ++kind) {
      depth_cache[kind] = cache.empty() ? "" : cache + (kind ? ".depthsym" : ".depth");
      depth_header[kind] = std::string("lightbone-lfd-robust depth cache v1 ") +
                           (kind ? "symmetric" : "one-sided") + " frame " +
                           std::to_string(static_cast<int>(options.frame)) + " rows " +
                           std::to_string(n) + "\n";
      if (!kind_used[kind] || depth_cache[kind].empty()) continue;
      std::ifstream c(depth_cache[kind], std::ios::binary);
      std::string got(depth_header[kind].size(), '\0');
      if (c) c.read(got.data(), static_cast<std::streamsize>(got.size()));
      if (c && got == depth_header[kind]) {
        for (size_t i = 0; i < n && c; ++i) {
          uint8_t has = 0;
          c.read(reinterpret_cast<char*>(&has), 1);
          if (!has) continue;
          dstats[kind][i].resize(2 * size_t{lfd::kImages});
          c.read(reinterpret_cast<char*>(dstats[kind][i].data()), dstats[kind][i].size() * sizeof(float));
        }
        depth_cached[kind] = static_cast<bool>(c);
      }
    }
    ParallelFor(n, threads, [&](size_t i) {
      if (!ok[i]) return;
      if (!any_options && depth_cached[0] && depth_cached[1]) return;
      auto m = mesh::LoadMeshFile(root + "/" + rows[i].model);
      if (!m.ok()) return;
      for (int kind = 0; kind < 2; ++kind) {
        if (depth_cached[kind]) continue;
        auto s = lfd::bench::DepthViewStats(*m, options.frame, 0, kind == 1);
        if (s.ok()) dstats[kind][i] = std::move(*s);
      }
      if (!any_options) return;
      auto r = render::ThreadRenderer();
      if (!r.ok()) return;
      auto images = lfd::internal::RenderModelViews(*m, *r, 0, options);
      if (!images.ok()) return;
      for (int v = 0; v < nf; ++v) {
        if (!features[v].Plain()) fdesc[v][i] = lfd::internal::DescribeViews(*images, features[v].options);
      }
    });
    for (int kind = 0; kind < 2; ++kind) {
      if (depth_cached[kind] || depth_cache[kind].empty()) continue;
      std::ofstream c(depth_cache[kind], std::ios::binary);
      c.write(depth_header[kind].data(), static_cast<std::streamsize>(depth_header[kind].size()));
      for (size_t i = 0; i < n; ++i) {
        const uint8_t has = dstats[kind][i].empty() ? 0 : 1;
        c.write(reinterpret_cast<const char*>(&has), 1);
        if (has) {
          c.write(reinterpret_cast<const char*>(dstats[kind][i].data()),
                  dstats[kind][i].size() * sizeof(float));
        }
      }
    }
    for (size_t i = 0; i < n; ++i) {
      const std::vector<float> stats[2] = {dstats[0][i], dstats[1][i]};
      if (!ok[i] || (kind_used[0] && stats[0].empty()) || (kind_used[1] && stats[1].empty())) {
        for (int v = 0; v < nf; ++v) fdesc[v][i].clear();
        continue;
      }
      for (int v = 0; v < nf; ++v) {
        const lfd::DescriptorBytes& record = features[v].Plain() ? desc[i] : fdesc[v][i];
        if (record.empty()) continue;
        fdesc[v][i] = features[v].Build(record, stats, depth_scales);
      }
    }
  }

  // Identical duplicates: same file bytes, or a clean descriptor identical to another's.
  std::vector<size_t> file_hash(n, 0);
  for (size_t i = 0; i < n; ++i) {
    std::ifstream f(root + "/" + rows[i].model, std::ios::binary);
    std::stringstream bytes;
    bytes << f.rdbuf();
    file_hash[i] = std::hash<std::string>{}(bytes.str());
  }
  auto identical = [&](size_t a, size_t b) {
    return file_hash[a] == file_hash[b] || lfd::ModelDistance(desc[a].data(), desc[b].data()) == 0;
  };
  std::map<std::string, size_t> class_size;
  for (size_t i = 0; i < n; ++i)
    if (ok[i]) ++class_size[rows[i].cls];
  std::vector<size_t> queries;
  for (size_t i = 0; i < n; ++i) {
    if (ok[i] && rows[i].cls != "misc" && class_size[rows[i].cls] >= 2) queries.push_back(i);
  }

  // 2. Query descriptors and distances: dist[q][model][o] for orientations, then one
  // column per variant (of orientation 0).
  const int cols = max_n + static_cast<int>(variants.size()) + nf;
  const int fcol0 = max_n + static_cast<int>(variants.size());
  std::vector<uint32_t> dist(queries.size() * n * cols, UINT32_MAX);
  std::vector<double> rot_err1(queries.size(), -1), rot_errn(queries.size(), -1);
  std::vector<double> cpu_per_orientation(queries.size(), 0);
  std::vector<double> gap(queries.size(), -1);  // SmallestRelativeGap of the clean model
  std::atomic<int> failed{0};
  std::atomic<int> rough_queries{0};
  const auto t0 = std::chrono::steady_clock::now();
  ParallelFor(queries.size(), threads, [&](size_t qi) {
    const size_t row = queries[qi];
    auto r = render::ThreadRenderer();
    auto m = mesh::LoadMeshFile(root + "/" + rows[row].model);
    if (!r.ok() || !m.ok()) {
      ++failed;
      return;
    }
    mesh::TriangleMesh query = *m;
    if (perturbed) {
      if (then_rotate && perturbation != mesh::Perturbation::kSimilarity) {
        auto p = mesh::ApplyPerturbation(perturbation, *m, seed + row);
        if (!p.ok()) {
          ++failed;
          return;
        }
        query = std::move(*p);
      }
      if (then_rotate || perturbation == mesh::Perturbation::kSimilarity) {
        mesh::SimilarityParams drawn;
        auto p = mesh::RandomSimilarity(query, seed + row, {}, &drawn);
        if (!p.ok()) {
          ++failed;
          return;
        }
        query = std::move(*p);
        std::array<double, 9> rot;
        for (int e = 0; e < 9; ++e) rot[e] = drawn.rotation[e];
        rot_err1[qi] = lfd::AlignmentErrorDegrees(rot, 1);
        rot_errn[qi] = lfd::AlignmentErrorDegrees(rot, max_n);
      } else {
        auto p = mesh::ApplyPerturbation(perturbation, *m, seed + row);
        if (!p.ok()) {
          ++failed;
          return;
        }
        query = std::move(*p);
      }
    }
    {
      auto frame = mesh::SurfacePrincipalFrame(*m);  // of the clean model, either frame
      if (frame.ok()) gap[qi] = mesh::SmallestRelativeGap(*frame);
    }
    std::vector<lfd::DescriptorBytes> qd;
    const double c0 = bench::ThreadCpuSeconds();
    std::vector<uint8_t> images0;
    std::vector<float> depth0;  // orientation 0's depth statistics, for the variants
    for (int o = 0; o < max_n; ++o) {
      lfd::ExtractOptions query_options = options;
      query_options.view_scale = query_scale;
      std::vector<float> depth;
      auto images = lfd::internal::RenderModelViews(query, *r, o, query_options, &depth);
      if (!images.ok()) {
        ++failed;
        return;
      }
      qd.push_back(lfd::internal::DescribeViews(*images, {}, &depth));
      if (o == 0) {
        images0 = std::move(*images);
        depth0 = std::move(depth);
      }
    }
    if (!dump_dir.empty() && qi < 12) {
      // Light field 1 (the model's own frame), 10 views in a row: clean above, query below.
      auto clean = lfd::internal::RenderModelViews(*m, *r, 0, options);
      const int s = lfd::kImageSize;
      std::ofstream f(dump_dir + "/q" + std::to_string(qi) + ".pgm", std::ios::binary);
      f << "P5\n" << s * lfd::kViews << " " << 2 * s << "\n255\n";
      for (int half = 0; half < 2 && clean.ok(); ++half) {
        const std::vector<uint8_t>& im = half == 0 ? *clean : images0;
        for (int y = 0; y < s; ++y)
          for (int v = 0; v < lfd::kViews; ++v)
            f.write(reinterpret_cast<const char*>(im.data() + (size_t(lfd::kViews + v) * s + y) * s), s);
      }
    }
    cpu_per_orientation[qi] = (bench::ThreadCpuSeconds() - c0) / max_n;
    const bool rough = rough_only < 0 || mesh::MeasureRoughness(query).p25_degrees > rough_only;
    if (rough) ++rough_queries;
    for (const Variant& v : variants) {
      if (!rough) {  // the variant's column is the plain query's
        qd.push_back(qd[0]);
        continue;
      }
      std::vector<uint8_t> images = images0;
      ApplyVariant(v, &images);
      qd.push_back(lfd::internal::DescribeViews(images, {}, &depth0));
    }
    std::vector<float> qstats[2];
    for (int kind = 0; kind < 2; ++kind) {
      if (!kind_used[kind]) continue;
      auto s = lfd::bench::DepthViewStats(query, options.frame, 0, kind == 1);
      if (!s.ok()) {
        ++failed;
        return;
      }
      qstats[kind] = std::move(*s);
    }
    for (int v = 0; v < nf; ++v) {
      qd.push_back(features[v].Build(features[v].Plain() ? qd[0]
                                                         : lfd::internal::DescribeViews(images0, features[v].options),
                                     qstats, depth_scales));
    }
    for (size_t b = 0; b < n; ++b) {
      if (!ok[b]) continue;
      for (int c = 0; c < fcol0; ++c) {
        dist[(qi * n + b) * cols + c] = lfd::ModelDistance(qd[c].data(), desc[b].data());
      }
      for (int v = 0; v < nf; ++v) {
        if (fdesc[v][b].empty()) continue;
        dist[(qi * n + b) * cols + fcol0 + v] =
            lfd::ModelDistance(qd[fcol0 + v].data(), fdesc[v][b].data());
      }
    }
  });
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::vector<double> sorted_cpu = cpu_per_orientation;
  std::sort(sorted_cpu.begin(), sorted_cpu.end());
  std::printf("perturb %s seed %llu: %zu models, %zu queries (%d failed), %.1f s wall; "
              "median CPU per query orientation %.1f ms\n",
              perturb_name.c_str(), static_cast<unsigned long long>(seed), n, queries.size(),
              failed.load(), wall, 1000 * sorted_cpu[sorted_cpu.size() / 2]);
  if (rough_only >= 0) {
    std::printf("variants applied to the %d queries whose dihedral angle p25 > %g degrees\n",
                rough_queries.load(), rough_only);
  }

  // 3. Scoring of a distance function d(qi, b).
  struct Score {
    eval::Measures m;
    double rank1 = 0, rank1_dup = 0, mean_rank = 0;
    // Original first (ties count) among queries whose clean model's SmallestRelativeGap
    // is < 0.05, in [0.05, 0.2), >= 0.2: {first, queries}.
    std::array<std::array<int, 2>, 3> by_gap{};
  };
  auto score = [&](auto&& d) {
    std::vector<eval::Measures> all;
    size_t first = 0, first_dup = 0;
    std::array<std::array<int, 2>, 3> by_gap{};
    double rank_sum = 0;
    for (size_t qi = 0; qi < queries.size(); ++qi) {
      const size_t row = queries[qi];
      std::vector<size_t> order;
      for (size_t b = 0; b < n; ++b)
        if (ok[b] && b != row) order.push_back(b);
      std::stable_sort(order.begin(), order.end(),
                       [&](size_t x, size_t y) { return d(qi, x) < d(qi, y); });
      std::vector<bool> rel;
      for (size_t b : order) rel.push_back(rows[b].cls == rows[row].cls);
      all.push_back(eval::ScoreRanking(rel, class_size[rows[row].cls] - 1));
      size_t rank = 1;
      bool only_duplicates = true;
      const uint32_t self = d(qi, row);
      for (size_t b = 0; b < n; ++b) {
        if (ok[b] && b != row && d(qi, b) < self) {
          ++rank;
          only_duplicates = only_duplicates && identical(row, b);
        }
      }
      first += rank == 1;
      first_dup += only_duplicates;
      const int bucket = gap[qi] < 0.05 ? 0 : (gap[qi] < 0.2 ? 1 : 2);
      by_gap[bucket][0] += rank == 1;
      ++by_gap[bucket][1];
      rank_sum += static_cast<double>(rank);
    }
    Score s;
    s.m = eval::Mean(all);
    s.rank1 = static_cast<double>(first) / queries.size();
    s.rank1_dup = static_cast<double>(first_dup) / queries.size();
    s.by_gap = by_gap;
    s.mean_rank = rank_sum / queries.size();
    return s;
  };
  auto print = [&](const std::string& name, const Score& s) {
    std::printf("  %-14s NN %.3f FT %.3f ST %.3f E %.3f DCG %.3f  original first %.1f%% "
                "(or an identical duplicate %.1f%%) mean rank %.2f; by axis gap <0.05 %d/%d, "
                "0.05-0.2 %d/%d, >=0.2 %d/%d\n",
                name.c_str(), s.m.nn, s.m.ft, s.m.st, s.m.e, s.m.dcg, 100 * s.rank1,
                100 * s.rank1_dup, s.mean_rank, s.by_gap[0][0], s.by_gap[0][1], s.by_gap[1][0],
                s.by_gap[1][1], s.by_gap[2][0], s.by_gap[2][1]);
  };
  auto min_over = [&](int count) {
    return [&, count](size_t qi, size_t b) {
      uint32_t best = UINT32_MAX;
      for (int c = 0; c < count; ++c) best = std::min(best, dist[(qi * n + b) * cols + c]);
      return best;
    };
  };
  for (int count = 1; count <= max_n; count *= 2) {
    print("N=" + std::to_string(count), score(min_over(count)));
    if (count * 2 > max_n && count != max_n) print("N=" + std::to_string(max_n), score(min_over(max_n)));
  }
  for (size_t v = 0; v < variants.size(); ++v) {
    const int c = max_n + static_cast<int>(v);
    print(variants[v].name, score([&, c](size_t qi, size_t b) { return dist[(qi * n + b) * cols + c]; }));
    print("N=1+" + variants[v].name, score([&, c](size_t qi, size_t b) {
            return std::min(dist[(qi * n + b) * cols], dist[(qi * n + b) * cols + c]);
          }));
  }

  for (int v = 0; v < nf; ++v) {
    const int c = fcol0 + v;
    print("F:" + features[v].name, score([&, c](size_t qi, size_t b) { return dist[(qi * n + b) * cols + c]; }));
  }

  if (diagnose) {
    // Failures at N = 1: the winner, distances, repair by N = max_n, and the diagnosis.
    const auto d1 = min_over(1);
    const auto dn = min_over(max_n);
    int failures = 0, repaired = 0, near_dup = 0, other = 0;
    double err_fail = 0, err_ok = 0;
    int n_fail_err = 0, n_ok_err = 0;
    std::vector<double> self_ratio;
    for (size_t qi = 0; qi < queries.size(); ++qi) {
      const size_t row = queries[qi];
      size_t winner = row;
      for (size_t b = 0; b < n; ++b)
        if (ok[b] && b != row && d1(qi, b) < d1(qi, winner)) winner = b;
      if (rot_err1[qi] >= 0) {
        if (winner != row) {
          err_fail += rot_err1[qi];
          ++n_fail_err;
        } else {
          err_ok += rot_err1[qi];
          ++n_ok_err;
        }
      }
      if (winner == row) continue;
      ++failures;
      size_t winner_n = row;
      for (size_t b = 0; b < n; ++b)
        if (ok[b] && b != row && dn(qi, b) < dn(qi, winner_n)) winner_n = b;
      const uint32_t clean = lfd::ModelDistance(desc[row].data(), desc[winner].data());
      const bool fixed = winner_n == row;
      // Near-duplicate: the winner differs from the original by less than the perturbed
      // query does at its best alignment (N = max_n).
      const bool dup = !fixed && clean < dn(qi, row);
      repaired += fixed;
      near_dup += dup;
      other += !fixed && !dup;
      std::printf("  fail %-44s win %-44s d(q,o) %6u->%6u d(q,w) %6u d(o,w) %6u %s%s",
                  rows[row].model.c_str(), rows[winner].model.c_str(), d1(qi, row), dn(qi, row),
                  d1(qi, winner), clean, fixed ? "fixed-by-N" : (dup ? "near-duplicate" : "other"),
                  rows[winner].cls == rows[row].cls ? " same-class" : " other-class");
      if (rot_err1[qi] >= 0) std::printf(" rot-err %.1f->%.1f deg", rot_err1[qi], rot_errn[qi]);
      std::printf(" axis-gap %.3f%s", gap[qi], identical(row, winner) ? " identical" : "");
      std::printf("\n");
    }
    std::printf("diagnosis (N=1 failures %d of %zu): repaired by N=%d: %d; near-duplicate "
                "(d(original, winner) < d(query, original) at N=%d): %d; other: %d\n",
                failures, queries.size(), max_n, repaired, max_n, near_dup, other);
    if (n_fail_err + n_ok_err > 0) {
      std::printf("rotation error to the nearest alignment (N=1): failures mean %.2f deg, "
                  "successes mean %.2f deg\n",
                  n_fail_err ? err_fail / n_fail_err : 0.0, n_ok_err ? err_ok / n_ok_err : 0.0);
    }
  }
  return 0;
}
