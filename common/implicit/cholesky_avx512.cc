// File: cholesky_avx512.cc
//
// The mixed-precision RBF saddle solve (cholesky_avx2.h) built for AVX-512 (-mavx512f,vl,
// dq,bw, common/implicit/CMakeLists.txt): Eigen's float LLT then runs 16-wide kernels,
// 1.7x the AVX2 build's on the 2,000-constraint systems (0.0165 vs 0.0276 s thread CPU on
// the hand's), and the double LLT (the fallback) 1.45x (0.043 vs 0.064 s on handle's
// system). The same one-definition precaution as cholesky_avx2.cc: Eigen under a
// namespace name of its own (lightbone_eigen_avx512), no other template instantiated
// here, and nothing here runs before rbf.cc's CPU check.
#define Eigen lightbone_eigen_avx512
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#undef Eigen

#include "common/implicit/cholesky_avx2.h"

#include <cmath>

namespace lightbone::implicit {

#define LB_EIGEN_NS lightbone_eigen_avx512
#define LB_CHOLESKY_FN CholeskySolveAvx512
#define LB_SADDLE_FN SaddleSolveMixedAvx512
#define LB_SADDLE_OP_FN SaddleSolveMixedOpAvx512
#define LB_SADDLE_STORED StoredMatrixAvx512
#include "common/implicit/saddle_mixed.inc"
#undef LB_SADDLE_STORED
#undef LB_SADDLE_OP_FN
#undef LB_SADDLE_FN
#undef LB_CHOLESKY_FN
#undef LB_EIGEN_NS

}  // namespace lightbone::implicit
