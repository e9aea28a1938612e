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

}  // namespace lightbone::render

#endif  // LIGHTBONE_COMMON_RENDER_SILHOUETTE_RASTER_H_
