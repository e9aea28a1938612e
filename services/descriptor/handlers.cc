#include "services/descriptor/handlers.h"

#include <algorithm>
#include <chrono>
#include <string>
#include <vector>

#include "absl/strings/str_cat.h"
#include "common/lfd/descriptor.h"
#include "common/lfd/layout.h"
#include "common/mesh/mesh_io.h"
#include "common/mesh/roughness.h"
#include "common/render/renderer.h"
#include "common/service/status_macros.h"

namespace lightbone::descriptor {
namespace {

// How a mesh is named in messages: its file name, else "(unnamed)".
std::string MeshName(const v1::MeshFile& mesh) {
  return mesh.filename().empty() ? std::string("(unnamed)") : mesh.filename();
}

// Prefixes a library error with the mesh it concerns, keeping its code.
absl::Status AboutMesh(const v1::MeshFile& mesh, const absl::Status& status) {
  if (status.ok()) return status;
  const std::string quoted = absl::StrCat("'", MeshName(mesh), "'");
  if (std::string(status.message()).find(quoted) != std::string::npos) return status;
  return absl::Status(status.code(),
                      absl::StrCat("mesh '", MeshName(mesh), "': ", std::string(status.message())));
}

absl::Status ValidateMeshFile(const v1::MeshFile& mesh) {
  if (mesh.filename().size() > kMaxFilenameChars) {
    return absl::InvalidArgumentError(absl::StrCat("mesh filename has ", mesh.filename().size(),
                                                   " characters; at most ", kMaxFilenameChars));
  }
  if (mesh.data().empty()) {
    return absl::InvalidArgumentError(absl::StrCat("mesh '", MeshName(mesh), "' has no data"));
  }
  return absl::OkStatus();
}

absl::StatusOr<int> ThumbnailSize(uint32_t requested) {
  const uint32_t size = requested == 0 ? kDefaultThumbnailSize : requested;
  if (size < kMinThumbnailSize || size > kMaxThumbnailSize) {
    return absl::InvalidArgumentError(absl::StrCat("thumbnail size ", size, " outside [",
                                                   kMinThumbnailSize, ", ", kMaxThumbnailSize,
                                                   "]"));
  }
  return static_cast<int>(size);
}

absl::StatusOr<mesh::TriangleMesh> LoadMesh(const v1::MeshFile& file) {
  LB_RETURN_IF_ERROR(ValidateMeshFile(file));
  auto loaded = mesh::LoadMeshFromMemory(file.data(), file.filename());
  if (!loaded.ok()) return AboutMesh(file, loaded.status());
  return std::move(loaded).value();
}

}  // namespace

absl::Status HandleExtract(const v1::ExtractRequest& request, v1::ExtractResponse* response,
                           const lfd::ExtractOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  int thumbnail_size = 0;
  if (request.want_thumbnail()) {
    LB_ASSIGN_OR_RETURN(thumbnail_size, ThumbnailSize(request.thumbnail_size()));
  }
  const uint32_t orientations = std::max<uint32_t>(1, request.query_orientations());
  if (orientations > static_cast<uint32_t>(lfd::kMaxQueryOrientations)) {
    return absl::InvalidArgumentError(absl::StrCat("query_orientations ", orientations,
                                                   " is too large; at most ",
                                                   lfd::kMaxQueryOrientations));
  }
  if (request.query_erosion() > static_cast<uint32_t>(lfd::kMaxQueryErosion)) {
    return absl::InvalidArgumentError(absl::StrCat("query_erosion ", request.query_erosion(),
                                                   " pixels is too large; at most ",
                                                   lfd::kMaxQueryErosion));
  }
  const float min_fold = request.query_erosion_min_fold_degrees();
  if (!(min_fold >= 0 && min_fold <= 180)) {
    return absl::InvalidArgumentError(absl::StrCat("query_erosion_min_fold_degrees ", min_fold,
                                                   " is outside [0, 180]"));
  }
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh mesh, LoadMesh(request.mesh()));
  LB_ASSIGN_OR_RETURN(render::Renderer * renderer, render::ThreadRenderer());
  // The roughness is measured when it decides something (queries with erosion asked,
  // gated), and of a valid mesh only (ExtractQueryDescriptors validates first).
  const bool gated = request.query_erosion() > 0 && min_fold > 0;
  const double fold =
      gated && mesh::Validate(mesh).ok() ? mesh::MeasureRoughness(mesh).p25_degrees : 0;
  const bool erode = request.query_erosion() > 0 && (min_fold == 0 || fold > min_fold);
  auto all = lfd::ExtractQueryDescriptors(mesh, renderer, static_cast<int>(orientations), options,
                                          erode ? static_cast<int>(request.query_erosion()) : 0);
  if (!all.ok()) return AboutMesh(request.mesh(), all.status());
  for (const lfd::DescriptorBytes& d : *all) {
    if (d.size() != lfd::kDescriptorBytes) {
      return absl::InternalError(absl::StrCat("descriptor has ", d.size(), " bytes, expected ",
                                              lfd::kDescriptorBytes));
    }
  }
  const lfd::DescriptorBytes& stored = all->front();
  if (request.want_thumbnail()) {
    auto png = renderer->RenderThumbnailPng(mesh, thumbnail_size);
    if (!png.ok()) return AboutMesh(request.mesh(), png.status());
    response->set_thumbnail_png(std::move(png).value());
  }
  response->mutable_lfd()->set_data(stored.data(), stored.size());
  response->mutable_lfd()->set_version(lfd::kDescriptorVersion);
  response->set_fold_degrees(static_cast<float>(fold));
  response->set_eroded(erode);
  for (size_t o = 1; o < all->size(); ++o) {
    v1::LightFieldDescriptor* extra = response->add_extra_lfd();
    extra->set_data((*all)[o].data(), (*all)[o].size());
    extra->set_version(lfd::kDescriptorVersion);
  }
  response->set_vertex_count(mesh.VertexCount());
  response->set_face_count(mesh.FaceCount());
  response->set_extract_ms(
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start)
          .count());
  return absl::OkStatus();
}

absl::Status HandleExtractSketch(const v1::ExtractSketchRequest& request,
                                 v1::ExtractSketchResponse* response) {
  const int count = request.images_size();
  if (count < 1 || count > kMaxSketchImages) {
    return absl::InvalidArgumentError(
        absl::StrCat("a sketch query needs 1 to ", kMaxSketchImages, " images, got ", count));
  }
  std::vector<std::string> images;
  images.reserve(count);
  for (int i = 0; i < count; ++i) {
    const std::string& image = request.images(i);
    if (image.empty()) {
      return absl::InvalidArgumentError(absl::StrCat("sketch image ", i, " is empty"));
    }
    if (image.size() > kMaxSketchImageBytes) {
      return absl::InvalidArgumentError(absl::StrCat("sketch image ", i, " has ", image.size(),
                                                     " bytes; at most ", kMaxSketchImageBytes));
    }
    images.push_back(image);
  }
  LB_ASSIGN_OR_RETURN(std::vector<uint8_t> records, lfd::ExtractSketch(images));
  if (records.size() != size_t(count) * lfd::kImageStride) {
    return absl::InternalError(absl::StrCat("sketch features have ", records.size(),
                                            " bytes for ", count, " images"));
  }
  v1::SketchDescriptor* sketch = response->mutable_sketch();
  sketch->set_data(records.data(), records.size());
  sketch->set_image_count(count);
  sketch->set_version(lfd::kDescriptorVersion);
  return absl::OkStatus();
}

absl::Status HandleThumbnail(const v1::ThumbnailRequest& request,
                             v1::ThumbnailResponse* response) {
  LB_ASSIGN_OR_RETURN(int size, ThumbnailSize(request.size()));
  LB_ASSIGN_OR_RETURN(mesh::TriangleMesh mesh, LoadMesh(request.mesh()));
  LB_ASSIGN_OR_RETURN(render::Renderer * renderer, render::ThreadRenderer());
  auto png = renderer->RenderThumbnailPng(mesh, size);
  if (!png.ok()) return AboutMesh(request.mesh(), png.status());
  response->set_png(std::move(png).value());
  return absl::OkStatus();
}

}  // namespace lightbone::descriptor
