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

}  // namespace lightbone::implicit

#endif  // LIGHTBONE_COMMON_IMPLICIT_CHOLESKY_AVX2_H_
