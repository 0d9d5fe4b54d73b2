# core: mesh, elements, materials, time integration, the orchestrating simulation.
# Links only Eigen, fmt and OpenMP (STYLE.md 1); no gmsh, VTK, HDF5 or NLopt here.
file(GLOB_RECURSE LAMIFLOW_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER LAMIFLOW_CORE_SOURCES EXCLUDE REGEX "_avx512\\.cpp$")
add_library(lamiflow_core STATIC ${LAMIFLOW_CORE_SOURCES})
target_include_directories(lamiflow_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamiflow_core PUBLIC Eigen3::Eigen fmt::fmt OpenMP::OpenMP_CXX)

# AVX-512 element kernels (core/element/chunk_kernels.hpp): one object compiled for
# x86-64-v4, chosen at run time where the CPU has AVX-512. Not made when the build's own ISA
# already is AVX-512 or the compiler cannot target it.
include(CheckCXXSourceCompiles)
set(CMAKE_REQUIRED_FLAGS "-march=${LAMIFLOW_ARCH}")
check_cxx_source_compiles("#if defined(__AVX512F__)\nint main() { return 0; }\n#else\n#error no\n#endif" LAMIFLOW_BUILD_ISA_IS_AVX512)
set(CMAKE_REQUIRED_FLAGS "-march=x86-64-v4")
check_cxx_source_compiles("#if defined(__AVX512F__) && defined(__x86_64__)\nint main() { return 0; }\n#else\n#error no\n#endif" LAMIFLOW_CAN_AVX512)
unset(CMAKE_REQUIRED_FLAGS)
option(LAMIFLOW_AVX512_KERNELS "Add AVX-512 element kernels chosen at run time" ON)
if(LAMIFLOW_AVX512_KERNELS AND LAMIFLOW_CAN_AVX512 AND NOT LAMIFLOW_BUILD_ISA_IS_AVX512)
  add_library(lamiflow_kernels_avx512 OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/element/isa/chunk_kernels_avx512.cpp)
  target_include_directories(lamiflow_kernels_avx512 PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_libraries(lamiflow_kernels_avx512 PRIVATE Eigen3::Eigen fmt::fmt OpenMP::OpenMP_CXX)
  # Last on the line, so it overrides the build's -march.
  target_compile_options(lamiflow_kernels_avx512 PRIVATE -march=x86-64-v4)
  target_sources(lamiflow_core PRIVATE $<TARGET_OBJECTS:lamiflow_kernels_avx512>)
  target_compile_definitions(lamiflow_core PRIVATE LAMIFLOW_AVX512_KERNELS=1)
  message(STATUS "lamiflow: AVX-512 element kernels added (chosen at run time)")
endif()

# A sanitizer build (LAMIFLOW_SANITIZE, .ci/sanitize) leaves the two element-kernel units
# uninstrumented: their SIMD templates take over 8 minutes each to compile with ASan on 2 cores
# (seconds without), and they only compute on arrays sized by the mesh, which the instrumented
# code around them allocates and checks.
if(LAMIFLOW_SANITIZE)
  set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/element/isa/chunk_kernels_build.cpp PROPERTIES COMPILE_OPTIONS "-fno-sanitize=all")
  if(TARGET lamiflow_kernels_avx512)
    set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/element/isa/chunk_kernels_avx512.cpp TARGET_DIRECTORY lamiflow_kernels_avx512
                                PROPERTIES COMPILE_OPTIONS "-fno-sanitize=all")
  endif()
endif()
