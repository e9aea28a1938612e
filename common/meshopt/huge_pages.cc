#include "common/meshopt/huge_pages.h"

#include <sys/mman.h>

#include <cstdint>

namespace lightbone::meshopt::internal {
namespace {

constexpr size_t kHugePage = size_t{2} << 20;
constexpr size_t kLarge = size_t{4} << 20;

}  // namespace

void* AllocateLarge(size_t bytes) {
  if (bytes < kLarge) {
    void* p = std::malloc(bytes == 0 ? 1 : bytes);
    if (p == nullptr) throw std::bad_alloc();
    return p;
  }
  const size_t rounded = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  void* p = std::aligned_alloc(kHugePage, rounded);
  if (p == nullptr) throw std::bad_alloc();
#ifdef MADV_HUGEPAGE
  madvise(p, rounded, MADV_HUGEPAGE);  // advice only: failure leaves 4 KiB pages
#endif
  return p;
}

void FreeLarge(void* p, size_t /*bytes*/) noexcept { std::free(p); }

}  // namespace lightbone::meshopt::internal
