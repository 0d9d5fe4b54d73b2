find_package(CLI11 REQUIRED)
find_package(tomlplusplus REQUIRED)
file(GLOB LAMIFLOW_APP_LIB_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
list(REMOVE_ITEM LAMIFLOW_APP_LIB_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/main.cpp)
# The app library holds the case-file reader and the commands so tests can call them; each
# command is one call into core, geometry, reports, optimize or characterize.
add_library(lamiflow_app STATIC ${LAMIFLOW_APP_LIB_SOURCES})
target_link_libraries(lamiflow_app PUBLIC lamiflow_core lamiflow_reports lamiflow_geometry lamiflow_optimize
                      lamiflow_characterize tomlplusplus::tomlplusplus CLI11::CLI11)
add_executable(lamiflow main.cpp)
target_link_libraries(lamiflow PRIVATE lamiflow_app)
