// File: descriptor.h
//
// Extraction of LightField descriptors from meshes and of sketch features from drawings.
#ifndef LIGHTBONE_COMMON_LFD_DESCRIPTOR_H_
#define LIGHTBONE_COMMON_LFD_DESCRIPTOR_H_

#include <cstdint>
#include <string>
#include <vector>

#include "absl/status/statusor.h"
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

struct ExtractOptions {
  SilhouetteRenderer silhouettes = SilhouetteRenderer::kScanConverter;
};

// The LightField descriptor of `mesh` (sec. 2.5): normalized to the unit sphere, rendered
// into 100 silhouettes of 256 x 256, one record per silhouette. InvalidArgument for an
// invalid mesh (mesh::Validate) or one without extent.
absl::StatusOr<DescriptorBytes> ExtractDescriptor(const mesh::TriangleMesh& mesh,
                                                  render::Renderer* renderer,
                                                  const ExtractOptions& options = {});

// Descriptors of a QUERY in `orientations` camera orientations (query_orientations.h):
// element 0 is exactly ExtractDescriptor's result, element o (1 <= o < orientations) the
// same descriptor with every camera direction d replaced by QueryOrientation(o) d. The
// distance of the query to a model is then the smallest ModelDistance over them. Never
// stored: a catalogue keeps element 0 only. InvalidArgument as ExtractDescriptor, and
// for `orientations` outside [1, kMaxQueryOrientations].
absl::StatusOr<std::vector<DescriptorBytes>> ExtractQueryDescriptors(
    const mesh::TriangleMesh& mesh, render::Renderer* renderer, int orientations,
    const ExtractOptions& options = {});

namespace internal {
// The steps of ExtractDescriptor, for tools that process the silhouettes themselves:
// `mesh` normalized into the unit sphere (validated first).
absl::StatusOr<mesh::TriangleMesh> NormalizedForViews(const mesh::TriangleMesh& mesh);
// The kImages silhouettes (kImageSize^2 bytes each, 255 inside) of a normalized mesh for
// the cameras of AllViewDirections() turned by QueryOrientation(orientation).
absl::StatusOr<std::vector<uint8_t>> RenderViews(const mesh::TriangleMesh& normalized,
                                                 render::Renderer* renderer, int orientation,
                                                 const ExtractOptions& options = {});
// One record per silhouette of RenderViews' output (kDescriptorBytes).
DescriptorBytes DescribeViews(const std::vector<uint8_t>& images);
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
