// File: lfd_roughness.cc
//
// Study: can a query tell that its surface is rough (vertex noise) before it is matched?
// For every query row of a labelled catalogue (as `lightbone eval`: class not "misc"
// with 2+ members), each perturbation of `lightbone eval --perturb` (seed S + row index,
// as there) and the clean mesh, prints the quantiles over the queries of
// mesh::MeasureRoughness (dihedral angles across edges, length-weighted) and of a
// silhouette statistic (light field 0's 10 views: pixels an opening then closing by a
// 3 x 3 ellipse changes, per boundary pixel), and for a threshold on the median dihedral
// angle the fraction of each condition's queries above it.
// With --meshes DIR instead: each mesh file of DIR, its statistics clean and under the
// vertex noise (seed S).
// Usage: lightbone-lfd-roughness --tsv furniture-dev.tsv --root data/furniture [--seed 1]
//        [--threads 2]
//        lightbone-lfd-roughness --meshes data/cgal/meshes [--seed 1]
#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>

#include "common/lfd/descriptor.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/perturb.h"
#include "common/mesh/roughness.h"
#include "common/render/renderer.h"

using namespace lightbone;

namespace {

double SilhouetteIrregularity(const std::vector<uint8_t>& images) {
  const int s = lfd::kImageSize;
  const cv::Mat k = cv::getStructuringElement(cv::MORPH_ELLIPSE, {3, 3});
  double changed = 0, boundary = 0;
  for (int v = 0; v < lfd::kViews; ++v) {
    cv::Mat img(s, s, CV_8U, const_cast<uint8_t*>(images.data()) + size_t(v) * s * s);
    cv::Mat oc, diff, er, edge;
    cv::morphologyEx(img, oc, cv::MORPH_OPEN, k);
    cv::morphologyEx(oc, oc, cv::MORPH_CLOSE, k);
    cv::bitwise_xor(img, oc, diff);
    changed += cv::countNonZero(diff);
    cv::erode(img, er, k);
    cv::bitwise_xor(img, er, edge);
    boundary += cv::countNonZero(edge);
  }
  return boundary > 0 ? changed / boundary : 0;
}

}  // namespace

int main(int argc, char** argv) {
  std::string tsv, root, meshes_dir;
  uint64_t seed = 1;
  int threads = 2;
  for (int i = 1; i + 1 < argc; i += 2) {
    const std::string a = argv[i];
    if (a == "--tsv") tsv = argv[i + 1];
    else if (a == "--root") root = argv[i + 1];
    else if (a == "--seed") seed = std::stoull(argv[i + 1]);
    else if (a == "--threads") threads = std::stoi(argv[i + 1]);
    else if (a == "--meshes") meshes_dir = argv[i + 1];
    else {
      std::fprintf(stderr, "unknown flag %s\n", a.c_str());
      return 2;
    }
  }
  if (!meshes_dir.empty()) {
    // Every mesh of a directory: its statistics clean and under the paper's vertex noise.
    std::vector<std::string> files;
    for (const auto& e : std::filesystem::directory_iterator(meshes_dir))
      if (e.is_regular_file()) files.push_back(e.path().string());
    std::sort(files.begin(), files.end());
    std::printf("%-28s %8s  %8s %8s %8s %6s | noise: %8s %8s\n", "mesh", "edges", "p25", "median",
                "p75", "flat", "p25", "median");
    for (const std::string& f : files) {
      auto m = mesh::LoadMeshFile(f);
      if (!m.ok()) continue;
      const mesh::Roughness c = mesh::MeasureRoughness(*m);
      auto noisy = mesh::JitterVertices(*m, seed);
      if (!noisy.ok()) continue;
      const mesh::Roughness n = mesh::MeasureRoughness(*noisy);
      std::printf("%-28s %8zu  %8.3f %8.3f %8.3f %6.3f | noise: %8.3f %8.3f\n",
                  std::filesystem::path(f).filename().c_str(), c.edges, c.p25_degrees,
                  c.median_degrees, c.p75_degrees, c.flat_fraction, n.p25_degrees, n.median_degrees);
    }
    return 0;
  }
  if (tsv.empty() || root.empty()) {
    std::fprintf(stderr, "usage: lightbone-lfd-roughness --tsv FILE --root DIR [--seed S] [--threads T]\n");
    return 2;
  }
  std::ifstream in(tsv);
  std::vector<std::pair<std::string, std::string>> rows;  // class, model
  std::string line;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream ss(line);
    for (std::string x; std::getline(ss, x, '\t');) f.push_back(x);
    if (f.size() < 5 || f[0] == "catalog") continue;
    const std::string cls = f[3], model = f[4];
    rows.push_back({cls, model});
  }
  std::map<std::string, int> size;
  for (auto& r : rows) ++size[r.first];
  std::vector<size_t> queries;
  for (size_t i = 0; i < rows.size(); ++i)
    if (rows[i].first != "misc" && size[rows[i].first] >= 2) queries.push_back(i);
  const char* names[5] = {"none", "similarity", "noise", "noise-axis", "decimate"};
  // stats[c][q] = {p25, median, p75, flat, silhouette}
  std::vector<std::vector<std::array<double, 5>>> stats(5, std::vector<std::array<double, 5>>(queries.size()));
  std::vector<std::vector<bool>> ok(5, std::vector<bool>(queries.size(), false));
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      auto r = render::ThreadRenderer();
      for (size_t qi = next++; qi < queries.size(); qi = next++) {
        const size_t row = queries[qi];
        auto m = mesh::LoadMeshFile(root + "/" + rows[row].second);
        if (!m.ok() || !r.ok()) continue;
        for (int c = 0; c < 5; ++c) {
          mesh::TriangleMesh q = *m;
          if (c > 0) {
            auto p = mesh::ApplyPerturbation(*mesh::ParsePerturbation(names[c]), *m, seed + row);
            if (!p.ok()) continue;
            q = std::move(*p);
          }
          const mesh::Roughness rough = mesh::MeasureRoughness(q);
          auto images = lfd::internal::RenderModelViews(q, *r, 0, {});
          if (!images.ok()) continue;
          stats[c][qi] = {rough.p25_degrees, rough.median_degrees, rough.p75_degrees,
                          rough.flat_fraction, SilhouetteIrregularity(*images)};
          ok[c][qi] = true;
        }
      }
    });
  }
  for (auto& th : pool) th.join();
  const char* stat_names[5] = {"dihedral p25", "dihedral median", "dihedral p75", "flat fraction",
                               "silhouette irregularity"};
  for (int s = 0; s < 5; ++s) {
    std::printf("%s (min p5 p25 p50 p75 p95 max)\n", stat_names[s]);
    for (int c = 0; c < 5; ++c) {
      std::vector<double> v;
      for (size_t q = 0; q < queries.size(); ++q)
        if (ok[c][q]) v.push_back(stats[c][q][s]);
      if (v.empty()) continue;
      std::sort(v.begin(), v.end());
      auto at = [&](double f) { return v[std::min(v.size() - 1, size_t(f * (v.size() - 1) + 0.5))]; };
      std::printf("  %-11s n=%3zu  %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f %7.3f\n", names[c], v.size(),
                  at(0), at(0.05), at(0.25), at(0.5), at(0.75), at(0.95), at(1));
    }
  }
  for (int s = 0; s < 5; ++s) {
    std::printf("%s: fraction of queries above threshold\n", stat_names[s]);
    for (double th : {0.5, 1.0, 2.0, 3.0, 5.0, 8.0, 10.0, 15.0, 20.0, 30.0}) {
      std::printf("  > %5.1f:", th);
      for (int c = 0; c < 5; ++c) {
        int above = 0, n = 0;
        for (size_t q = 0; q < queries.size(); ++q)
          if (ok[c][q]) {
            ++n;
            above += stats[c][q][s] > th;
          }
        std::printf("  %s %.3f", names[c], n ? double(above) / n : 0.0);
      }
      std::printf("\n");
    }
  }
  return 0;
}
