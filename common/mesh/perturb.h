// File: perturb.h
//
// The three perturbations of the LightField robustness evaluation (Chen et al. 2003,
// sec. 4.3): a random similarity transform, vertex noise, and random face deletion
// ("decimation"). Pure functions on TriangleMesh, deterministic given a seed: randomness
// comes from std::mt19937_64 (whose output sequence the C++ standard fixes) mapped to
// numbers by Lightbone's own code, never by std::*_distribution, so the same seed gives
// the same mesh with every standard library.
#ifndef LIGHTBONE_COMMON_MESH_PERTURB_H_
#define LIGHTBONE_COMMON_MESH_PERTURB_H_

#include <array>
#include <cstdint>
#include <string>
#include <string_view>

#include "absl/status/statusor.h"
#include "common/mesh/mesh.h"

namespace lightbone::mesh {

// Paper: rotations about x, y, z of 0..360 degrees, translations of -10..+10 times the
// bounding-box length per axis, and a scale factor of -10..+10.
//  - Rotation: a uniformly random rotation (a uniform random unit quaternion), which is
//    what three independent axis angles were meant to give; three uniform Euler angles
//    are not uniform on SO(3).
//  - Translation: each axis uniform in [-max_translation, +max_translation] times the
//    length of the bounding-box diagonal.
//  - Scale: magnitude log-uniform in [min_scale, max_scale] (a factor drawn uniformly
//    from -10..+10 would be near 0 too often, and 0 destroys the model). When
//    `allow_mirror` (the default, following the paper's signed factor) the sign is
//    negative with probability 1/2: the map is then a point reflection times a rotation,
//    i.e. an improper similarity that INCLUDES A MIRROR. The triangles' winding is then
//    reversed so that normals keep pointing outwards. Mirroring does not change a
//    LightField descriptor: the orthographic silhouette of the point-reflected model is
//    the original silhouette turned by 180 degrees in the image plane, and its Zernike
//    and Fourier features are rotation invariant.
struct SimilarityOptions {
  float max_translation = 10;  // bounding-box diagonals, per axis
  float min_scale = 0.1f;
  float max_scale = 10;
  bool allow_mirror = true;
};

// Paper: each vertex moved by three random numbers of -3%..+3% of "the length of the
// model's bounding box". Each coordinate of each vertex gets an independent offset
// uniform in [-amplitude, +amplitude] times a length: by default the bounding-box
// diagonal (so every coordinate moves by at most amplitude * diagonal); with
// `per_axis_extent` the box's extent along that coordinate's axis (gentler on flat and
// thin models, which stay flat).
//
// A vertex is a point of the surface, not an entry of the file: files (and the loader,
// which keeps corners apart where their normals or texture coordinates differ) often hold
// several vertices at one position, one per face or per smoothing group. With
// `move_coincident_together` (the default) vertices at bitwise the same position get the
// same offset, so the surface stays connected where it was; otherwise each vertex moves
// on its own and such seams tear open (a model stored as one quad per 4 vertices becomes
// a cloud of loose quads).
struct NoiseOptions {
  float amplitude = 0.03f;
  bool per_axis_extent = false;
  bool move_coincident_together = true;
};

// Paper: 20% of the polygons chosen at random are deleted.
struct DecimateOptions {
  double fraction = 0.2;  // in [0, 1]
};

// The parameters a RandomSimilarity drew: p' = linear * p + translation, with
// linear = scale * rotation (rotation row-major, proper, det +1; scale < 0 is a mirror).
struct SimilarityParams {
  std::array<float, 9> rotation{1, 0, 0, 0, 1, 0, 0, 0, 1};
  float scale = 1;
  Vec3 translation{0, 0, 0};
};

// Each function validates `mesh` first (InvalidArgument as Validate) and InvalidArgument
// for options out of range. Results are valid meshes.

// Applies a random similarity transform. Same faces (winding reversed when mirrored),
// same vertex count; `drawn`, when not null, receives the parameters.
absl::StatusOr<TriangleMesh> RandomSimilarity(const TriangleMesh& mesh, uint64_t seed,
                                              const SimilarityOptions& options = {},
                                              SimilarityParams* drawn = nullptr);

// Moves every vertex (every distinct position, see NoiseOptions) by independent uniform
// offsets per coordinate. Faces unchanged.
absl::StatusOr<TriangleMesh> JitterVertices(const TriangleMesh& mesh, uint64_t seed,
                                            const NoiseOptions& options = {});

// Deletes round(fraction * faces) faces chosen uniformly at random (without
// replacement), never all of them (at least one face stays), then drops the vertices no
// remaining face references (indices renumbered, order kept). The remaining faces keep
// their relative order.
absl::StatusOr<TriangleMesh> DeleteRandomFaces(const TriangleMesh& mesh, uint64_t seed,
                                               const DecimateOptions& options = {});

// The perturbations by name, for command lines: "similarity", "noise", "noise-axis"
// (noise with per_axis_extent), "decimate".
enum class Perturbation { kSimilarity, kNoise, kNoiseAxis, kDecimate };

// InvalidArgument naming the accepted names for anything else.
absl::StatusOr<Perturbation> ParsePerturbation(std::string_view name);
std::string PerturbationName(Perturbation p);

// The perturbation with its default (paper) options.
absl::StatusOr<TriangleMesh> ApplyPerturbation(Perturbation p, const TriangleMesh& mesh,
                                               uint64_t seed);

}  // namespace lightbone::mesh

#endif  // LIGHTBONE_COMMON_MESH_PERTURB_H_
