# geometry: parametric tray molds and laminate charges meshed with gmsh (OCC kernel).
# gmsh has no CMake config file on Debian 12: an IMPORTED target from its header and library.
find_path(GMSH_INCLUDE_DIR gmsh.h REQUIRED)
find_library(GMSH_LIBRARY gmsh REQUIRED)
add_library(lamiflow_gmsh INTERFACE IMPORTED GLOBAL)  # GLOBAL: the unit tests write CAD files with it
target_include_directories(lamiflow_gmsh INTERFACE ${GMSH_INCLUDE_DIR})
target_link_libraries(lamiflow_gmsh INTERFACE ${GMSH_LIBRARY})
file(GLOB_RECURSE LAMIFLOW_GEOMETRY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lamiflow_geometry STATIC ${LAMIFLOW_GEOMETRY_SOURCES})
target_link_libraries(lamiflow_geometry PUBLIC lamiflow_core PRIVATE lamiflow_gmsh)
