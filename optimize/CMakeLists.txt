# optimize: calibration of case parameters against measurements with NLopt (README "Material
# characterization"); NLopt stays PRIVATE to this library (STYLE.md 1).
find_package(NLopt REQUIRED)
file(GLOB_RECURSE SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lamiflow_optimize STATIC ${SRC})
target_link_libraries(lamiflow_optimize PUBLIC lamiflow_core PRIVATE NLopt::nlopt fmt::fmt)
