// File: signature.h
//
// A skeleton signature: a small vector, invariant to rotation, translation and uniform
// scale, that the gateway stores with each model (ModelMeta.skeleton) so that a search
// can re-rank its LightField hits by a combined distance (issue 4's optional item; the
// measurement is in BENCHMARKS.md, "A skeleton signature for retrieval").
//
//   d2      a kSignatureBins-bin histogram of the distances between kSignaturePoints
//           points spread evenly along the skeleton's polylines (by arc length), each
//           over their mean, on [0, 3) (a shape distribution of the skeleton, after
//           Osada et al.'s D2 of surfaces); the bins sum to 1.
//   scalars log(1 + end points), log(1 + joints), log(1 + independent cycles),
//           log(total polyline length / mesh diagonal), log(mean node radius / diagonal).
//
// Combined distance of a query to each of a list of candidates (the LightField search's
// top hits): d_lfd / median(d_lfd) + w x S / median(S), where S, the signature distance,
// is L1(d2) / median + beta x mean |scalar difference| / sd / median, split so that
// w = histogram : scalars as 1 : beta, every median and standard deviation taken over the
// candidate list itself (no constant fitted to any catalogue). A candidate without a
// signature takes the skeleton term at its median. Plain Eigen, no CGAL and no gRPC: the
// gateway links it.
#ifndef LIGHTBONE_COMMON_SKELETON_SIGNATURE_H_
#define LIGHTBONE_COMMON_SKELETON_SIGNATURE_H_

#include <array>
#include <cstdint>
#include <optional>
#include <vector>

#include "absl/status/statusor.h"
#include "absl/types/span.h"
#include "common/mesh/mesh.h"
#include "common/skeleton/skeleton.h"

namespace lightbone::skeleton {

inline constexpr int kSignatureBins = 16;
inline constexpr int kSignatureScalars = 5;
inline constexpr int kSignaturePoints = 256;
inline constexpr int kSignatureValues = kSignatureBins + kSignatureScalars;
// Layout version of the encoded values (SkeletonSignature.version on the wire).
inline constexpr uint32_t kSignatureVersion = 1;

struct SkeletonSignature {
  std::array<double, kSignatureBins> d2{};
  std::array<double, kSignatureScalars> scalars{};
};

// InvalidArgument when the skeleton has no length or `diagonal` (the mesh's bounding-box
// diagonal) is not positive and finite.
absl::StatusOr<SkeletonSignature> ComputeSignature(const Skeleton& s, double diagonal);
// The same with the diagonal of the bounding box of the vertices `mesh`'s faces use.
absl::StatusOr<SkeletonSignature> ComputeSignature(const Skeleton& s,
                                                   const mesh::TriangleMesh& mesh);

// d2 then scalars, as floats (the wire's repeated float).
std::vector<float> EncodeSignature(const SkeletonSignature& s);
// InvalidArgument naming the problem for another version, another length or a value that
// is not finite (or a histogram bin outside [0, 1]).
absl::StatusOr<SkeletonSignature> DecodeSignature(absl::Span<const float> values,
                                                  uint32_t version);

struct CombinedRankOptions {
  // w above: 0 = the LightField distance alone.
  double weight = 0.3;
  // beta above: the skeleton term splits histogram : scalars as 1 : beta.
  double scalar_share = 2.0;
};

struct RankCandidate {
  double lfd = 0;                                // LightField distance to the query
  const SkeletonSignature* signature = nullptr;  // null: the model has none
};

struct CombinedDistance {
  double combined = 0;
  // The candidate's skeleton term before the weight (S / median(S), 1 when it has no
  // signature).
  double skeleton = 1;
};

// Combined distances of `query` to each candidate, in the candidates' order (see the file
// comment). With options.weight == 0 the combined distance is d_lfd / median(d_lfd).
std::vector<CombinedDistance> CombinedDistances(const SkeletonSignature& query,
                                                absl::Span<const RankCandidate> candidates,
                                                const CombinedRankOptions& options);

// A LightField ranking whose first `head` candidates are re-ranked: CombinedDistances
// over those (the others do not enter its medians), and each later candidate, kept in its
// LightField order after them, gets the head's largest combined distance + d_lfd /
// median(the head's d_lfd), so that the distances still ascend along the final ranking.
// `candidates` in LightField order (ascending d_lfd); head is clamped to their count.
std::vector<CombinedDistance> RerankDistances(const SkeletonSignature& query,
                                              absl::Span<const RankCandidate> candidates,
                                              size_t head, const CombinedRankOptions& options);

}  // namespace lightbone::skeleton

#endif  // LIGHTBONE_COMMON_SKELETON_SIGNATURE_H_
