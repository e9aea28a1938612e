// File: huge_pages.h
//
// An allocator for the large arrays of the mesh engines: blocks of 4 MiB and more are
// 2 MiB aligned and advised to the kernel as transparent huge pages (Linux madvise
// MADV_HUGEPAGE, where /sys/kernel/mm/transparent_hugepage/enabled is "madvise"), smaller
// ones come from the heap. The edge collapser touches its vertex and face records in cost
// order, i.e. at random: with 4 KiB pages nearly every touch missed the TLB, and on a
// virtual machine each first touch of a page cost a slow fault (0.2 s of CPU to create
// 53 MB of vertex records for 416 k vertices). Elsewhere the advice is a no-op.
//
// Internal to lightbone_meshopt.
#ifndef LIGHTBONE_COMMON_MESHOPT_HUGE_PAGES_H_
#define LIGHTBONE_COMMON_MESHOPT_HUGE_PAGES_H_

#include <cstddef>
#include <cstdlib>
#include <new>

namespace lightbone::meshopt::internal {

// Allocates `bytes` (see above); never returns null (throws std::bad_alloc).
void* AllocateLarge(size_t bytes);
void FreeLarge(void* p, size_t bytes) noexcept;

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) {}  // NOLINT: rebinding
  T* allocate(size_t n) {
    if (n > static_cast<size_t>(-1) / sizeof(T)) throw std::bad_alloc();
    return static_cast<T*>(AllocateLarge(n * sizeof(T)));
  }
  void deallocate(T* p, size_t n) noexcept { FreeLarge(p, n * sizeof(T)); }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }
  template <class U>
  bool operator!=(const HugePageAllocator<U>&) const { return false; }
};

}  // namespace lightbone::meshopt::internal

#endif  // LIGHTBONE_COMMON_MESHOPT_HUGE_PAGES_H_
