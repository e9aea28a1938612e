// File: descriptor.h
//
// Extraction of LightField descriptors from meshes and of sketch features from drawings.
#ifndef LIGHTBONE_COMMON_LFD_DESCRIPTOR_H_
#define LIGHTBONE_COMMON_LFD_DESCRIPTOR_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
#include "common/lfd/features.h"
#include "common/lfd/layout.h"
#include "common/lfd/query_orientations.h"
#include "common/mesh/mesh.h"
#include "common/render/renderer.h"

namespace lightbone::lfd {

// kDescriptorBytes bytes, layout in layout.h.
using DescriptorBytes = std::vector<uint8_t>;

// Which rasterizer draws the 100 silhouettes. Both give the same images up to pixels whose
// centers lie exactly on a projected edge (tested), and the same retrieval figures
// (BENCHMARKS.md); the scan converter costs 6-10x less CPU than OSMesa's llvmpipe.
enum class SilhouetteRenderer {
  kScanConverter,  // Renderer::RenderSilhouettes, Lightbone's own
  kOsMesa,         // Renderer::RenderSilhouettesOsMesa, the paper's OpenGL route
};

// The frame the light fields' camera systems are placed in.
enum class ViewFrame {
  // The model's own coordinates (the paper): a rotated copy of a model is seen from other
  // directions, up to the ~7.6 degrees (mean) between a random rotation and the nearest
  // of the 6,000 alignments matched.
  kModel,
  // All 10 light fields in the area-weighted principal axes of the surface
  // (common/mesh/principal_frame.h), largest variance on x, then y, z: three 2-fold axes of the
  // dodecahedron of cameras.cc, so the sign ambiguities of the axes are half-turns among
  // the 60 rotations matched, and light field 0 of a rotated copy sees the model from the
  // same directions as the original's. Where two variances are nearly equal the frame
  // turns freely about the third axis and the 10 x 60 alignments search as in kModel.
  kPrincipalAxes,
  // Light field 0 in the principal axes (as kPrincipalAxes), light fields 1-9 in the
  // model's own coordinates (as kModel): rotated copies get light field 0's exact
  // alignment, while models that their authors gave a common pose (upright, facing
  // alike) keep the exact identity alignment of the nine others.
  kPrincipalFirst,
};

// Parses "model" / "pca" / "pca0" (flag values); InvalidArgument otherwise.
absl::StatusOr<ViewFrame> ParseViewFrame(const std::string& name);

struct ExtractOptions {
  SilhouetteRenderer silhouettes = SilhouetteRenderer::kScanConverter;
  // Descriptors stored under kDescriptorVersion use the default; the other frames are for
  // studies (lightbone-lfd-robust --frame) and must not be mixed with stored ones. The
  // default because it wins (BENCHMARKS.md "Robustness"): a rotated copy finds its
  // original first in 99.6 % of the dev queries (88.1 % in kModel) at the same clean
  // DCG; kPrincipalAxes loses the unrotated noisy and decimated queries' exact alignment.
  ViewFrame frame = ViewFrame::kPrincipalFirst;
  // Study only (lightbone-lfd-robust --query-scale): the normalized mesh is scaled by this
  // factor (<= 1) before rendering, i.e. its silhouettes drawn at a lower resolution.
  double view_scale = 1.0;
};

// The LightField descriptor of `mesh` (sec. 2.5): turned into options.frame, normalized to
// the unit sphere, rendered into 100 silhouettes of 256 x 256, one record per silhouette
// with the depth statistics of the same view (depth.h).
// InvalidArgument for an invalid mesh (mesh::Validate) or one without extent.
absl::StatusOr<DescriptorBytes> ExtractDescriptor(const mesh::TriangleMesh& mesh,
                                                  render::Renderer* renderer,
                                                  const ExtractOptions& options = {});

// Descriptors of a QUERY in `orientations` camera orientations (query_orientations.h):
// element 0 is exactly ExtractDescriptor's result, element o (1 <= o < orientations) the
// same descriptor with every camera direction d replaced by QueryOrientation(o) d. The
// distance of the query to a model is then the smallest ModelDistance over them. Never
// stored: a catalogue keeps element 0 only. With `erosion` > 0 one more element follows:
// orientation 0's silhouettes eroded by that many pixels before the features
// (FeatureOptions::erosion; the same renders, no second pass), which takes back part of
// the thickening that vertex noise gives a query's silhouettes (BENCHMARKS.md
// "Robustness"). InvalidArgument as ExtractDescriptor, for `orientations` outside
// [1, kMaxQueryOrientations] and `erosion` outside [0, kMaxQueryErosion].
inline constexpr int kMaxQueryErosion = 16;
absl::StatusOr<std::vector<DescriptorBytes>> ExtractQueryDescriptors(
    const mesh::TriangleMesh& mesh, render::Renderer* renderer, int orientations,
    const ExtractOptions& options = {}, int erosion = 0);

namespace internal {
// The steps of ExtractDescriptor, for tools that process the silhouettes themselves:
// `mesh` (validated first) turned into `frame` (kPrincipalFirst: the principal axes) and
// normalized into the unit sphere.
absl::StatusOr<mesh::TriangleMesh> NormalizedForViews(const mesh::TriangleMesh& mesh,
                                                      ViewFrame frame);
// The kImages silhouettes (kImageSize^2 bytes each, 255 inside) of a normalized mesh for
// the cameras of AllViewDirections() turned by QueryOrientation(orientation), all light
// fields in the one frame of `normalized` (options.frame is not looked at). With `depth`,
// also the views' depth statistics from the same rasterization pass (2 * kImages floats,
// {mean, sd} per image: render::Renderer::RenderSilhouettes).
absl::StatusOr<std::vector<uint8_t>> RenderViews(const mesh::TriangleMesh& normalized,
                                                 render::Renderer* renderer, int orientation,
                                                 const ExtractOptions& options = {},
                                                 std::vector<float>* depth = nullptr);
// The kImages silhouettes ExtractDescriptor describes: `mesh` (validated first) put into
// each light field's frame of options.frame, normalized, and rendered as RenderViews;
// with `depth`, also the depth statistics of the same views (as RenderViews).
absl::StatusOr<std::vector<uint8_t>> RenderModelViews(const mesh::TriangleMesh& mesh,
                                                      render::Renderer* renderer,
                                                      int orientation,
                                                      const ExtractOptions& options = {},
                                                      std::vector<float>* depth = nullptr);
// One record per silhouette of RenderViews' output (kDescriptorBytes), with the depth
// bytes of `depth` (RenderModelViews) or zero without it; `features` other than the
// default are for studies only (features.h).
DescriptorBytes DescribeViews(const std::vector<uint8_t>& images,
                              const FeatureOptions& features = {},
                              const std::vector<float>* depth = nullptr);
// The view directions of light fields [first, last) of AllViewDirections(), turned by
// QueryOrientation(orientation) (orientation 0: as stored).
std::vector<mesh::Vec3> ViewDirections(int orientation, int first, int last);
}  // namespace internal

// Parses "raster" / "osmesa" (flag values); InvalidArgument otherwise.
absl::StatusOr<SilhouetteRenderer> ParseSilhouetteRenderer(const std::string& name);

// Features of 2D drawings for sketch queries (sec. 3.3): each image (PNG, JPEG or BMP, at
// most 4096 x 4096, checked on the header before decoding) is binarized (Otsu; the paper
// is the tone of the image border when nearly all of it has one tone, else the majority
// tone; the other tone is the drawing), outlines are filled, the shape is cropped and
// scaled into a 256 x 256 silhouette with a 5% margin, and described like a rendered
// one. One record per image. InvalidArgument for undecodable, unsupported, oversized or
// blank images (the message names the image's index).
absl::StatusOr<std::vector<uint8_t>> ExtractSketch(const std::vector<std::string>& images);

// The silhouette a drawing becomes (exposed for tests and the CLI's debugging output):
// kImageSize x kImageSize, 255 inside.
absl::StatusOr<std::vector<uint8_t>> SketchToSilhouette(const std::string& image_bytes);

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_DESCRIPTOR_H_
