// File: tsdf.h
//
// Volumetric integration (Curless-Levoy 1996), internal to common/reconstruct and exposed
// for tests. The zero set is extracted by common/implicit's ExtractIsosurface (marching
// tetrahedra on the Kuhn split) with inside_is_greater = false; ToScalarGrid converts.
#ifndef LIGHTBONE_COMMON_RECONSTRUCT_TSDF_H_
#define LIGHTBONE_COMMON_RECONSTRUCT_TSDF_H_

#include <array>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/implicit/marching_cubes.h"
#include "common/mesh/mesh.h"
#include "common/reconstruct/reconstruct.h"

namespace lightbone::reconstruct {

// A dense scalar grid, x fastest; sample (i, j, k) at origin + spacing * (i, j, k).
// NaN = unknown (no triangle touches it).
struct VoxelGrid {
  std::array<int, 3> dims{0, 0, 0};
  Eigen::Vector3d origin = Eigen::Vector3d::Zero();
  double spacing = 0;
  std::vector<float> values;
  size_t Index(int i, int j, int k) const { return size_t(i) + size_t(dims[0]) * (j + size_t(dims[1]) * k); }
};

struct TsdfView {
  const DepthImage* image = nullptr;
  Eigen::Matrix4d world_from_camera = Eigen::Matrix4d::Identity();
};

struct TsdfOptions {
  double voxel = 0.002;
  double truncation = 0.008;
  // Space carving: voxels outside every band are outside when some view saw them empty or
  // none saw them behind a surface, and inside when hidden behind a surface in every view
  // that covers them, so the zero set closes over unobserved parts. Off: those hidden
  // voxels are unknown (NaN) and the surface stays open there.
  bool carve = true;
};

// Integrates the views over the box [lo, hi] (padded by truncation + 2 voxels; the outer
// layer is forced outside so the level set is closed). Values: signed distance, positive
// in front of (outside) the surface, clamped to +-truncation. ResourceExhausted over
// 200 M voxels.
absl::StatusOr<VoxelGrid> IntegrateTsdf(const std::vector<TsdfView>& views,
                                        const Eigen::Vector3d& lo, const Eigen::Vector3d& hi,
                                        const TsdfOptions& options);

// A virtual depth image of a point cloud seen from its frame's origin (for point-cloud
// scans without a depth image): a pinhole whose axis is the cloud's mean direction and
// whose pixel footprint is ~1.5 point spacings. *camera_from_scan receives the rotation
// from the scan frame to that camera. InvalidArgument when the cloud spans more than a
// half space as seen from the origin.
// Each pixel holds the depth where its centre ray meets the tangent plane (point + normal)
// of the nearest point projected into it, so the pixel grid adds no error of its own.
absl::StatusOr<DepthImage> VirtualDepthImage(const std::vector<Eigen::Vector3f>& points,
                                             const std::vector<Eigen::Vector3f>& normals,
                                             double spacing, Eigen::Matrix4d* camera_from_scan);

// The grid as common/implicit's ScalarGrid (NaN samples stay unknown).
implicit::ScalarGrid ToScalarGrid(VoxelGrid grid);

// The closed zero set of a TSDF grid, triangles facing the positive (outside) side.
absl::StatusOr<mesh::TriangleMesh> ExtractTsdfSurface(VoxelGrid grid);

}  // namespace lightbone::reconstruct

#endif  // LIGHTBONE_COMMON_RECONSTRUCT_TSDF_H_
