# lightbone_implicit: RBF implicit surfaces (dense and partition-of-unity solvers), grid
# sampling, cross-section images and marching tetrahedra. Eigen + OpenCV (PNG only).
set(LIGHTBONE_IMPLICIT_SRCS rbf.cc cholesky_avx2.cc cholesky_avx512.cc)
foreach(src marching_cubes.cc sampling.cc)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${src})
    list(APPEND LIGHTBONE_IMPLICIT_SRCS ${src})
  endif()
endforeach()
add_library(lightbone_implicit ${LIGHTBONE_IMPLICIT_SRCS})
target_include_directories(lightbone_implicit PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lightbone_implicit
  PUBLIC lightbone_mesh lightbone_base Eigen3::Eigen absl::status absl::statusor Threads::Threads
  PRIVATE absl::strings opencv_imgcodecs opencv_imgproc opencv_core)
# The kernel sums are the hot loops: let sqrt vectorize.
target_compile_options(lightbone_implicit PRIVATE -O3 -fno-math-errno)
# The dense RBF solve's Cholesky in AVX2 + FMA (called only after a CPU check; see the file).
set_source_files_properties(cholesky_avx2.cc PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma")
# The mixed-precision solve again for AVX-512 CPUs (16-wide float kernels; see the file).
set_source_files_properties(cholesky_avx512.cc PROPERTIES
  COMPILE_OPTIONS "-mavx2;-mfma;-mavx512f;-mavx512vl;-mavx512dq;-mavx512bw;-Wno-maybe-uninitialized")
# (GCC 12 warns inside its own AVX-512 intrinsics as Eigen uses them.)
