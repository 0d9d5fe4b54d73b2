cmake_minimum_required(VERSION 3.25)
project(lamiflow VERSION 0.1.0 DESCRIPTION "Compression molding of hybrid WFT/LFT laminates" LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(LAMIFLOW_NATIVE "Optimise for the build machine's CPU (-march=native)" ON)
option(LAMIFLOW_BUILD_TESTS "Build the GoogleTest suites and benchmarks" ON)

add_compile_options(-Wall -Wextra -Wno-unused-parameter)
if(LAMIFLOW_NATIVE)
  add_compile_options($<$<COMPILE_LANGUAGE:CXX>:-march=native>)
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
