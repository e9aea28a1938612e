// File: cholesky_avx2.h
//
// The dense RBF solve's Cholesky factorization with AVX2 + FMA code (Eigen's LLT compiled
// for AVX2 in a translation unit of its own, cholesky_avx2.cc), for rbf.cc. Call only when
// CpuHasAvx2Fma() is true; the rest of Lightbone is built for the baseline x86-64.
#ifndef LIGHTBONE_COMMON_IMPLICIT_CHOLESKY_AVX2_H_
#define LIGHTBONE_COMMON_IMPLICIT_CHOLESKY_AVX2_H_

namespace lightbone::implicit {

// True when the CPU runs AVX2 and FMA instructions (defined in rbf.cc, a baseline unit).
bool CpuHasAvx2Fma();

// `a`: a column-major n x n symmetric matrix of which only the lower triangle is read;
// it is overwritten by its Cholesky factor L (A = L L^T). `b`: a column-major n x k
// matrix, overwritten by A^-1 B. False (and `b` untouched) when A is not numerically
// positive definite.
bool CholeskySolveAvx2(double* a, long n, double* b, long k);

// What SaddleSolveMixedAvx2 (or ...Avx512) did.
struct MixedSolveReport {
  bool float_factor = false;   // the float factorization succeeded
  bool converged = false;      // the refinement reached double accuracy (result written)
  int refinements = 0;         // refinement steps taken
  double last_correction = 0;  // relative size of the last correction (d, worst of d and s)
};

// The RBF system with a linear polynomial, [A P; P^T 0] [d; s] = [h; 0] (A: n x n
// symmetric positive definite, column-major, only its lower triangle read and never
// written; P: n x 4 column-major; h: n), in mixed precision. A is rounded to float into
// `work` (n x n floats, the caller's buffer) and factored there with 8-wide AVX2 FMA
// kernels (about twice as fast as in double; 16-wide in the AVX-512 build); that factor
// and the 4 x 4 Schur complement of the polynomial give a first solution and then
// corrections of the double residual,
// (d, s) += M^-1 ([h; 0] - K [d; s]), K the double system and M its float-factored copy.
// Each step shrinks the error by about cond(A) x float's epsilon (1e-3 on the RBF
// systems, cond ~1e6) and costs one pass over A and one over the factor. It stops when the
// estimated error after a step (its correction x the correction's ratio to the previous
// one) is below 1e-11 of d and s, i.e. at the double solve's own accuracy (its error is
// ~cond x double's epsilon), or at the residual's rounding floor (corrections stop
// shrinking) if below 1e-9. True: converged, d (n) and s (4) written. False: the float
// factor failed or the refinement did not converge (A too ill-conditioned for float);
// the caller then solves in double; d, s untouched.
bool SaddleSolveMixedAvx2(const double* a, long n, const double* p, const double* h,
                          float* work, double* d, double* s, MixedSolveReport* report);

// r -= A x for the n x n matrix A that `context` describes (x, r: n doubles).
using SubtractProductFn = void (*)(const void* context, const double* x, double* r);

// SaddleSolveMixedAvx2 without the double matrix: `work` holds the lower triangle of A
// rounded to float on entry (n x n column-major; the strictly upper part is neither read
// nor written, so its pages need never be touched) and is factored in place, and every
// refinement step gets the double residual from subtract_product (A applied without being
// stored: the dense fit recomputes its kernel values, saving the n x n double matrix).
bool SaddleSolveMixedOpAvx2(SubtractProductFn subtract_product, const void* context, long n,
                            const double* p, const double* h, float* work, double* d,
                            double* s, MixedSolveReport* report);

// The same three built for AVX-512 (cholesky_avx512.cc; 8-wide double and 16-wide float
// kernels). Call only when CpuHasAvx512() is true.
bool CholeskySolveAvx512(double* a, long n, double* b, long k);
bool SaddleSolveMixedAvx512(const double* a, long n, const double* p, const double* h,
                            float* work, double* d, double* s, MixedSolveReport* report);
bool SaddleSolveMixedOpAvx512(SubtractProductFn subtract_product, const void* context, long n,
                              const double* p, const double* h, float* work, double* d,
                              double* s, MixedSolveReport* report);

// True when the CPU runs AVX-512 F, VL, DQ and BW on top of AVX2 + FMA and the environment
// does not set LIGHTBONE_NO_AVX512 (to compare the paths on one machine); in rbf.cc.
bool CpuHasAvx512();

}  // namespace lightbone::implicit

#endif  // LIGHTBONE_COMMON_IMPLICIT_CHOLESKY_AVX2_H_
