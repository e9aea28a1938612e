// File: match.h
//
// Distances between descriptors (Chen et al. 2003, sec. 3.1): L1 between silhouette
// records, the minimum over the 60 rotations of the sum over corresponding views
// (eq. 1), minimized again over all pairs of light fields (eq. 2).
#ifndef LIGHTBONE_COMMON_LFD_MATCH_H_
#define LIGHTBONE_COMMON_LFD_MATCH_H_

#include <cstdint>

#include "common/lfd/layout.h"

namespace lightbone::lfd {

// Distance between two kImageStride-byte records: L1 over the kCoefficients Zernike and
// Fourier bytes plus kDepthWeight times L1 over the depth bytes (layout.h).
uint32_t ImageDistance(const uint8_t* a, const uint8_t* b);

// D_B of eq. 2 between two descriptors of kDescriptorBytes: min over the 10 x 10 light
// field pairs and 60 rotations (6,000 alignments) of the sum of 10 image distances.
// Symmetric; 0 for identical descriptors.
uint32_t ModelDistance(const uint8_t* a, const uint8_t* b);

// Distance of `count` sketch records to a model: the sum over the sketches of the
// smallest L1 distance over the kCoefficients bytes to any of the model's kImages
// silhouettes (a drawing has no depth: the model's depth bytes are not looked at).
uint32_t SketchDistance(const uint8_t* sketch, int count, const uint8_t* model);

// Alternative implementations, exposed for tests and benchmarks; all return exactly what
// ModelDistance returns.
namespace internal {
uint32_t ImageDistanceScalar(const uint8_t* a, const uint8_t* b);
// Plain loops over the 6,000 alignments, no SIMD, no table.
uint32_t ModelDistanceScalar(const uint8_t* a, const uint8_t* b);
// The table path with SSE2 only, and with AVX2 (falls back to SSE2 without AVX2).
uint32_t ModelDistanceSse2(const uint8_t* a, const uint8_t* b);
uint32_t ModelDistanceAvx2(const uint8_t* a, const uint8_t* b);
// Whether ModelDistance uses AVX2: the CPU has it and the environment variable
// LIGHTBONE_LFD_NO_AVX2 is unset or 0 (read once).
bool HasAvx2();
}  // namespace internal

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_MATCH_H_
