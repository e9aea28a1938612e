// File: silhouette_raster.h
//
// Lightbone's own scan converter for filled orthographic silhouettes, the fast path of
// Renderer::RenderSilhouettes (internal to common/render; use renderer.h).
//
// Why not OSMesa for these: a LightField descriptor needs 100 silhouettes of 256x256 per
// model, and llvmpipe spends ~250 ns of CPU per small triangle (vertex JIT, setup,
// binning, tile threads) even with lighting, depth and blending off: 1.3-1.6 s of CPU
// for a 52k-triangle model. A silhouette needs none of that machinery: project each
// vertex with two dot products, then fill each triangle's pixel centers with integer
// edge functions (8 sub-pixel bits). That costs ~20-40 ns per triangle and view,
// single-threaded, and agrees with OSMesa except on outline pixels (tested).
#ifndef LIGHTBONE_COMMON_RENDER_SILHOUETTE_RASTER_H_
#define LIGHTBONE_COMMON_RENDER_SILHOUETTE_RASTER_H_

#include <cstdint>
#include <vector>

#include "common/mesh/mesh.h"

namespace lightbone::render {

// The image axes for a camera along unit direction `d` (from the object toward the
// camera): `up` is world +Y made perpendicular to d (world +Z when |d.y| > 0.99), and
// right = up x d. Shared by both silhouette paths so they draw the same picture; the
// image for -d is the left-right mirror of the image for d.
void ViewBasis(const mesh::Vec3& d, mesh::Vec3* right, mesh::Vec3* up);

// True when the faces form a closed, consistently oriented surface (possibly with
// several components, self-intersections or degenerate faces): over every pair of
// vertices, the edge i->j is used as often as j->i. Then every line through the
// surface's silhouette crosses it at least once in each direction (the signed crossing
// count of a closed oriented surface is zero), so the triangles facing one way alone
// cover the silhouette, and the other half need not be drawn. O(faces).
bool IsClosedOriented(const mesh::TriangleMesh& mesh);

// Fills `size` x `size` bytes at `image` (row 0 at the top, zero-initialized by the
// caller) with 255 where a pixel center (x + 0.5, y + 0.5) lies inside or on the edge of
// a triangle of `mesh` projected along `d` into the square [-1,1]^2. With
// `one_orientation` (only valid when IsClosedOriented(mesh)), triangles whose projection
// is clockwise on screen are skipped. Vertices far outside the view (beyond 8x its size)
// are clamped. Precondition: the mesh is valid. `scratch` is reused between calls.
void RasterizeSilhouette(const mesh::TriangleMesh& mesh, const mesh::Vec3& d, int size,
                         bool one_orientation, uint8_t* image,
                         std::vector<int32_t>* scratch);

// The same for `count` directions at once into `images[0..count)`: one pass over the
// faces draws each triangle in every view, which shares the index and vertex loads.
void RasterizeSilhouettes(const mesh::TriangleMesh& mesh, const mesh::Vec3* dirs, int count,
                          int size, bool one_orientation, uint8_t* const* images,
                          std::vector<int32_t>* scratch);

// Which triangles of a closed, consistently oriented mesh a pass draws (IsClosedOriented).
// "Normal" is the face's normal by the right-hand rule of its vertex order.
enum class Cull {
  kNone,          // all of them (any mesh)
  kFacingCamera,  // skip faces whose normal points toward the camera (RasterizeSilhouettes'
                  // one_orientation): keeps the back faces of an outward-oriented mesh
  kFacingAway,    // skip faces whose normal points away from the camera: keeps the front
                  // faces of an outward-oriented mesh
};

// The silhouettes of RasterizeSilhouettes and, in the same pass over the faces, a depth
// buffer per view: `depths[v]` (size x size, zero-initialized by the caller) gets, at each
// pixel the silhouette covers, the largest depth (p.d + 1) / 2 of the drawn triangles
// there, interpolated linearly at the pixel center on the triangle's fixed-point screen
// corners (1 at the near side of the unit sphere, 0 at the far side), stored as the bit
// pattern of the float (for non-negative floats the int32 order is the float order).
// Pixels no drawn triangle covers keep 0. The nearest surface of a closed mesh is one of
// its front faces, so a closed outward-oriented mesh needs only those
// (Cull::kFacingAway); an inward-oriented one Cull::kFacingCamera.
// boxes[4 v .. 4 v + 3] gets {x0, x1, y0, y1}, inclusive pixel bounds of everything drawn
// in view v (x0 > x1 when nothing was), so the caller reads and clears only that box.
// depths == nullptr: the silhouettes alone, with the given culling (boxes not written).
void RasterizeSilhouettesWithDepth(const mesh::TriangleMesh& mesh, const mesh::Vec3* dirs,
                                   int count, int size, Cull cull, uint8_t* const* images,
                                   int32_t* const* depths, std::vector<int32_t>* scratch,
                                   int* boxes);

// Six times the signed volume enclosed by the faces (positive when a closed mesh is
// oriented outward, its faces counter-clockwise seen from outside).
double SignedVolume6(const mesh::TriangleMesh& mesh);

}  // namespace lightbone::render

#endif  // LIGHTBONE_COMMON_RENDER_SILHOUETTE_RASTER_H_
