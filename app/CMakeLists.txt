find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
file(GLOB LAMIFLOW_APP_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM LAMIFLOW_APP_LIB_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
# The app library holds the case-file reader and the commands so tests can call them.
add_library(lamiflow_app STATIC ${LAMIFLOW_APP_LIB_SOURCES})
target_link_libraries(lamiflow_app PUBLIC lamiflow_core lamiflow_reports lamiflow_geometry tomlplusplus::tomlplusplus CLI11::CLI11)
target_link_libraries(lamiflow_app PUBLIC lamiflow_optimize)
# Material characterization (app/*_tool.cpp): image readers for `lamiflow track`, JSON output.
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel IOImage)
find_package(nlohmann_json REQUIRED)
target_link_libraries(lamiflow_app PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::IOImage nlohmann_json::nlohmann_json)
add_executable(lamiflow main.cpp)
target_link_libraries(lamiflow PRIVATE lamiflow_app)
# Studies (app/study*.cpp): `lamiflow doe` shares its cases over MPI ranks when started by
# mpirun; MPI is optional (Debian's OpenMPI: libopenmpi-dev, openmpi-bin).
find_package(MPI COMPONENTS CXX QUIET)
if(MPI_CXX_FOUND)
  target_compile_definitions(lamiflow_app PRIVATE LAMIFLOW_HAVE_MPI)
  target_link_libraries(lamiflow_app PRIVATE MPI::MPI_CXX)
  message(STATUS "lamiflow doe: MPI support (${MPI_CXX_LIBRARIES})")
else()
  message(STATUS "lamiflow doe: MPI not found, no MPI support (install libopenmpi-dev and openmpi-bin: scripts/setup.sh)")
endif()
