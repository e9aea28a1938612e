// File: descriptor.cc
//
// LightField descriptor extraction (Chen et al. 2003, sec. 2.5): normalize the model into
// the unit sphere, render the 100 silhouettes of the 10 light fields (cameras.h), and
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
#include "common/lfd/features.h"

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

namespace internal {

absl::StatusOr<mesh::TriangleMesh> NormalizedForViews(const mesh::TriangleMesh& mesh) {
  absl::Status valid = mesh::Validate(mesh);
  if (!valid.ok()) return valid;
  mesh::TriangleMesh normalized = mesh;
  absl::Status norm = mesh::NormalizeToUnitSphere(&normalized);
  if (!norm.ok()) return norm;
  return normalized;
}

absl::StatusOr<std::vector<uint8_t>> RenderViews(const mesh::TriangleMesh& normalized,
                                                 render::Renderer* renderer, int orientation,
                                                 const ExtractOptions& options) {
  if (renderer == nullptr) return absl::InvalidArgumentError("no renderer");
  if (orientation < 0 || orientation >= kMaxQueryOrientations) {
    return absl::InvalidArgumentError(absl::StrCat("query orientation ", orientation,
                                                   " outside [0, ", kMaxQueryOrientations, ")"));
  }
  std::vector<mesh::Vec3> dirs = AllViewDirections();
  if (orientation > 0) {
    const std::array<float, 9> q = QueryOrientation(orientation);
    for (mesh::Vec3& d : dirs) {
      const mesh::Vec3 v = d;
      for (int i = 0; i < 3; ++i) d[i] = q[3 * i] * v[0] + q[3 * i + 1] * v[1] + q[3 * i + 2] * v[2];
    }
  }
  std::vector<uint8_t> images;
  absl::Status rendered =
      options.silhouettes == SilhouetteRenderer::kOsMesa
          ? renderer->RenderSilhouettesOsMesa(normalized, dirs, kImageSize, &images)
          : renderer->RenderSilhouettes(normalized, dirs, kImageSize, &images);
  if (!rendered.ok()) return rendered;
  const size_t pixels = size_t{kImageSize} * kImageSize;
  if (images.size() != pixels * kImages) {
    return absl::InternalError(absl::StrCat("renderer returned ", images.size(), " bytes, expected ",
                                            pixels * kImages));
  }
  return images;
}

DescriptorBytes DescribeViews(const std::vector<uint8_t>& images) {
  const size_t pixels = size_t{kImageSize} * kImageSize;
  DescriptorBytes out(kDescriptorBytes);
  for (int i = 0; i < kImages; ++i) {
    ImageRecord(images.data() + pixels * i, kImageSize, out.data() + size_t{kImageStride} * i);
  }
  return out;
}

}  // namespace internal

absl::StatusOr<DescriptorBytes> ExtractDescriptor(const mesh::TriangleMesh& mesh,
                                                  render::Renderer* renderer,
                                                  const ExtractOptions& options) {
  if (renderer == nullptr) return absl::InvalidArgumentError("no renderer");
  auto normalized = internal::NormalizedForViews(mesh);
  if (!normalized.ok()) return normalized.status();
  auto images = internal::RenderViews(*normalized, renderer, 0, options);
  if (!images.ok()) return images.status();
  return internal::DescribeViews(*images);
}

absl::StatusOr<std::vector<DescriptorBytes>> ExtractQueryDescriptors(
    const mesh::TriangleMesh& mesh, render::Renderer* renderer, int orientations,
    const ExtractOptions& options) {
  if (renderer == nullptr) return absl::InvalidArgumentError("no renderer");
  if (orientations < 1 || orientations > kMaxQueryOrientations) {
    return absl::InvalidArgumentError(absl::StrCat("query orientations ", orientations,
                                                   " outside [1, ", kMaxQueryOrientations, "]"));
  }
  auto normalized = internal::NormalizedForViews(mesh);
  if (!normalized.ok()) return normalized.status();
  std::vector<DescriptorBytes> out;
  out.reserve(orientations);
  for (int o = 0; o < orientations; ++o) {
    auto images = internal::RenderViews(*normalized, renderer, o, options);
    if (!images.ok()) return images.status();
    out.push_back(internal::DescribeViews(*images));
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
