// File: features.h
//
// Per-silhouette image features (Chen et al. 2003, sec. 2.4, after Zhang & Lu): Zernike
// moment magnitudes of the region and Fourier coefficients of the centroid-distance
// signature of the contour, and their 8-bit quantization into one 48-byte record.
#ifndef LIGHTBONE_COMMON_LFD_FEATURES_H_
#define LIGHTBONE_COMMON_LFD_FEATURES_H_

#include <array>
#include <cstdint>
#include <vector>

#include "common/lfd/layout.h"

namespace lightbone::lfd {

// Choices in the feature computation. Stored descriptors (kDescriptorVersion) use the
// defaults; the others are for studies (lightbone-lfd-robust --features) and must not
// be mixed with stored descriptors.
struct FeatureOptions {
  // Radius of the Zernike disc: 0 = the farthest shape pixel; c > 0 = c times the RMS
  // distance of the shape pixels to the centroid, pixels outside the disc left out.
  double zernike_rms_radius = 0;
  // Zernike moments of the silhouette with its holes filled (the region inside the outer
  // contours of its parts) instead of the silhouette itself.
  bool zernike_fill_holes = false;
  // Radius in pixels of a dilation (elliptic element) of the silhouette before both
  // feature sets (0 = none): thin parts and gaps below ~2 x radius disappear alike in a
  // clean and a jittered silhouette.
  int dilation = 0;
  // Radius in pixels of an erosion (elliptic element) of the silhouette before both
  // feature sets (0 = none), for query-side variants (ExtractQueryDescriptors): vertex
  // noise pushes a silhouette's outline outwards, thickening thin parts and filling gaps,
  // and an erosion takes part of that back. A silhouette the erosion would empty is used
  // as it is.
  int erosion = 0;
  // Standard deviation, in contour points (about pixels), of a circular Gaussian
  // smoothing of the contour's coordinates before the arc-length resampling and the
  // centroid distance (0 = the traced pixel contour).
  double contour_sigma = 0;
  // The values mapped to 255 (kCoefficients: Zernike then Fourier); nullptr = the stored
  // scales (internal::StoredScales()).
  const float* scales = nullptr;
};

// Magnitudes |A_nm| of the Zernike moments of order n <= 10, m >= 0, n - m even, except
// (1,1), of the binary image (nonzero = inside; size x size, row-major), over the disc
// centered at the shape's centroid with radius its farthest pixel: invariant to
// translation, rotation and scale of the shape. All zero for an empty image.
std::array<float, kZernike> ZernikeMagnitudes(const uint8_t* image, int size,
                                              const FeatureOptions& options = {});

// |F_k| / |F_0|, k = 1..10, of the centroid distance along the outer contour (traced after
// joining disconnected parts: dilation then thinning of the added pixels, or bridges
// between the parts as a last resort), resampled to a fixed number of points: invariant
// to translation, rotation, scale and the contour's start point. Zero for an empty image.
std::array<float, kFourier> FourierCoefficients(const uint8_t* image, int size,
                                               const FeatureOptions& options = {});

// Both feature sets of one silhouette, quantized to 8 bits, into `record`
// (kImageStride bytes, layout in layout.h).
void ImageRecord(const uint8_t* image, int size, uint8_t* record,
                 const FeatureOptions& options = {});

// Steps exposed for tests and tools.
namespace internal {
// The shape the contour is traced on: `image` (nonzero = inside) with its 8-connected
// parts joined as FourierCoefficients does (dilation + constrained thinning, else
// bridges). 255 inside; every shape pixel stays inside.
std::vector<uint8_t> JoinParts(const uint8_t* image, int size);
// value / scale mapped onto 0..255, rounded, saturating.
uint8_t Quantize(float value, float scale);
// The stored quantization scales (kCoefficients values: Zernike, then Fourier).
const float* StoredScales();
}  // namespace internal

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_FEATURES_H_
