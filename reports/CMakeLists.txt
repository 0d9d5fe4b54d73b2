# reports: results files (HDF5) and, later, VTK files, images and HTML reports.
find_package(HDF5 REQUIRED COMPONENTS C)
file(GLOB_RECURSE LAMIFLOW_REPORTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lamiflow_reports STATIC ${LAMIFLOW_REPORTS_SOURCES})
target_link_libraries(lamiflow_reports PUBLIC lamiflow_core PRIVATE hdf5::hdf5)
