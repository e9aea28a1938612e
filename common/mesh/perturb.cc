// File: perturb.cc
#include "common/mesh/perturb.h"

#include <algorithm>
#include <array>
#include <cstring>
#include <cmath>
#include <numeric>
#include <random>
#include <utility>
#include <vector>

#include "absl/container/flat_hash_map.h"
#include "absl/strings/str_cat.h"

namespace lightbone::mesh {
namespace {

// A position's bits, so that -0 and +0 (and distinct NaN payloads, which Validate has
// refused anyway) are told apart exactly as the file stored them.
std::array<uint32_t, 3> BitsOf(const Vec3& p) {
  std::array<uint32_t, 3> bits;
  for (int k = 0; k < 3; ++k) std::memcpy(&bits[k], &p[k], sizeof(float));
  return bits;
}

// Uniform numbers from mt19937_64's fixed output sequence, mapped by our own code.
class Random {
 public:
  explicit Random(uint64_t seed) : engine_(seed) {}

  // Uniform in [0, 1) with 53 random bits.
  double Unit() { return static_cast<double>(engine_() >> 11) * 0x1.0p-53; }

  // Uniform in [-1, 1).
  double Signed() { return 2 * Unit() - 1; }

  // Uniform in [0, n) for n > 0, by rejection (no modulo bias).
  uint64_t Below(uint64_t n) {
    const uint64_t threshold = (0 - n) % n;  // 2^64 mod n
    while (true) {
      const uint64_t x = engine_();
      if (x >= threshold) return x % n;
    }
  }

 private:
  std::mt19937_64 engine_;
};

double DiagonalLength(const TriangleMesh& mesh) {
  const Bounds b = ComputeBounds(mesh);
  double d2 = 0;
  for (int k = 0; k < 3; ++k) {
    const double d = double(b.max[k]) - b.min[k];
    d2 += d * d;
  }
  return std::sqrt(d2);
}

bool Finite(double x) { return std::isfinite(x); }

}  // namespace

absl::StatusOr<TriangleMesh> RandomSimilarity(const TriangleMesh& mesh, uint64_t seed,
                                              const SimilarityOptions& options,
                                              SimilarityParams* drawn) {
  if (absl::Status s = Validate(mesh); !s.ok()) return s;
  if (!Finite(options.max_translation) || options.max_translation < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("max_translation must be finite and >= 0, got ", options.max_translation));
  }
  if (!Finite(options.min_scale) || !Finite(options.max_scale) || !(options.min_scale > 0) ||
      options.min_scale > options.max_scale) {
    return absl::InvalidArgumentError(absl::StrCat("scale range must satisfy 0 < min <= max, got [",
                                                   options.min_scale, ", ", options.max_scale,
                                                   "]"));
  }
  Random random(seed);
  // A uniform unit quaternion: a uniform point of the 4-ball (by rejection), normalized.
  // Only +, * and sqrt: identical on every IEEE platform.
  double q[4];
  double n2 = 0;
  do {
    n2 = 0;
    for (double& c : q) {
      c = random.Signed();
      n2 += c * c;
    }
  } while (n2 > 1 || n2 < 1e-6);
  const double inv = 1 / std::sqrt(n2);
  const double w = q[0] * inv, x = q[1] * inv, y = q[2] * inv, z = q[3] * inv;
  const double r[9] = {1 - 2 * (y * y + z * z), 2 * (x * y - w * z),     2 * (x * z + w * y),
                       2 * (x * y + w * z),     1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
                       2 * (x * z - w * y),     2 * (y * z + w * x),     1 - 2 * (x * x + y * y)};
  const double lo = std::log(double(options.min_scale));
  const double hi = std::log(double(options.max_scale));
  double scale = std::exp(lo + random.Unit() * (hi - lo));
  const bool mirror = options.allow_mirror && random.Unit() < 0.5;
  if (mirror) scale = -scale;
  const double diagonal = DiagonalLength(mesh);
  double t[3];
  for (double& c : t) c = random.Signed() * options.max_translation * diagonal;

  TriangleMesh out;
  out.vertices.resize(mesh.vertices.size());
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    const Vec3& p = mesh.vertices[v];
    for (int row = 0; row < 3; ++row) {
      const double rotated = r[3 * row] * p[0] + r[3 * row + 1] * p[1] + r[3 * row + 2] * p[2];
      out.vertices[v][row] = static_cast<float>(scale * rotated + t[row]);
    }
  }
  out.faces = mesh.faces;
  if (mirror) {
    for (Face& f : out.faces) std::swap(f[1], f[2]);
  }
  if (drawn != nullptr) {
    for (int i = 0; i < 9; ++i) drawn->rotation[i] = static_cast<float>(r[i]);
    drawn->scale = static_cast<float>(scale);
    for (int k = 0; k < 3; ++k) drawn->translation[k] = static_cast<float>(t[k]);
  }
  return out;
}

absl::StatusOr<TriangleMesh> JitterVertices(const TriangleMesh& mesh, uint64_t seed,
                                            const NoiseOptions& options) {
  if (absl::Status s = Validate(mesh); !s.ok()) return s;
  if (!Finite(options.amplitude) || options.amplitude < 0) {
    return absl::InvalidArgumentError(
        absl::StrCat("noise amplitude must be finite and >= 0, got ", options.amplitude));
  }
  Random random(seed);
  double a[3];
  const Bounds b = ComputeBounds(mesh);
  const double diagonal = DiagonalLength(mesh);
  for (int k = 0; k < 3; ++k) {
    a[k] = options.amplitude * (options.per_axis_extent ? double(b.max[k]) - b.min[k] : diagonal);
  }
  TriangleMesh out = mesh;
  // The offsets are drawn in vertex order, one triple per distinct position (at its first
  // vertex), so a mesh without coincident vertices gets the same offsets either way.
  absl::flat_hash_map<std::array<uint32_t, 3>, Vec3> moved;
  for (Vec3& p : out.vertices) {
    const Vec3 original = p;
    if (options.move_coincident_together) {
      auto it = moved.find(BitsOf(original));
      if (it != moved.end()) {
        p = it->second;
        continue;
      }
    }
    for (int k = 0; k < 3; ++k) p[k] = static_cast<float>(p[k] + random.Signed() * a[k]);
    if (options.move_coincident_together) moved.emplace(BitsOf(original), p);
  }
  return out;
}

absl::StatusOr<TriangleMesh> DeleteRandomFaces(const TriangleMesh& mesh, uint64_t seed,
                                               const DecimateOptions& options) {
  if (absl::Status s = Validate(mesh); !s.ok()) return s;
  if (!(options.fraction >= 0 && options.fraction <= 1)) {
    return absl::InvalidArgumentError(
        absl::StrCat("decimation fraction must be in [0, 1], got ", options.fraction));
  }
  const size_t faces = mesh.faces.size();
  size_t remove = static_cast<size_t>(std::llround(options.fraction * double(faces)));
  remove = std::min(remove, faces - 1);  // Validate guarantees faces >= 1
  // Partial Fisher-Yates: the first `remove` entries become a uniform random subset.
  std::vector<uint32_t> order(faces);
  std::iota(order.begin(), order.end(), 0u);
  Random random(seed);
  for (size_t i = 0; i < remove; ++i) {
    const size_t j = i + static_cast<size_t>(random.Below(faces - i));
    std::swap(order[i], order[j]);
  }
  std::vector<bool> deleted(faces, false);
  for (size_t i = 0; i < remove; ++i) deleted[order[i]] = true;

  constexpr uint32_t kUnused = ~uint32_t{0};
  std::vector<uint32_t> new_index(mesh.vertices.size(), kUnused);
  TriangleMesh out;
  out.faces.reserve(faces - remove);
  for (size_t f = 0; f < faces; ++f) {
    if (deleted[f]) continue;
    Face face = mesh.faces[f];
    for (uint32_t& i : face) {
      if (new_index[i] == kUnused) new_index[i] = 0;  // mark; numbered below in order
    }
    out.faces.push_back(face);
  }
  uint32_t next = 0;
  for (size_t v = 0; v < mesh.vertices.size(); ++v) {
    if (new_index[v] == kUnused) continue;
    new_index[v] = next++;
    out.vertices.push_back(mesh.vertices[v]);
  }
  for (Face& face : out.faces) {
    for (uint32_t& i : face) i = new_index[i];
  }
  return out;
}

absl::StatusOr<Perturbation> ParsePerturbation(std::string_view name) {
  if (name == "similarity") return Perturbation::kSimilarity;
  if (name == "noise") return Perturbation::kNoise;
  if (name == "noise-axis") return Perturbation::kNoiseAxis;
  if (name == "decimate") return Perturbation::kDecimate;
  return absl::InvalidArgumentError(absl::StrCat("unknown perturbation '", std::string(name),
                                                 "' (similarity, noise, noise-axis or decimate)"));
}

std::string PerturbationName(Perturbation p) {
  switch (p) {
    case Perturbation::kSimilarity:
      return "similarity";
    case Perturbation::kNoise:
      return "noise";
    case Perturbation::kNoiseAxis:
      return "noise-axis";
    case Perturbation::kDecimate:
      return "decimate";
  }
  return "unknown";
}

absl::StatusOr<TriangleMesh> ApplyPerturbation(Perturbation p, const TriangleMesh& mesh,
                                               uint64_t seed) {
  switch (p) {
    case Perturbation::kSimilarity:
      return RandomSimilarity(mesh, seed);
    case Perturbation::kNoise:
      return JitterVertices(mesh, seed);
    case Perturbation::kNoiseAxis: {
      NoiseOptions options;
      options.per_axis_extent = true;
      return JitterVertices(mesh, seed, options);
    }
    case Perturbation::kDecimate:
      return DeleteRandomFaces(mesh, seed);
  }
  return absl::InvalidArgumentError("unknown perturbation");
}

}  // namespace lightbone::mesh
