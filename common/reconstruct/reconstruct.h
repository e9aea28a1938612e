// File: reconstruct.h
//
// Scan reconstruction: from several range scans of one object taken from unknown positions,
// register them and merge them into one closed mesh.
//
// Pipeline (Reconstruct):
//   1. normals: PCA over the k nearest neighbours, oriented toward the scanner (the scan
//      frame's origin);
//   2. coarse pairwise alignment with no initial guess: FPFH features (Rusu et al. 2009)
//      on a voxel-downsampled copy, mutual nearest feature matches, RANSAC with an
//      edge-length consistency test (the tuple test of Zhou et al., "Fast Global
//      Registration", 2016);
//   3. point-to-plane ICP (Chen-Medioni) on a k-d tree for every overlapping pair;
//   4. global multiway alignment: a pose graph over all overlapping pairs, Levenberg-
//      Marquardt on SE(3) (Choi, Zhou, Koltun 2015), scan 0 fixed; pairwise ICP and the
//      pose graph are iterated from the optimized poses;
//   5. integration: a TSDF (Curless-Levoy 1996) from the depth images (a point cloud
//      without one is first projected into a virtual depth image seen from its frame's
//      origin), with space carving so that space hidden from every view is closed, then
//      marching tetrahedra -> a closed 2-manifold; or Poisson reconstruction (Kazhdan et
//      al. 2006; CGAL's implementation, Manifold_tag mesher) as the second method.
//
// All poses are T_world_from_scan (p_world = T * p_scan) with scan 0 as the world frame
// unless the scans carry initial poses. Lengths are in the scans' units.
#ifndef LIGHTBONE_COMMON_RECONSTRUCT_RECONSTRUCT_H_
#define LIGHTBONE_COMMON_RECONSTRUCT_RECONSTRUCT_H_

#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"
#include "common/mesh/progress.h"

namespace lightbone::reconstruct {

// Pinhole camera of a depth image: x right, y down, z forward; pixel (u = column,
// v = row) has its centre at integer coordinates. X = (u - cx) Z / fx, Y = (v - cy) Z / fy.
struct Intrinsics {
  double fx = 0, fy = 0, cx = 0, cy = 0;
  int width = 0, height = 0;
  // Stored depth value per unit of length: Z = png_value / depth_scale (10000 for the
  // shared scans: 0.1 mm steps when the unit is the metre). 0 in the PNG = no return.
  double depth_scale = 1000;
};

// A depth image in length units (0 = no return), row-major, intrinsics.width columns.
struct DepthImage {
  Intrinsics intrinsics;
  std::vector<float> depth;
};

struct Scan {
  std::string name;
  std::vector<Eigen::Vector3f> points;   // in the scanner's frame
  std::vector<Eigen::Vector3f> normals;  // unit, toward the scanner; empty = computed
  std::optional<DepthImage> depth;       // when present the TSDF integrates it
  // Optional guess of T_world_from_scan; when every scan has one the coarse alignment is
  // skipped (ICP and the pose graph start from the guesses).
  std::optional<Eigen::Matrix4d> initial_pose;
};

// Limits of loaded input (memory bombs -> ResourceExhausted).
struct LoadLimits {
  size_t max_points = 20'000'000;
  int max_image_side = 16384;
  size_t max_scans = 1000;
};

// Decodes a 16-bit single-channel PNG and unprojects it. InvalidArgument when the bytes are
// not such a PNG, when its size differs from intrinsics.width x height, for non-finite or
// non-positive focal lengths / depth scale, or when no pixel has a return. Normals: PCA
// over the 16 nearest points, oriented toward the camera.
absl::StatusOr<Scan> LoadDepthScan(std::string_view png_bytes, const Intrinsics& intrinsics,
                                   std::string name, const LoadLimits& limits = {});

// Parses a PLY point cloud (ASCII or binary; vertex x y z, optional nx ny nz; faces and
// other elements ignored). Points with a non-finite coordinate are dropped (counted in
// the error when nothing is left); normals that are not finite or zero are recomputed.
absl::StatusOr<Scan> LoadPointCloud(std::string_view ply_bytes, std::string name,
                                    const LoadLimits& limits = {});

// Reads a scans.json-style directory: top-level width, height, fx, fy, cx, cy,
// depth_png.depth_scale, and "scans": [{"depth": "depth_00.png", "ply": "scan_00.ply",
// "initial_pose": 4x4 row-major (optional)}]. A depth image is preferred to the PLY when
// both exist. Ground-truth poses in the file ("T_world_from_camera") are NOT read. Without
// a scans.json, every *.ply in the directory (sorted by name) is a point-cloud scan.
// NotFound when the directory does not exist; InvalidArgument naming the bad entry.
absl::StatusOr<std::vector<Scan>> LoadScanDirectory(const std::string& dir,
                                                    const LoadLimits& limits = {});

enum class Method { kTsdf, kPoisson };

struct ReconstructOptions {
  Method method = Method::kTsdf;
  // TSDF voxel edge; 0 = chosen from the data (the median point spacing of the scans).
  // Poisson averages its input and samples its implicit function at 1.25 voxels.
  double voxel_size = 0;
  // Voxel of the downsampled clouds for features; 0 = 3.5 x the median point spacing.
  double feature_voxel = 0;
  // TSDF truncation distance; 0 = 2 voxels.
  double truncation = 0;
  // Close holes: the TSDF treats unobserved space behind surfaces as inside (space
  // carving) so the isosurface closes over holes; remaining mesh holes are filled.
  bool fill_holes = true;
  // A pair is an edge of the pose graph when at least this fraction of the smaller scan's
  // points lie within the inlier distance of the other after ICP.
  double min_overlap = 0.1;
  int icp_iterations = 30;
  int refinement_rounds = 2;  // pairwise ICP + pose graph from the optimized poses
  int ransac_iterations = 20000;
  // Check the output for self-intersections (CGAL; ~0.2 s per 100k faces).
  bool check_self_intersections = true;
  uint32_t seed = 1;  // RANSAC
};

struct PairReport {
  int a = 0, b = 0;
  double overlap = 0;  // fraction of the smaller scan's points with a partner in the other
  double rmse = 0;     // point-to-plane RMS over the inlier correspondences, length units
  int correspondences = 0;
  bool in_graph = false;      // used as a pose-graph edge
  Eigen::Matrix4d relative = Eigen::Matrix4d::Identity();  // T_a_from_b after ICP
};

struct ScanReport {
  std::string name;
  Eigen::Matrix4d pose = Eigen::Matrix4d::Identity();  // T_world_from_scan
  double residual = 0;  // RMS point-to-plane distance to the other scans (after the graph)
  int points = 0;
  int pairs = 0;        // pose-graph edges touching this scan
};

// Topology of a mesh (CheckMesh).
struct MeshCheck {
  bool closed = false;    // no boundary edge
  bool manifold = false;  // every edge has <= 2 faces and every vertex one fan
  bool self_intersects = false;
  bool self_intersection_checked = false;
  int boundary_edges = 0;
  int non_manifold_edges = 0;
  int non_manifold_vertices = 0;
  int components = 0;
};

struct ReconstructResult {
  mesh::TriangleMesh mesh;
  std::vector<ScanReport> scans;
  std::vector<PairReport> pairs;  // every pair that was tried
  std::vector<std::pair<std::string, double>> timings_ms;  // per stage, CPU of this thread
  std::vector<std::string> warnings;
  bool low_confidence = false;
  MeshCheck check;
  double voxel_size = 0;  // the voxel actually used (Poisson's grid: 1.25 times it)
};

// Runs the pipeline above. InvalidArgument for no scans, a scan with too few points (< 100
// finite points), non-finite data; FailedPrecondition naming the scans that overlap no
// other scan ("scans 'b', 'c' overlap no other scan"). A single scan is reconstructed as it
// is, flagged low_confidence. Results that look doubtful (large residuals, scans joined by
// one weak edge, an open output) are flagged low_confidence with warnings.
absl::StatusOr<ReconstructResult> Reconstruct(const std::vector<Scan>& scans,
                                              const ReconstructOptions& options,
                                              const ProgressFn& progress = {});

// Closed / manifold / self-intersection check (CGAL Polygon Mesh Processing).
MeshCheck CheckMesh(const mesh::TriangleMesh& mesh, bool check_self_intersections = true);

// Symmetric surface distance: `samples` points drawn uniformly (by area, fixed seed) on
// each mesh, each one's distance to the other mesh's surface (not to its vertices);
// chamfer = mean of the two directions' mean distances, hausdorff = the largest.
struct SurfaceDistance {
  double chamfer = 0;
  double a_to_b_mean = 0, b_to_a_mean = 0;
  double hausdorff = 0;
  double a_to_b_p50 = 0, a_to_b_p90 = 0, a_to_b_p99 = 0;  // quantiles of a's samples
  double b_to_a_p50 = 0, b_to_a_p90 = 0, b_to_a_p99 = 0;
};
absl::StatusOr<SurfaceDistance> MeasureSurfaceDistance(const mesh::TriangleMesh& a,
                                                       const mesh::TriangleMesh& b,
                                                       int samples = 200000);

}  // namespace lightbone::reconstruct

#endif  // LIGHTBONE_COMMON_RECONSTRUCT_RECONSTRUCT_H_
