// File: handlers.h
//
// The descriptor service's request handlers, free of any server: each validates its
// request, calls common/mesh, common/render and common/lfd, and fills the reply. They run
// on the calling thread and use that thread's OSMesa renderer (render::ThreadRenderer), so
// the service calls them from its small worker pool only. Tested without a server.
#ifndef LIGHTBONE_SERVICES_DESCRIPTOR_HANDLERS_H_
#define LIGHTBONE_SERVICES_DESCRIPTOR_HANDLERS_H_

#include <cstddef>
#include <cstdint>

#include "absl/status/status.h"
#include "common/lfd/descriptor.h"
#include "lightbone/v1/descriptor.pb.h"

namespace lightbone::descriptor {

inline constexpr size_t kMaxFilenameChars = 1024;
inline constexpr uint32_t kDefaultThumbnailSize = 128;
inline constexpr uint32_t kMinThumbnailSize = 16;
inline constexpr uint32_t kMaxThumbnailSize = 1024;
inline constexpr int kMaxSketchImages = 16;
inline constexpr size_t kMaxSketchImageBytes = size_t{16} << 20;

// Loads the mesh, computes its LightField descriptor and, when asked, a thumbnail; fills
// the mesh counts and the wall time. InvalidArgument names the problem (empty data, file
// name too long, thumbnail size out of range, unparsable or degenerate mesh);
// ResourceExhausted for meshes over the loader's limits.
// request.query_orientations N > 1 (at most lfd::kMaxQueryOrientations, else
// InvalidArgument) also fills extra_lfd with the N - 1 descriptors of
// lfd::ExtractQueryDescriptors (lfd stays exactly the stored descriptor).
// `options` picks the silhouette rasterizer (the service's --silhouette_renderer flag).
absl::Status HandleExtract(const v1::ExtractRequest& request, v1::ExtractResponse* response,
                           const lfd::ExtractOptions& options = {});

// Features of 1..kMaxSketchImages drawings, each at most kMaxSketchImageBytes.
absl::Status HandleExtractSketch(const v1::ExtractSketchRequest& request,
                                 v1::ExtractSketchResponse* response);

// A shaded PNG thumbnail of the mesh (size 0 means kDefaultThumbnailSize).
absl::Status HandleThumbnail(const v1::ThumbnailRequest& request,
                             v1::ThumbnailResponse* response);

}  // namespace lightbone::descriptor

#endif  // LIGHTBONE_SERVICES_DESCRIPTOR_HANDLERS_H_
