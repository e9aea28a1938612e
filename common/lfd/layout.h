// File: layout.h
//
// The byte layout of a LightField descriptor, shared by extraction (common/lfd), the
// index (common/index) and the wire (Descriptor.data). No dependencies: include freely.
//
// A model descriptor is kLightFields light fields x kViews silhouettes, light-field
// major; each silhouette is one kImageStride-byte record:
//   bytes [0, 35)   Zernike moment magnitudes, orders n <= 10 except the (1,1) moment
//                   (identically zero about the centroid), 8-bit quantized
//   bytes [35, 45)  Fourier coefficients 1..10 of the centroid-distance signature, 8-bit
//   byte  45        mean depth of the view over its silhouette, 8-bit (descriptor.h)
//   byte  46        standard deviation of that depth, 8-bit
//   byte  47        zero padding, so records are 16-byte multiples for SIMD
// Sketch records (drawings) carry no depth: bytes [45, 48) are zero and the sketch
// distance does not read them.
#ifndef LIGHTBONE_COMMON_LFD_LAYOUT_H_
#define LIGHTBONE_COMMON_LFD_LAYOUT_H_

#include <cstddef>
#include <cstdint>

namespace lightbone::lfd {

inline constexpr int kLightFields = 10;   // camera systems per model (sec. 2.3)
inline constexpr int kViews = 10;         // silhouettes per light field (20 dodecahedron
                                          // vertices, opposite ones give one silhouette)
inline constexpr int kRotations = 60;     // rotations of the dodecahedron onto itself
inline constexpr int kZernike = 35;
inline constexpr int kFourier = 10;
inline constexpr int kCoefficients = kZernike + kFourier;  // 45
inline constexpr int kImageStride = 48;
inline constexpr int kImages = kLightFields * kViews;       // 100
inline constexpr size_t kDescriptorBytes = size_t{kImages} * kImageStride;  // 4800
inline constexpr int kImageSize = 256;    // silhouette edge in pixels (sec. 2.2)
inline constexpr int kDepthOffset = kCoefficients;  // bytes [45, 48): depth, then zero
// An image distance is L1(coefficients) + kDepthWeight x L1(depth bytes): the weight
// chosen by 5-fold cross-validation on clean queries (BENCHMARKS.md "Beyond the
// LightField descriptor": depth at 1, Zernike and Fourier at 0.25).
inline constexpr uint32_t kDepthWeight = 4;

// Version of the features and layout above; stored with every descriptor. Bump it when
// anything that changes the bytes changes (cameras, moments, quantization). A shard
// refuses requests of another version and skips stored descriptors of another version at
// start-up (they must be described again).
//   1: all light fields in the model's own frame (the paper).
//   2: light field 0 in the surface's principal axes (descriptor.h ViewFrame).
//   3: depth mean and standard deviation of each view in bytes 45, 46.
inline constexpr uint32_t kDescriptorVersion = 3;

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_LAYOUT_H_
