// File: lfd_scales.cc
//
// Measures the quantization scales of the LightField image features (common/lfd/
// features.cc) on a set of meshes that is NOT the evaluation catalogue: by default the
// CGAL sample meshes in data/cgal/meshes. For every mesh, the 100 silhouettes of the
// descriptor are rendered and the raw (unquantized) Zernike magnitudes and Fourier
// coefficients computed; the chosen percentile of each coefficient over all silhouettes
// is printed as the value mapped to 255 (larger values saturate). The same for the depth
// statistics of descriptor version 3 (common/lfd/depth.h: mean and standard deviation of
// each view's depth, drawn in the silhouettes' pass), over the views that cover a pixel.
// Usage: lightbone-lfd-scales [--percentile 99] mesh1.off mesh2.off ...
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "common/lfd/cameras.h"
#include "common/lfd/features.h"
#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"

using namespace lightbone;

int main(int argc, char** argv) {
  double percentile = 99;
  std::vector<std::string> files;
  for (int i = 1; i < argc; ++i) {
    if (std::strcmp(argv[i], "--percentile") == 0 && i + 1 < argc) {
      percentile = std::atof(argv[++i]);
    } else {
      files.push_back(argv[i]);
    }
  }
  auto renderer = render::Renderer::Create();
  if (!renderer.ok()) {
    std::fprintf(stderr, "%s\n", std::string(renderer.status().message()).c_str());
    return 1;
  }
  std::vector<std::vector<float>> values(lfd::kCoefficients);
  std::vector<float> depth_values[2];  // mean, sd
  const std::vector<mesh::Vec3> dirs = lfd::AllViewDirections();
  int used = 0;
  for (const std::string& f : files) {
    auto m = mesh::LoadMeshFile(f);
    if (!m.ok()) {
      std::fprintf(stderr, "skip %s: %s\n", f.c_str(), std::string(m.status().message()).c_str());
      continue;
    }
    if (!mesh::NormalizeToUnitSphere(&*m).ok()) continue;
    std::vector<uint8_t> images;
    std::vector<float> depth;
    if (!(*renderer)->RenderSilhouettes(*m, dirs, lfd::kImageSize, &images, &depth).ok()) continue;
    ++used;
    const size_t px = size_t{lfd::kImageSize} * lfd::kImageSize;
    for (int i = 0; i < lfd::kImages; ++i) {
      const auto z = lfd::ZernikeMagnitudes(images.data() + px * i, lfd::kImageSize);
      const auto fc = lfd::FourierCoefficients(images.data() + px * i, lfd::kImageSize);
      for (int c = 0; c < lfd::kZernike; ++c) values[c].push_back(z[c]);
      for (int c = 0; c < lfd::kFourier; ++c) values[lfd::kZernike + c].push_back(fc[c]);
      if (depth[2 * i] > 0) {  // {0, 0}: the view covers no pixel
        depth_values[0].push_back(depth[2 * i]);
        depth_values[1].push_back(depth[2 * i + 1]);
      }
    }
  }
  std::printf("// %d meshes, %zu silhouettes, percentile %.1f\n", used, values[0].size(), percentile);
  std::printf("// coefficient: p50 p90 p99 max -> scale\n");
  std::vector<float> scales;
  auto summarize = [&](const char* label, std::vector<float>& v) {
    std::sort(v.begin(), v.end());
    auto at = [&](double p) { return v.empty() ? 0.f : v[std::min(v.size() - 1, static_cast<size_t>(p / 100 * v.size()))]; };
    std::printf("// %s: %.5f %.5f %.5f %.5f\n", label, at(50), at(90), at(99), v.empty() ? 0.f : v.back());
    scales.push_back(at(percentile));
  };
  for (int c = 0; c < lfd::kCoefficients; ++c) {
    char label[8];
    std::snprintf(label, sizeof label, "%2d", c);
    summarize(label, values[c]);
  }
  summarize("depth mean", depth_values[0]);
  summarize("depth sd", depth_values[1]);
  std::printf("zernike:");
  for (int c = 0; c < lfd::kZernike; ++c) std::printf(" %.4gf,", scales[c]);
  std::printf("\nfourier:");
  for (int c = lfd::kZernike; c < lfd::kCoefficients; ++c) std::printf(" %.4gf,", scales[c]);
  std::printf("\ndepth: %.4ff, %.4ff,\n", scales[lfd::kCoefficients], scales[lfd::kCoefficients + 1]);
  return 0;
}
