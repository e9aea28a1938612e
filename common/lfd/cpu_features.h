// File: cpu_features.h
//
// Run-time SIMD dispatch shared by the matching code (common/lfd) and the index
// (common/index): which instruction sets the CPU has, and the environment switches that
// force the portable paths (for tests that compare them and for old CPUs).
#ifndef LIGHTBONE_COMMON_LFD_CPU_FEATURES_H_
#define LIGHTBONE_COMMON_LFD_CPU_FEATURES_H_

#include <cstdlib>

namespace lightbone::lfd {

// True when the environment variable `name` is set to anything but "" or "0".
inline bool DisabledByEnv(const char* name) {
  const char* v = std::getenv(name);
  return v != nullptr && *v != '\0' && !(v[0] == '0' && v[1] == '\0');
}

inline bool CpuHasAvx2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("avx2") != 0;
}

inline bool CpuHasSse2() {
  __builtin_cpu_init();
  return __builtin_cpu_supports("sse2") != 0;
}

}  // namespace lightbone::lfd

#endif  // LIGHTBONE_COMMON_LFD_CPU_FEATURES_H_
