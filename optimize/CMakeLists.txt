# optimize: the outer loops on the solver. Calibration of case parameters against measurements
# with NLopt (minimize, squeeze_*), the studies (study/: plans, point runs, cache, MPI,
# multi-fidelity; optimize/README.md) and the accuracy sweeps (bench/: squeeze, reduced
# carrier, stability). The characterization tools are a library of their own
# (characterize/). NLopt, toml++, nlohmann_json and MPI stay PRIVATE to this folder (STYLE.md 1).
find_package(NLopt REQUIRED)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
file(GLOB_RECURSE SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(FILTER SRC EXCLUDE REGEX "/characterize/")
add_library(lamiflow_optimize STATIC ${SRC})
target_link_libraries(lamiflow_optimize PUBLIC lamiflow_core lamiflow_geometry lamiflow_reports
                      PRIVATE NLopt::nlopt fmt::fmt tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json)
# Studies: `lamiflow doe` shares its cases over MPI ranks when started by mpirun; MPI is
# optional (Debian's OpenMPI: libopenmpi-dev, openmpi-bin).
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  target_compile_definitions(lamiflow_optimize PRIVATE LAMIFLOW_HAVE_MPI)
  target_link_libraries(lamiflow_optimize PRIVATE MPI::MPI_CXX)
  message(STATUS "lamiflow doe: MPI support (${MPI_CXX_LIBRARIES})")
else()
  message(STATUS "lamiflow doe: MPI not found, no MPI support (install libopenmpi-dev and openmpi-bin: scripts/setup.sh)")
endif()

add_subdirectory(characterize)
