// File: renderer.h
//
// Offscreen rendering with OSMesa (Mesa's software GL, no display needed): the filled
// silhouettes the LightField descriptor is made of, and shaded thumbnails for people.
// A Renderer owns one OSMesa context and is not thread-safe: use one per thread
// (ThreadRenderer() gives each thread its own).
#ifndef LIGHTBONE_COMMON_RENDER_RENDERER_H_
#define LIGHTBONE_COMMON_RENDER_RENDERER_H_

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::render {

class Renderer {
 public:
  // Unavailable when OSMesa cannot create a context.
  static absl::StatusOr<std::unique_ptr<Renderer>> Create();
  ~Renderer();
  Renderer(const Renderer&) = delete;
  Renderer& operator=(const Renderer&) = delete;

  // Filled silhouettes (lights off, no depth test: every covered pixel is inside) of
  // `mesh`, which must lie in the unit sphere (mesh::NormalizeToUnitSphere), seen by an
  // orthographic camera along each of `view_dirs` (unit vectors pointing from the object
  // toward the camera) with view volume [-1,1]^3. `out` gets view_dirs.size() images of
  // size x size bytes, row-major, row 0 at the top, 255 inside and 0 outside.
  // Degenerate meshes (holes, flipped, intersecting or overlapping faces) render fine.
  // Image axes: up is world +Y made perpendicular to the view direction (world +Z when
  // the direction is within ~8 degrees of +-Y), right = up x direction; so the image for
  // -d is the left-right mirror of the image for d. A pixel is inside when its center is
  // inside or on the edge of a projected triangle. Drawn by Lightbone's own scan
  // converter (common/render/silhouette_raster.h: 6-10x less CPU than llvmpipe).
  // InvalidArgument for size outside [8, 2048], a zero or non-finite direction or an
  // invalid mesh; ResourceExhausted when the images would exceed 1 GiB.
  // With `depth_stats`, the same pass also keeps a depth buffer per view (the nearest
  // surface, depth (p.d + 1) / 2: 1 at the near side of the unit sphere, 0 at the far
  // side, linear over each triangle) and returns 2 * view_dirs.size() floats, the mean and
  // standard deviation of depth over each image's covered pixels ({0, 0} for an empty
  // image): the depth statistics of LightField descriptor version 3.
  absl::Status RenderSilhouettes(const mesh::TriangleMesh& mesh,
                                 const std::vector<mesh::Vec3>& view_dirs, int size,
                                 std::vector<uint8_t>* out,
                                 std::vector<float>* depth_stats = nullptr);

  // The same images drawn by OSMesa (lights, depth test and blending off; the views
  // tiled into one framebuffer). The reference RenderSilhouettes is tested against;
  // pixels whose centers lie exactly on an edge may differ.
  absl::Status RenderSilhouettesOsMesa(const mesh::TriangleMesh& mesh,
                                       const std::vector<mesh::Vec3>& view_dirs, int size,
                                       std::vector<uint8_t>* out);

  // A grey, two-light shaded view of `mesh` (any position and scale: it is framed
  // automatically) from a 3/4 view above, on a white background, as PNG bytes.
  // InvalidArgument for size outside [16, 1024].
  absl::StatusOr<std::string> RenderThumbnailPng(const mesh::TriangleMesh& mesh, int size);

 private:
  struct Impl;
  explicit Renderer(std::unique_ptr<Impl> impl);
  std::unique_ptr<Impl> impl_;
};

// The calling thread's renderer, created on first use and kept for the thread's life.
absl::StatusOr<Renderer*> ThreadRenderer();

}  // namespace lightbone::render

#endif  // LIGHTBONE_COMMON_RENDER_RENDERER_H_
