// File: registration.h
//
// The registration stages of Reconstruct, exposed for tests and the benchmark: normals,
// voxel downsampling, FPFH features, coarse alignment, point-to-plane ICP, pose graph.
#ifndef LIGHTBONE_COMMON_RECONSTRUCT_REGISTRATION_H_
#define LIGHTBONE_COMMON_RECONSTRUCT_REGISTRATION_H_

#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "common/reconstruct/kdtree.h"

namespace lightbone::reconstruct {

using Cloud = std::vector<Eigen::Vector3f>;

// Median distance from a point to its nearest neighbour (on up to 2000 sampled points).
double MedianSpacing(const Cloud& points);

// PCA normals over the k nearest neighbours, oriented toward `viewpoint`.
Cloud EstimateNormals(const Cloud& points, const KdTree& tree, int k,
                      const Eigen::Vector3f& viewpoint);

// Voxel-grid downsampling: the centroid of each occupied voxel (normals averaged and
// renormalized when given).
void VoxelDownsample(const Cloud& points, const Cloud& normals, double voxel, Cloud* out_points,
                     Cloud* out_normals);

// FPFH descriptors (33 bins, Rusu et al. 2009) of every point with the given radius.
std::vector<Eigen::Matrix<float, 33, 1>> ComputeFpfh(const Cloud& points, const Cloud& normals,
                                                     const KdTree& tree, double radius);

struct CoarseResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // T_target_from_source
  int inliers = 0;
  int matches = 0;
  double inlier_fraction = 0;  // inliers / source points
};

// Coarse alignment of `source` onto `target` with no initial guess: mutual nearest FPFH
// matches, RANSAC on triples that pass an edge-length consistency test, scored by the
// number of downsampled source points within `inlier_dist` of the target.
CoarseResult CoarseAlign(const Cloud& source, const std::vector<Eigen::Matrix<float, 33, 1>>& fs,
                         const Cloud& target, const std::vector<Eigen::Matrix<float, 33, 1>>& ft,
                         const KdTree& target_tree, double inlier_dist, int iterations,
                         uint32_t seed);

struct IcpResult {
  Eigen::Matrix4d transform = Eigen::Matrix4d::Identity();  // T_target_from_source
  double rmse = 0;            // point-to-plane over inliers
  double overlap = 0;         // inliers / source points
  int correspondences = 0;
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  bool converged = false;
};

// Point-to-plane ICP of source onto target (target normals), from `initial`; pairs farther
// than `max_dist` (or with normals more than 60 degrees apart) are rejected. The information
// matrix is sum J^T J of the final inliers (in the target frame, twist = [omega, v]).
// Stops early once an update moves no source point by more than `tolerance` (a bound from
// the source's centroid and radius; 0 = only when the update is numerically nil), then
// makes one more pass for the statistics at the final transform.
IcpResult PointToPlaneIcp(const Cloud& source, const Cloud& source_normals, const Cloud& target,
                          const Cloud& target_normals, const KdTree& target_tree,
                          const Eigen::Matrix4d& initial, double max_dist, int iterations,
                          double tolerance = 0);

struct PoseGraphEdge {
  int a = 0, b = 0;                                  // T_a_from_b measured
  Eigen::Matrix4d relative = Eigen::Matrix4d::Identity();
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Identity();
};

// Levenberg-Marquardt over node poses T_world_from_i (node 0 fixed) minimizing
// sum_e r_e^T Info_e r_e with r_e the twist of T_a^-1 T_b T_ab^-1 (first order, as in
// Choi et al. 2015). Returns the final total cost.
double OptimizePoseGraph(const std::vector<PoseGraphEdge>& edges,
                         std::vector<Eigen::Matrix4d>* poses, int iterations = 50);

}  // namespace lightbone::reconstruct

#endif  // LIGHTBONE_COMMON_RECONSTRUCT_REGISTRATION_H_
