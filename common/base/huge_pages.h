// File: huge_pages.h
//
// Transparent huge pages for the large arrays of Lightbone's engines (the edge
// collapser's vertex and face records, the dense RBF matrix, a shard's descriptor array).
// Blocks of 4 MiB and more are 2 MiB aligned and advised to the kernel as huge pages
// (Linux madvise MADV_HUGEPAGE, which takes effect where
// /sys/kernel/mm/transparent_hugepage/enabled is "madvise" or "always"); smaller ones come
// from the heap. Why: arrays touched at random (the collapser works in cost order) miss
// the TLB on nearly every access with 4 KiB pages, and on a virtual machine every first
// touch of a 4 KiB page is a slow fault (0.2 s of CPU to create 53 MB of vertex records
// here; a fresh 45 MB RBF matrix doubled a small fit's time). Elsewhere the advice is a
// no-op and the memory is ordinary.
#ifndef LIGHTBONE_COMMON_BASE_HUGE_PAGES_H_
#define LIGHTBONE_COMMON_BASE_HUGE_PAGES_H_

#include <cstddef>
#include <new>
#include <vector>

namespace lightbone {

// Allocates `bytes` as above; never returns null (throws std::bad_alloc). Free with
// FreeLarge.
void* AllocateLarge(size_t bytes);
void FreeLarge(void* p) noexcept;

// Advises the whole 2 MiB pages inside [p, p + bytes) as huge pages (for memory allocated
// elsewhere, e.g. a std::vector's buffer).
void AdviseHugePages(void* p, size_t bytes) noexcept;

// A std::allocator replacement over AllocateLarge, for std::vector.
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
  void deallocate(T* p, size_t) noexcept { FreeLarge(p); }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const { return true; }
  template <class U>
  bool operator!=(const HugePageAllocator<U>&) const { return false; }
};

template <class T>
using HugePageVector = std::vector<T, HugePageAllocator<T>>;

}  // namespace lightbone

#endif  // LIGHTBONE_COMMON_BASE_HUGE_PAGES_H_
