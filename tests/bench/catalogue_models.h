// File: catalogue_models.h
//
// The worker pool of the offline catalogue studies: every row's model is loaded (paths
// under `root`) on one of `threads` workers, each with its own renderer, and handed to
// fn(row index, mesh, renderer). A model that does not load is reported on stderr
// ("skip PATH: why") and not handed on. Benchmarks only.
#ifndef LIGHTBONE_TESTS_BENCH_CATALOGUE_MODELS_H_
#define LIGHTBONE_TESTS_BENCH_CATALOGUE_MODELS_H_

#include <atomic>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include "common/mesh/mesh.h"
#include "common/mesh/mesh_io.h"
#include "common/render/renderer.h"
#include "tests/bench/catalogue_tsv.h"

namespace lightbone::bench {

template <typename Fn>
void ForEachCatalogueModel(const std::vector<CatalogueRow>& rows, const std::string& root,
                           int threads, Fn fn) {
  std::atomic<size_t> next{0};
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&] {
      auto r = render::ThreadRenderer();
      if (!r.ok()) {
        std::fprintf(stderr, "renderer: %s\n", std::string(r.status().message()).c_str());
        return;
      }
      for (size_t i = next++; i < rows.size(); i = next++) {
        auto m = mesh::LoadMeshFile(root + "/" + rows[i].model);
        if (!m.ok()) {
          std::fprintf(stderr, "skip %s: %s\n", rows[i].model.c_str(),
                       std::string(m.status().message()).c_str());
          continue;
        }
        fn(i, *m, **r);
      }
    });
  }
  for (auto& th : pool) th.join();
}

}  // namespace lightbone::bench

#endif  // LIGHTBONE_TESTS_BENCH_CATALOGUE_MODELS_H_
