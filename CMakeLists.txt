cmake_minimum_required(VERSION 3.25)
project(lamiflow VERSION 0.1.0 DESCRIPTION "Compression molding of hybrid WFT/LFT laminates" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Target ISA. Not -march=native: Debian 12's g++ 12.2 miscompiles with AVX-512 enabled
# (-mavx512f, -march=x86-64-v4 or native on AVX-512 CPUs), even at -O1: the aggregate
# `std::vector<double> v{0.5, 0.5, 0, 0, 0, 0}` inside a struct is stored as four 0.5s (a
# vpbroadcastq of the first element; core/README.md "Known limitations"). x86-64-v3 (AVX2 + FMA) is
# the widest level that compiles correctly here.
set(LAMIFLOW_ARCH "x86-64-v3" CACHE STRING "Value of -march (empty: compiler default)")
option(LAMIFLOW_BUILD_TESTS "Build the GoogleTest suites and benchmarks" ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
# AddressSanitizer and UndefinedBehaviorSanitizer on every target of this build (.ci/sanitize).
option(LAMIFLOW_SANITIZE "Build with -fsanitize=address,undefined" OFF)
if(LAMIFLOW_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()
if(LAMIFLOW_ARCH)
  add_compile_options(-march=${LAMIFLOW_ARCH})
endif()
# No -ffast-math: the solver relies on IEEE NaN/Inf checks to stop unstable runs.
add_compile_options($<$<CONFIG:Release>:-fno-math-errno>)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(OpenMP REQUIRED)
find_package(fmt REQUIRED)

add_subdirectory(core)
add_subdirectory(reports)
add_subdirectory(geometry)
add_subdirectory(optimize)
add_subdirectory(app)

if(LAMIFLOW_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
