// File: sampling.h
//
// Looking at an RBF implicit: sampling it onto a regular grid (for marching tetrahedra)
// and cross-section images of its level sets as PNG (the paper's Figures 2-4: a plane
// through the object, f coded in grey, darker = higher; here the zero level set, the
// surface, is drawn in red and iso-lines every `contour_step` in dark blue).
#ifndef LIGHTBONE_COMMON_IMPLICIT_SAMPLING_H_
#define LIGHTBONE_COMMON_IMPLICIT_SAMPLING_H_

#include <string>

#include "absl/status/statusor.h"
#include "common/implicit/marching_cubes.h"
#include "common/implicit/rbf.h"
#include "common/mesh/progress.h"

namespace lightbone::implicit {

struct GridOptions {
  int resolution = 64;   // samples along the longest axis of the box, in [4, 1024]
  double margin = 0.05;  // box = the frame cube [-1,1]^3 (in world units) grown by this
                         // fraction of its size on every side, in [0, 1]
  int threads = 0;       // 0 = the implicit's options().threads
};

// f sampled at the grid points of the (world-space) frame box. Every sample is known.
// InvalidArgument for options out of range; Cancelled when `progress` says stop.
absl::StatusOr<ScalarGrid> SampleImplicit(const RbfImplicit& implicit, const GridOptions& options,
                                          const ProgressFn& progress = {});

struct CrossSectionOptions {
  int axis = 2;            // normal of the plane: 0 = x, 1 = y, 2 = z
  double position = 0.5;   // where along that axis, as a fraction of the frame box [0, 1]
  int size = 256;          // image width and height in pixels, [16, 4096]
  double margin = 0.05;    // as GridOptions.margin
  double contour_step = 0; // iso-lines every this much f inside (> 0); 0 = auto (10 lines)
};

// PNG bytes of the cross-section. Inside (f > 0): grey, darker = higher f; outside: pale
// blue, darker = lower f; red: f = 0. InvalidArgument for options out of range.
absl::StatusOr<std::string> RenderCrossSectionPng(const RbfImplicit& implicit,
                                                  const CrossSectionOptions& options);

}  // namespace lightbone::implicit

#endif  // LIGHTBONE_COMMON_IMPLICIT_SAMPLING_H_
