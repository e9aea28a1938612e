// File: cholesky_avx2.cc
//
// Compiled with -mavx2 -mfma (common/implicit/CMakeLists.txt): Eigen's blocked LLT then
// runs 4-wide FMA kernels, 2.5-3.5x the baseline (SSE2) build on the dense RBF systems
// (n = 400-2,000), and 8-wide ones in float (the mixed-precision solve).
//
// Nothing here may instantiate a template outside Eigen (std::vector and the like would
// be weak symbols shared with the baseline build, see below): buffers come from the caller.
//
// One-definition hazard: Eigen is header-only, so its template instantiations are weak
// symbols that the linker merges across translation units; if this file's AVX2 copies
// shared names with the baseline copies elsewhere, either could end up called from
// anywhere. Renaming Eigen's namespace for this file alone keeps every one of its
// symbols distinct (`nm -C` on the object lists no weak symbol outside
// lightbone_eigen_avx2). CpuHasAvx2Fma() lives in rbf.cc: code built here may use AVX
// encodings anywhere, so nothing here may run before that check.
#define Eigen lightbone_eigen_avx2
#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <Eigen/LU>
#undef Eigen

#include "common/implicit/cholesky_avx2.h"

#include <cmath>

namespace lightbone::implicit {

#define LB_EIGEN_NS lightbone_eigen_avx2
#define LB_CHOLESKY_FN CholeskySolveAvx2
#define LB_SADDLE_FN SaddleSolveMixedAvx2
#define LB_SADDLE_OP_FN SaddleSolveMixedOpAvx2
#define LB_SADDLE_STORED StoredMatrixAvx2
#include "common/implicit/saddle_mixed.inc"
#undef LB_SADDLE_STORED
#undef LB_SADDLE_OP_FN
#undef LB_SADDLE_FN
#undef LB_CHOLESKY_FN
#undef LB_EIGEN_NS

}  // namespace lightbone::implicit
