// File: winding_number.h
//
// The generalized winding number of a triangle mesh (the solid angle the oriented
// surface subtends at a point, over 4 pi): 1 inside and 0 outside a closed surface, and
// on an open one it degrades smoothly by the solid angle of the holes, so |w| >= 1/2 is
// a robust inside test where a ray's crossing parity depends on whether it leaves
// through a hole. Used by the quality measures (quality.h) on open meshes.
//
// Evaluation is hierarchical, after Barill, Dickson, Schmidt, Levin and Jacobson, "Fast
// Winding Numbers for Soups and Clouds" (SIGGRAPH 2018): a bounding hierarchy over the
// triangles (median splits of the centroids) stores for every cluster its area-weighted
// centre p, a radius R bounding its triangles about p, and the moments of its area-
// weighted normals about p up to second order:
//   N = sum_t a_t n_t,   M = sum_t int_t (x - p) n_t^T,   Q_i = sum_t n_t,i int_t (x - p)(x - p)^T.
// A cluster seen from q at a distance |p - q| > beta R contributes the Taylor expansion
// of the dipole kernel (x - q).n / (4 pi |x - q|^3) about p to second order; nearer
// clusters are opened, and a near leaf sums the exact solid angles of its triangles
// (Van Oosterom and Strackee's formula, the one the brute force uses). Cost: O(log F)
// per point for a far point, more near the surface; the build is O(F log F).
//
// The expansion's error falls like beta^-4 (measured against the brute force on every
// skeleton sample of the rbf, dcg and CGAL MCF skeletons of 15 open CGAL meshes: at
// most 3.1e-3 at beta = 2 and 7e-6 at beta = 8; on elephant-with-holes 9e-3 at 1.5,
// 2.3e-3 at 2, 4.5e-4 at 3). Inside() evaluates at beta = 2; a point whose |w| lies
// within kExactBand of 1/2 is evaluated again at kFineBeta = 8, and one still within
// kFineBand of 1/2 by brute force. Its answer is the brute force's wherever the beta = 2
// error is below kExactBand and the beta = 8 error below kFineBand (6x and 140x the
// largest errors measured); no sample of those skeletons is classified differently.
#ifndef LIGHTBONE_COMMON_SKELETON_WINDING_NUMBER_H_
#define LIGHTBONE_COMMON_SKELETON_WINDING_NUMBER_H_

#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "common/mesh/mesh.h"

namespace lightbone::skeleton {

// Winding number by brute force: the sum of every face's signed solid angle, O(faces).
// The reference the hierarchical evaluation is tested against.
double BruteForceWindingNumber(const mesh::TriangleMesh& mesh, const Eigen::Vector3d& p);

class WindingNumber {
 public:
  // Inside(): points whose fast |w| is within kExactBand of 1/2 are evaluated again with
  // the acceptance ratio kFineBeta, and those still within kFineBand of 1/2 exactly.
  static constexpr double kExactBand = 0.02;
  static constexpr double kFineBeta = 8.0;
  static constexpr double kFineBand = 1e-3;

  // `mesh` must be valid (mesh::Validate) and outlive this object. beta > 1 is the
  // acceptance ratio (distance / cluster radius) of the far-field expansion.
  explicit WindingNumber(const mesh::TriangleMesh& mesh, double beta = 2.0);

  // Hierarchical (approximate) winding number at p.
  double Evaluate(const Eigen::Vector3d& p) const;
  // Exact winding number (the brute force over every face).
  double Exact(const Eigen::Vector3d& p) const { return BruteForceWindingNumber(*mesh_, p); }
  // |w| >= 1/2, by Evaluate; within kExactBand of 1/2 by the finer evaluation (*refined
  // set), and within kFineBand of 1/2 after that by Exact (*exact set).
  bool Inside(const Eigen::Vector3d& p, bool* exact = nullptr, bool* refined = nullptr) const;
  // Hierarchical evaluation with another acceptance ratio (> 1).
  double Evaluate(const Eigen::Vector3d& p, double beta) const;

  size_t node_count() const { return nodes_.size(); }

 private:
  struct Node {
    Eigen::Vector3d centre;  // area-weighted centre p
    double radius = 0;       // every triangle of the cluster lies within radius of p
    double area = 0;
    int32_t first = 0;       // leaf: first triangle in order_; inner: right child
    int32_t count = 0;       // leaf: triangle count; inner: 0 (left child = index + 1)
    double n[3];             // N
    double m[9];             // M, row-major: m[3 j + k] = int d_j n_k
    double q[18];            // Q_i (symmetric), q[6 i + s], s over xx yy zz xy xz yz
  };
  int Build(int begin, int end);

  const mesh::TriangleMesh* mesh_;
  double beta_;
  std::vector<Node> nodes_;
  std::vector<uint32_t> order_;  // face indices in leaf order
  // Per face: vertices (in double), during the build only.
  std::vector<Eigen::Vector3d> a_, b_, c_;
  std::vector<Eigen::Vector3d> centroid_;  // during the build only
  // The faces' coordinates in leaf order, 9 arrays of faces() doubles: ax, ay, az, bx,
  // ..., cz (the near field's loop reads them in sequence).
  std::vector<double> leaf_xyz_;
};

namespace dcg_internal {
class TriangleBvh;
}  // namespace dcg_internal

// The inside test |w| >= 1/2 of an open mesh, as WindingNumber::Inside answers it, from a
// ray and the holes alone. The mesh's boundary (its directed edges not cancelled by an
// opposite one, vertices welded by position) is a 1-cycle, so it splits into closed
// loops; a fan from each loop's centroid closes it, and the mesh with the fans is a
// closed 2-cycle whose winding number W(p) is an integer: the signed count of the
// triangles a ray from p crosses (+1 leaving along the normal). Winding numbers add over
// triangles, so w(p) = W(p) - w_fans(p), with w_fans the fans' winding number (a few
// triangles per hole; hierarchical, within WindingNumber::kExactBand of 1/2 again at
// kFineBeta, and within kFineBand of 1/2 after that the sum of every fan triangle's solid
// angle, which equals the brute force's within ~1e-10).
// A ray that passes within rounding of an edge, grazes a plane, or starts on a triangle
// is replaced by another; when three fail, WindingNumber::Inside answers. Thread-safe.
class OpenMeshInside {
 public:
  // `mesh` must be valid (mesh::Validate) and outlive this object.
  explicit OpenMeshInside(const mesh::TriangleMesh& mesh);
  ~OpenMeshInside();

  bool Inside(const Eigen::Vector3d& p) const;

  size_t fan_triangles() const { return fans_.faces.size(); }
  // False when two faces run along an edge in the same direction (the faces are not
  // consistently oriented, as in a shuffled soup): the winding number then says nothing
  // about a solid, and callers use an orientation-free test instead.
  bool oriented() const { return oriented_; }

 private:
  // Closes the ring of mesh vertices (its halfedges ring[i] -> ring[i + 1]) with fans
  // appended to fans_.
  void FanRing(const mesh::TriangleMesh& mesh, const std::vector<uint32_t>& ring);

  const mesh::TriangleMesh* mesh_;
  bool oriented_ = true;
  mesh::TriangleMesh fans_;
  std::unique_ptr<dcg_internal::TriangleBvh> closed_;  // mesh + fans
  std::unique_ptr<WindingNumber> fan_winding_;
  std::unique_ptr<WindingNumber> mesh_winding_;         // the fallback
};

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_WINDING_NUMBER_H_
