# core: mesh, elements, materials, time integration, the orchestrating simulation.
# Links only Eigen, fmt and OpenMP (STYLE.md 1); no gmsh, VTK, HDF5 or NLopt here.
file(GLOB_RECURSE LAMIFLOW_CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lamiflow_core STATIC ${LAMIFLOW_CORE_SOURCES})
target_include_directories(lamiflow_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lamiflow_core PUBLIC Eigen3::Eigen fmt::fmt OpenMP::OpenMP_CXX)
