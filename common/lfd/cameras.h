// File: cameras.h
//
// The camera systems of the LightField descriptor (Chen et al. 2003, sec. 2.2-2.3):
// 10 view directions (one per pair of opposite vertices of a regular dodecahedron),
// the 60 rotations of the dodecahedron onto itself as permutations of those 10 views,
// and 10 fixed orientations of the camera system spread evenly over the sphere.
#ifndef LIGHTBONE_COMMON_LFD_CAMERAS_H_
#define LIGHTBONE_COMMON_LFD_CAMERAS_H_

#include <array>
#include <cstdint>
#include <vector>

#include "common/lfd/layout.h"
#include "common/mesh/mesh.h"

namespace lightbone::lfd {

// The 10 unit view directions of the base light field, in storage order.
const std::array<mesh::Vec3, kViews>& DodecahedronViews();

// perm[r][k]: under rotation r, view k of one model corresponds to view perm[r][k] of the
// other. Row 0 is the identity. Every row is a permutation of 0..9.
const std::array<std::array<uint8_t, kViews>, kRotations>& RotationPermutations();

// The 10 frozen orientations (row-major 3x3 rotation matrices) of the light fields;
// light field 0 is the identity.
const std::array<std::array<float, 9>, kLightFields>& LightFieldOrientations();

// All kImages view directions, light-field major: entry l*kViews+k is view k of light
// field l. This is the order of silhouette records in a descriptor.
std::vector<mesh::Vec3> AllViewDirections();

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_CAMERAS_H_
