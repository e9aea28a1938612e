// File: descriptor.cc
//
// LightField descriptor extraction (Chen et al. 2003, sec. 2.5): turn the model into its
// principal axes (by default), normalize it into the unit sphere, render the 100 silhouettes of the 10 light fields (cameras.h), and
// describe each (features.h). Sketch queries (sec. 3.3): a drawing is binarized, its
// outlines filled, and it is cropped and scaled into a silhouette like a rendered one.
#include "common/lfd/descriptor.h"

#include <algorithm>
#include <cmath>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "absl/strings/str_cat.h"
#include "common/lfd/cameras.h"
#include "common/lfd/depth.h"
#include "common/lfd/features.h"
#include "common/mesh/principal_frame.h"

namespace lightbone::lfd {
namespace {

// Decoded drawings larger than this are refused (decompression bombs): the header is
// checked before any pixel is decoded.
constexpr int kMaxSketchEdge = 4096;
// Fraction of the canvas kept free on each side when a drawing is scaled into it.
constexpr double kSketchMargin = 0.05;

uint32_t BigEndian(const std::string& b, size_t at, int bytes) {
  uint32_t v = 0;
  for (int i = 0; i < bytes; ++i) v = (v << 8) | static_cast<uint8_t>(b[at + i]);
  return v;
}

uint32_t LittleEndian32(const std::string& b, size_t at) {
  uint32_t v = 0;
  for (int i = 3; i >= 0; --i) v = (v << 8) | static_cast<uint8_t>(b[at + i]);
  return v;
}

// Reads the pixel size from the header of a PNG, JPEG or BMP file without decoding it,
// so that oversized images are refused before any allocation.
absl::Status ImageHeaderSize(const std::string& b, int* width, int* height) {
  static const char kPng[8] = {'\x89', 'P', 'N', 'G', '\r', '\n', '\x1a', '\n'};
  if (b.size() >= 24 && std::equal(kPng, kPng + 8, b.begin())) {
    const uint32_t w = BigEndian(b, 16, 4), h = BigEndian(b, 20, 4);
    *width = static_cast<int>(std::min<uint32_t>(w, 1u << 30));
    *height = static_cast<int>(std::min<uint32_t>(h, 1u << 30));
    return absl::OkStatus();
  }
  if (b.size() >= 4 && static_cast<uint8_t>(b[0]) == 0xFF && static_cast<uint8_t>(b[1]) == 0xD8) {
    size_t at = 2;
    while (at + 4 <= b.size()) {
      if (static_cast<uint8_t>(b[at]) != 0xFF) break;
      const uint8_t marker = static_cast<uint8_t>(b[at + 1]);
      if (marker == 0xFF) {  // fill byte
        ++at;
        continue;
      }
      if (marker == 0x01 || (marker >= 0xD0 && marker <= 0xD8)) {  // no length field
        at += 2;
        continue;
      }
      const uint32_t len = BigEndian(b, at + 2, 2);
      const bool sof = marker >= 0xC0 && marker <= 0xCF && marker != 0xC4 && marker != 0xC8 &&
                       marker != 0xCC;
      if (sof) {
        if (at + 9 > b.size()) break;
        *height = static_cast<int>(BigEndian(b, at + 5, 2));
        *width = static_cast<int>(BigEndian(b, at + 7, 2));
        return absl::OkStatus();
      }
      if (len < 2) break;
      at += 2 + len;
    }
    return absl::InvalidArgumentError("sketch image is a JPEG without a readable frame header");
  }
  if (b.size() >= 26 && b[0] == 'B' && b[1] == 'M') {
    const int32_t w = static_cast<int32_t>(LittleEndian32(b, 18));
    const int32_t h = static_cast<int32_t>(LittleEndian32(b, 22));
    *width = w;
    *height = h == INT32_MIN ? INT32_MAX : std::abs(h);
    return absl::OkStatus();
  }
  return absl::InvalidArgumentError("sketch image format not supported (PNG, JPEG or BMP expected)");
}

}  // namespace

absl::StatusOr<SilhouetteRenderer> ParseSilhouetteRenderer(const std::string& name) {
  if (name == "raster") return SilhouetteRenderer::kScanConverter;
  if (name == "osmesa") return SilhouetteRenderer::kOsMesa;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown silhouette renderer '", name, "' (raster or osmesa)"));
}

absl::StatusOr<ViewFrame> ParseViewFrame(const std::string& name) {
  if (name == "model") return ViewFrame::kModel;
  if (name == "pca") return ViewFrame::kPrincipalAxes;
  if (name == "pca0") return ViewFrame::kPrincipalFirst;
  return absl::InvalidArgumentError(
      absl::StrCat("unknown view frame '", name, "' (model, pca or pca0)"));
}

namespace internal {

absl::StatusOr<mesh::TriangleMesh> NormalizedForViews(const mesh::TriangleMesh& mesh,
                                                      ViewFrame frame) {
  absl::Status valid = mesh::Validate(mesh);
  if (!valid.ok()) return valid;
  mesh::TriangleMesh normalized = mesh;
  if (frame != ViewFrame::kModel) {
    // A surface without area (only degenerate faces) keeps its own frame; the unit-sphere
    // step below still refuses one without extent.
    absl::StatusOr<mesh::PrincipalFrame> axes = mesh::SurfacePrincipalFrame(mesh);
    if (axes.ok()) {
      const std::array<double, 9>& r = axes->rotation;
      const std::array<double, 3>& c = axes->centroid;
      for (mesh::Vec3& p : normalized.vertices) {
        const double x = p[0] - c[0], y = p[1] - c[1], z = p[2] - c[2];
        for (int i = 0; i < 3; ++i) {
          p[i] = static_cast<float>(r[3 * i] * x + r[3 * i + 1] * y + r[3 * i + 2] * z);
        }
      }
    }
  }
  absl::Status norm = mesh::NormalizeToUnitSphere(&normalized);
  if (!norm.ok()) return norm;
  return normalized;
}

std::vector<mesh::Vec3> ViewDirections(int orientation, int first, int last) {
  const std::vector<mesh::Vec3> all = AllViewDirections();
  std::vector<mesh::Vec3> dirs(all.begin() + first * kViews, all.begin() + last * kViews);
  if (orientation > 0) {
    const std::array<float, 9> q = QueryOrientation(orientation);
    for (mesh::Vec3& d : dirs) {
      const mesh::Vec3 v = d;
      for (int i = 0; i < 3; ++i) d[i] = q[3 * i] * v[0] + q[3 * i + 1] * v[1] + q[3 * i + 2] * v[2];
    }
  }
  return dirs;
}

namespace {

absl::Status CheckOrientation(int orientation) {
  if (orientation < 0 || orientation >= kMaxQueryOrientations) {
    return absl::InvalidArgumentError(absl::StrCat("query orientation ", orientation,
                                                   " outside [0, ", kMaxQueryOrientations, ")"));
  }
  return absl::OkStatus();
}


// Scales a normalized mesh about the origin by `s` (study option; 1 leaves it as is).
void Rescale(double s, mesh::TriangleMesh* m) {
  if (!(s > 0) || s >= 1.0) return;
  for (mesh::Vec3& p : m->vertices) {
    for (int k = 0; k < 3; ++k) p[k] = static_cast<float>(p[k] * s);
  }
}

// Appends the silhouettes of `normalized` for `dirs` to `images` and, with `depth`, their
// depth statistics (Renderer::RenderSilhouettes) to `depth`. The scan converter draws
// both in one pass; with OSMesa silhouettes (a study option) the depth statistics come
// from a scan-converter pass of their own.
absl::Status Render(const mesh::TriangleMesh& normalized, const std::vector<mesh::Vec3>& dirs,
                    render::Renderer* renderer, const ExtractOptions& options,
                    std::vector<uint8_t>* images, std::vector<float>* depth) {
  std::vector<uint8_t> part;
  std::vector<float> stats;
  std::vector<float>* want = depth != nullptr ? &stats : nullptr;
  absl::Status rendered;
  if (options.silhouettes == SilhouetteRenderer::kOsMesa) {
    rendered = renderer->RenderSilhouettesOsMesa(normalized, dirs, kImageSize, &part);
    if (rendered.ok() && want != nullptr) {
      std::vector<uint8_t> unused;
      rendered = renderer->RenderSilhouettes(normalized, dirs, kImageSize, &unused, want);
    }
  } else {
    rendered = renderer->RenderSilhouettes(normalized, dirs, kImageSize, &part, want);
  }
  if (!rendered.ok()) return rendered;
  const size_t pixels = size_t{kImageSize} * kImageSize;
  if (part.size() != pixels * dirs.size()) {
    return absl::InternalError(absl::StrCat("renderer returned ", part.size(), " bytes, expected ",
                                            pixels * dirs.size()));
  }
  if (images->empty()) {
    *images = std::move(part);
  } else {
    images->insert(images->end(), part.begin(), part.end());
  }
  if (depth != nullptr) depth->insert(depth->end(), stats.begin(), stats.end());
  return absl::OkStatus();
}

}  // namespace

absl::StatusOr<std::vector<uint8_t>> RenderViews(const mesh::TriangleMesh& normalized,
                                                 render::Renderer* renderer, int orientation,
                                                 const ExtractOptions& options,
                                                 std::vector<float>* depth) {
  if (renderer == nullptr) return absl::InvalidArgumentError("no renderer");
  absl::Status valid = CheckOrientation(orientation);
  if (!valid.ok()) return valid;
  std::vector<uint8_t> images;
  if (depth != nullptr) depth->clear();
  absl::Status rendered = Render(normalized, ViewDirections(orientation, 0, kLightFields),
                                 renderer, options, &images, depth);
  if (!rendered.ok()) return rendered;
  return images;
}

absl::StatusOr<std::vector<uint8_t>> RenderModelViews(const mesh::TriangleMesh& mesh,
                                                      render::Renderer* renderer,
                                                      int orientation,
                                                      const ExtractOptions& options,
                                                      std::vector<float>* depth) {
  if (renderer == nullptr) return absl::InvalidArgumentError("no renderer");
  absl::Status valid = CheckOrientation(orientation);
  if (!valid.ok()) return valid;
  if (options.frame != ViewFrame::kPrincipalFirst) {
    auto normalized = NormalizedForViews(mesh, options.frame);
    if (!normalized.ok()) return normalized.status();
    Rescale(options.view_scale, &*normalized);
    return RenderViews(*normalized, renderer, orientation, options, depth);
  }
  // Light field 0 from the principal frame, the others from the model's own.
  auto principal = NormalizedForViews(mesh, ViewFrame::kPrincipalAxes);
  if (!principal.ok()) return principal.status();
  Rescale(options.view_scale, &*principal);
  std::vector<uint8_t> images;
  if (depth != nullptr) depth->clear();
  absl::Status rendered =
      Render(*principal, ViewDirections(orientation, 0, 1), renderer, options, &images, depth);
  if (!rendered.ok()) return rendered;
  auto own = NormalizedForViews(mesh, ViewFrame::kModel);
  if (!own.ok()) return own.status();
  Rescale(options.view_scale, &*own);
  rendered = Render(*own, ViewDirections(orientation, 1, kLightFields), renderer, options,
                    &images, depth);
  if (!rendered.ok()) return rendered;
  return images;
}

DescriptorBytes DescribeViews(const std::vector<uint8_t>& images, const FeatureOptions& features,
                              const std::vector<float>* depth) {
  const size_t pixels = size_t{kImageSize} * kImageSize;
  DescriptorBytes out(kDescriptorBytes);
  for (int i = 0; i < kImages; ++i) {
    ImageRecord(images.data() + pixels * i, kImageSize, out.data() + size_t{kImageStride} * i,
                features);
  }
  if (depth != nullptr) WriteDepthBytes(*depth, out.data());
  return out;
}

}  // namespace internal

absl::StatusOr<DescriptorBytes> ExtractDescriptor(const mesh::TriangleMesh& mesh,
                                                  render::Renderer* renderer,
                                                  const ExtractOptions& options) {
  if (renderer == nullptr) return absl::InvalidArgumentError("no renderer");
  std::vector<float> depth;
  auto images = internal::RenderModelViews(mesh, renderer, 0, options, &depth);
  if (!images.ok()) return images.status();
  return internal::DescribeViews(*images, {}, &depth);
}

absl::StatusOr<std::vector<DescriptorBytes>> ExtractQueryDescriptors(
    const mesh::TriangleMesh& mesh, render::Renderer* renderer, int orientations,
    const ExtractOptions& options, int erosion) {
  if (renderer == nullptr) return absl::InvalidArgumentError("no renderer");
  if (orientations < 1 || orientations > kMaxQueryOrientations) {
    return absl::InvalidArgumentError(absl::StrCat("query orientations ", orientations,
                                                   " outside [1, ", kMaxQueryOrientations, "]"));
  }
  if (erosion < 0 || erosion > kMaxQueryErosion) {
    return absl::InvalidArgumentError(absl::StrCat("query erosion ", erosion, " pixels outside [0, ",
                                                   kMaxQueryErosion, "]"));
  }
  std::vector<DescriptorBytes> out;
  out.reserve(orientations + (erosion > 0 ? 1 : 0));
  std::vector<uint8_t> first;
  std::vector<float> first_depth;
  for (int o = 0; o < orientations; ++o) {
    // Normalizing again per orientation costs one pass over the mesh against 100 renders.
    std::vector<float> depth;
    auto images = internal::RenderModelViews(mesh, renderer, o, options, &depth);
    if (!images.ok()) return images.status();
    out.push_back(internal::DescribeViews(*images, {}, &depth));
    if (o == 0 && erosion > 0) {
      first = std::move(images).value();
      first_depth = std::move(depth);
    }
  }
  if (erosion > 0) {
    // The eroded silhouettes' features with the depth statistics of the views as drawn.
    FeatureOptions eroded;
    eroded.erosion = erosion;
    out.push_back(internal::DescribeViews(first, eroded, &first_depth));
  }
  return out;
}

absl::StatusOr<std::vector<uint8_t>> SketchToSilhouette(const std::string& image_bytes) {
  if (image_bytes.empty()) return absl::InvalidArgumentError("sketch image is empty");
  int width = 0, height = 0;
  absl::Status header = ImageHeaderSize(image_bytes, &width, &height);
  if (!header.ok()) return header;
  if (width <= 0 || height <= 0) {
    return absl::InvalidArgumentError("sketch image has no pixels");
  }
  if (width > kMaxSketchEdge || height > kMaxSketchEdge) {
    return absl::InvalidArgumentError(absl::StrCat("sketch image is ", width, "x", height,
                                                   ", larger than ", kMaxSketchEdge, "x",
                                                   kMaxSketchEdge));
  }
  const cv::Mat raw(1, static_cast<int>(image_bytes.size()), CV_8U,
                    const_cast<char*>(image_bytes.data()));
  cv::Mat gray;
  try {
    gray = cv::imdecode(raw, cv::IMREAD_GRAYSCALE);
  } catch (const cv::Exception& e) {
    return absl::InvalidArgumentError(absl::StrCat("sketch image cannot be decoded: ", e.what()));
  }
  if (gray.empty() || gray.cols > kMaxSketchEdge || gray.rows > kMaxSketchEdge) {
    return absl::InvalidArgumentError("sketch image cannot be decoded");
  }
  if (gray.depth() != CV_8U) gray.convertTo(gray, CV_8U, 1.0 / 257.0);

  // Otsu binarization. The paper is the tone of the image border when at least 90% of
  // the border has it (so a large filled shape still reads as the drawing); otherwise
  // the majority tone is the paper and the minority one the drawing.
  double lo = 0, hi = 0;
  cv::minMaxLoc(gray, &lo, &hi);
  if (hi - lo < 16) return absl::InvalidArgumentError("sketch image is blank (one tone)");
  cv::Mat bin;
  cv::threshold(gray, bin, 0, 255, cv::THRESH_BINARY | cv::THRESH_OTSU);
  const int64_t border = 2 * int64_t{bin.cols} + 2 * int64_t{bin.rows} - 4;
  const int64_t border_on = cv::countNonZero(bin.row(0)) + cv::countNonZero(bin.row(bin.rows - 1)) +
                            cv::countNonZero(bin.col(0)) + cv::countNonZero(bin.col(bin.cols - 1)) -
                            (bin.at<uint8_t>(0, 0) != 0) - (bin.at<uint8_t>(0, bin.cols - 1) != 0) -
                            (bin.at<uint8_t>(bin.rows - 1, 0) != 0) -
                            (bin.at<uint8_t>(bin.rows - 1, bin.cols - 1) != 0);
  bool paper_is_bright;
  if (border > 0 && border_on * 10 >= border * 9) {
    paper_is_bright = true;
  } else if (border > 0 && border_on * 10 <= border) {
    paper_is_bright = false;
  } else {
    paper_is_bright = int64_t{cv::countNonZero(bin)} * 2 > int64_t{bin.rows} * bin.cols;
  }
  if (paper_is_bright) cv::bitwise_not(bin, bin);
  if (cv::countNonZero(bin) == 0) return absl::InvalidArgumentError("sketch image is blank");

  // Fill outlines: background reachable from the border (through 4-connected pixels) is
  // outside, everything else is inside. A 1-pixel frame lets the flood reach around.
  cv::Mat framed;
  cv::copyMakeBorder(bin, framed, 1, 1, 1, 1, cv::BORDER_CONSTANT, cv::Scalar(0));
  cv::Mat outside = framed.clone();
  cv::floodFill(outside, cv::Point(0, 0), cv::Scalar(128), nullptr, cv::Scalar(0), cv::Scalar(0), 4);
  cv::Mat filled = (outside != 128);
  filled = filled(cv::Rect(1, 1, bin.cols, bin.rows));

  // Crop to the shape and scale it into the canvas, keeping its aspect ratio.
  const cv::Rect box = cv::boundingRect(filled);
  if (box.width <= 0 || box.height <= 0) return absl::InvalidArgumentError("sketch image is blank");
  const double usable = kImageSize * (1.0 - 2 * kSketchMargin);
  const double scale = usable / std::max(box.width, box.height);
  const int w = std::max(1, static_cast<int>(std::lround(box.width * scale)));
  const int h = std::max(1, static_cast<int>(std::lround(box.height * scale)));
  cv::Mat resized;
  cv::resize(filled(box), resized, cv::Size(w, h), 0, 0,
             scale < 1 ? cv::INTER_AREA : cv::INTER_LINEAR);
  cv::Mat canvas = cv::Mat::zeros(kImageSize, kImageSize, CV_8U);
  const int x0 = (kImageSize - w) / 2, y0 = (kImageSize - h) / 2;
  cv::Mat shape = resized > 127;
  shape.copyTo(canvas(cv::Rect(x0, y0, w, h)));
  return std::vector<uint8_t>(canvas.data, canvas.data + size_t{kImageSize} * kImageSize);
}

absl::StatusOr<std::vector<uint8_t>> ExtractSketch(const std::vector<std::string>& images) {
  if (images.empty()) return absl::InvalidArgumentError("no sketch images");
  std::vector<uint8_t> out(images.size() * kImageStride);
  for (size_t i = 0; i < images.size(); ++i) {
    absl::StatusOr<std::vector<uint8_t>> silhouette = SketchToSilhouette(images[i]);
    if (!silhouette.ok()) {
      return absl::InvalidArgumentError(
          absl::StrCat("sketch ", i, ": ", std::string(silhouette.status().message())));
    }
    ImageRecord(silhouette->data(), kImageSize, out.data() + i * kImageStride);
  }
  return out;
}

}  // namespace lightbone::lfd
