// File: dcg_voronoi.cc
//
// Inner Voronoi poles of surface samples (section 4.1) from CGAL's 3D Delaunay
// triangulation: the Voronoi vertices are the circumcentres of the Delaunay cells.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <memory>
#include <utility>
#include <vector>

#include <Eigen/Geometry>

#include <CGAL/Delaunay_triangulation_3.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_vertex_base_with_info_3.h>

#include "common/base/huge_pages.h"
#include "common/skeleton/dcg_internal.h"

namespace lightbone::skeleton::dcg_internal {
namespace {

using K = CGAL::Exact_predicates_inexact_constructions_kernel;

// The triangulation's cells (~7 per sample, ~80 bytes each) and vertices come from a
// bump arena of huge pages. Why: CGAL's containers take their blocks from the heap, which
// hands them back to the kernel when the triangulation dies, so every triangulation
// first-touches its ~3 MB again, 4 KiB at a time; on a virtual machine those ~700 faults
// cost about a quarter of a 6,000-sample triangulation (measured: 42 -> 31 ms CPU for
// eight's samples when the heap keeps its memory). A 2 MiB page faults once.
class CellArena {
 public:
  CellArena() = default;
  CellArena(const CellArena&) = delete;
  CellArena& operator=(const CellArena&) = delete;
  ~CellArena() {
    for (const Chunk& c : chunks_) FreeLarge(c.begin);
  }
  void* Allocate(size_t bytes) {
    bytes = (bytes + 63) & ~size_t{63};
    if (chunks_.empty() || bytes > left_) {
      const size_t size = std::max(kChunkBytes, bytes);
      char* begin = static_cast<char*>(AllocateLarge(size));
      chunks_.push_back({begin, size});
      next_ = begin;
      left_ = size;
    }
    void* p = next_;
    next_ += bytes;
    left_ -= bytes;
    return p;
  }
  bool Owns(const void* p) const {
    const char* q = static_cast<const char*>(p);
    for (const Chunk& c : chunks_) {
      if (q >= c.begin && q < c.begin + c.size) return true;
    }
    return false;
  }

 private:
  // AllocateLarge gives 2 MiB-aligned huge pages from 4 MiB up.
  static constexpr size_t kChunkBytes = size_t{4} << 20;
  struct Chunk {
    char* begin;
    size_t size;
  };
  std::vector<Chunk> chunks_;
  char* next_ = nullptr;
  size_t left_ = 0;
};

// The arena of the triangulation being built on this thread (null: plain heap). CGAL's
// container default-constructs its allocator, so the arena cannot be passed in.
thread_local CellArena* tls_cell_arena = nullptr;

// Sets the thread's arena for one scope; the triangulation must die inside it.
class CellArenaScope {
 public:
  explicit CellArenaScope(CellArena* arena) : previous_(tls_cell_arena) {
    tls_cell_arena = arena;
  }
  ~CellArenaScope() { tls_cell_arena = previous_; }

 private:
  CellArena* previous_;
};

// From the thread's arena while one is set (the memory goes with the arena), else from
// the heap.
template <class T>
class ArenaAllocator {
 public:
  using value_type = T;
  using size_type = size_t;
  using difference_type = ptrdiff_t;
  using propagate_on_container_move_assignment = std::true_type;
  using is_always_equal = std::true_type;

  T* allocate(size_t n) {
    if (n > max_size()) throw std::bad_alloc();
    if (tls_cell_arena != nullptr) {
      return static_cast<T*>(tls_cell_arena->Allocate(n * sizeof(T)));
    }
    return static_cast<T*>(::operator new(n * sizeof(T)));
  }
  void deallocate(T* p, size_t) noexcept {
    if (tls_cell_arena != nullptr && tls_cell_arena->Owns(p)) return;  // freed with it
    ::operator delete(p);
  }
  // libstdc++'s allocator_traits of std::allocator call these directly.
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
  template <class U>
  void destroy(U* p) {
    p->~U();
  }
  size_t max_size() const noexcept { return static_cast<size_t>(-1) / sizeof(T); }
};

// The Delaunay cell and vertex bases under types of this file, so that the allocators
// of their containers (std::allocator of the cell and of the vertex, below) can be
// Lightbone's.
template <class GT, class Cb = CGAL::Delaunay_triangulation_cell_base_3<GT>>
class PoleCell : public Cb {
 public:
  template <class Tds2>
  struct Rebind_TDS {
    using Cb2 = typename Cb::template Rebind_TDS<Tds2>::Other;
    using Other = PoleCell<GT, Cb2>;
  };
  using Cb::Cb;
};

template <class GT, class Vb = CGAL::Triangulation_vertex_base_with_info_3<int, GT>>
class PoleVertex : public Vb {
 public:
  template <class Tds2>
  struct Rebind_TDS {
    using Vb2 = typename Vb::template Rebind_TDS<Tds2>::Other;
    using Other = PoleVertex<GT, Vb2>;
  };
  using Vb::Vb;
};

}  // namespace
}  // namespace lightbone::skeleton::dcg_internal

// Specializations for types of this file only.
#define LIGHTBONE_DCG_ARENA_ALLOCATOR(TYPE)                                            \
  template <class GT, class Base>                                                      \
  class std::allocator<lightbone::skeleton::dcg_internal::TYPE<GT, Base>>              \
      : public lightbone::skeleton::dcg_internal::ArenaAllocator<                      \
            lightbone::skeleton::dcg_internal::TYPE<GT, Base>> {                       \
   public:                                                                             \
    allocator() noexcept = default;                                                    \
    allocator(const allocator&) noexcept = default;                                    \
    template <class U>                                                                 \
    allocator(const std::allocator<U>&) noexcept {} /* NOLINT: rebinding */            \
    template <class U>                                                                 \
    bool operator==(const std::allocator<U>&) const noexcept {                         \
      return true;                                                                     \
    }                                                                                  \
    template <class U>                                                                 \
    bool operator!=(const std::allocator<U>&) const noexcept {                         \
      return false;                                                                    \
    }                                                                                  \
  }
LIGHTBONE_DCG_ARENA_ALLOCATOR(PoleCell);
LIGHTBONE_DCG_ARENA_ALLOCATOR(PoleVertex);
#undef LIGHTBONE_DCG_ARENA_ALLOCATOR

namespace lightbone::skeleton::dcg_internal {
namespace {

using Tds = CGAL::Triangulation_data_structure_3<PoleVertex<K>, PoleCell<K>>;
using Delaunay = CGAL::Delaunay_triangulation_3<K, Tds>;

// Circumcentre of a tetrahedron in plain doubles (false when degenerate).
bool Circumcentre(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c,
                  const Eigen::Vector3d& d, Eigen::Vector3d* out) {
  const Eigen::Vector3d ba = b - a, ca = c - a, da = d - a;
  const double det = 2.0 * ba.dot(ca.cross(da));
  const double scale = ba.norm() * ca.norm() * da.norm();
  if (!(std::abs(det) > 1e-12 * scale)) return false;
  *out = a + (ba.squaredNorm() * ca.cross(da) + ca.squaredNorm() * da.cross(ba) +
              da.squaredNorm() * ba.cross(ca)) /
                 det;
  return out->allFinite();
}

}  // namespace

std::vector<Eigen::Vector3d> SphereDirections(int count) {
  std::vector<Eigen::Vector3d> dirs(count);
  const double golden = M_PI * (3.0 - std::sqrt(5.0));
  for (int i = 0; i < count; ++i) {
    const double z = 1.0 - (2.0 * i + 1.0) / count;
    const double r = std::sqrt(std::max(0.0, 1.0 - z * z));
    const double phi = golden * i;
    dirs[i] = Eigen::Vector3d(r * std::cos(phi), r * std::sin(phi), z);
  }
  return dirs;
}

absl::StatusOr<std::vector<PoleCandidate>> InnerPoles(
    const std::vector<Eigen::Vector3d>& samples, const std::vector<Eigen::Vector3d>& normals) {
  std::vector<std::pair<K::Point_3, int>> points;
  points.reserve(samples.size());
  for (size_t i = 0; i < samples.size(); ++i) {
    points.emplace_back(K::Point_3(samples[i].x(), samples[i].y(), samples[i].z()),
                        static_cast<int>(i));
  }
  CellArena arena;
  CellArenaScope arena_scope(&arena);
  Delaunay dt(points.begin(), points.end());
  if (dt.dimension() < 3) {
    return absl::InvalidArgumentError("surface samples are coplanar: the shape has no interior");
  }
  // Per sample: the farthest inner circumcentre among its incident cells (pass 1, by
  // the cells' iteration ordinal); then the cells still some sample's pole become
  // candidates (pass 2, same order and same arithmetic): the separation angle is only
  // worked out for those, a few per sample instead of one per improving cell.
  const size_t n = samples.size();
  std::vector<double> best(n, -1.0);
  std::vector<int> best_cell(n, -1);
  // A vertex's point is its sample (the same doubles), read from the vertex already
  // visited rather than from the sample array at random.
  auto cell_points = [&](Delaunay::Finite_cells_iterator c, int id[4], Eigen::Vector3d p[4]) {
    for (int k = 0; k < 4; ++k) {
      const Delaunay::Vertex_handle v = c->vertex(k);
      id[k] = v->info();
      const K::Point_3& q = v->point();
      p[k] = Eigen::Vector3d(q.x(), q.y(), q.z());
    }
  };
  int ordinal = 0;
  for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c, ++ordinal) {
    int id[4];
    Eigen::Vector3d p[4];
    cell_points(c, id, p);
    Eigen::Vector3d centre;
    if (!Circumcentre(p[0], p[1], p[2], p[3], &centre)) continue;
    const double radius = (centre - p[0]).norm();
    for (int k = 0; k < 4; ++k) {
      if ((centre - p[k]).dot(normals[id[k]]) >= 0) continue;  // outer side
      if (radius <= best[id[k]]) continue;
      best[id[k]] = radius;
      best_cell[id[k]] = ordinal;
    }
  }
  // A kept cell's sample: the last sample whose pole it is.
  std::vector<int> sample_of(ordinal, -1);
  size_t kept = 0;
  for (size_t i = 0; i < n; ++i) {
    if (best_cell[i] < 0) continue;
    kept += sample_of[best_cell[i]] < 0;
    sample_of[best_cell[i]] = static_cast<int>(i);
  }
  std::vector<PoleCandidate> out;
  out.reserve(kept);
  ordinal = 0;
  for (auto c = dt.finite_cells_begin(); c != dt.finite_cells_end(); ++c, ++ordinal) {
    if (sample_of[ordinal] < 0) continue;
    int id[4];
    Eigen::Vector3d p[4];
    cell_points(c, id, p);
    PoleCandidate pc;
    Circumcentre(p[0], p[1], p[2], p[3], &pc.centre);  // succeeded in pass 1
    pc.delaunay_radius = (pc.centre - p[0]).norm();
    // The largest angle is the one of the smallest cosine (acos is decreasing).
    Eigen::Vector3d u[4];
    for (int a = 0; a < 4; ++a) u[a] = (p[a] - pc.centre).normalized();
    double min_cos = 1;
    for (int a = 0; a < 4; ++a) {
      for (int b = a + 1; b < 4; ++b) min_cos = std::min(min_cos, u[a].dot(u[b]));
    }
    pc.separation_deg = std::acos(std::clamp(min_cos, -1.0, 1.0)) * 180.0 / M_PI;
    pc.sample = sample_of[ordinal];
    out.push_back(pc);
  }
  return out;
}

}  // namespace lightbone::skeleton::dcg_internal
