# reports: results files (HDF5), metrics and the feasibility verdict, VTK files, offscreen
# images (VTK through OSMesa) and the HTML report. HDF5, VTK, OSMesa and toml++ are PRIVATE.
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(tomlplusplus REQUIRED)
find_package(nlohmann_json REQUIRED)
# CalculiX for `lamiflow structure` (reports/structural_solve.hpp): the ccx found here is the
# default, $LAMIFLOW_CCX overrides it at run time (Debian package calculix-ccx).
find_program(LAMIFLOW_CCX_EXECUTABLE ccx)
if(NOT LAMIFLOW_CCX_EXECUTABLE)
  set(LAMIFLOW_CCX_EXECUTABLE "")
endif()
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel CommonColor FiltersCore FiltersSources
             FiltersGeneral FiltersGeometry IOXML IOImage RenderingCore RenderingOpenGL2 RenderingAnnotation
             RenderingFreeType InteractionStyle)
find_library(LAMIFLOW_OSMESA_LIBRARY OSMesa REQUIRED)
find_path(LAMIFLOW_OSMESA_INCLUDE_DIR GL/osmesa.h REQUIRED)

file(GLOB_RECURSE LAMIFLOW_REPORTS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lamiflow_reports STATIC ${LAMIFLOW_REPORTS_SOURCES})
target_link_libraries(lamiflow_reports PUBLIC lamiflow_core
  PRIVATE hdf5::hdf5 tomlplusplus::tomlplusplus nlohmann_json::nlohmann_json
          VTK::CommonCore VTK::CommonDataModel VTK::CommonColor VTK::FiltersCore VTK::FiltersSources
          VTK::FiltersGeneral VTK::FiltersGeometry VTK::IOXML VTK::IOImage VTK::RenderingCore
          VTK::RenderingOpenGL2 VTK::RenderingAnnotation VTK::RenderingFreeType VTK::InteractionStyle)
target_include_directories(lamiflow_reports PRIVATE ${LAMIFLOW_OSMESA_INCLUDE_DIR})
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/structural_solve.cpp PROPERTIES
  COMPILE_DEFINITIONS "LAMIFLOW_CCX_DEFAULT=\"${LAMIFLOW_CCX_EXECUTABLE}\"")
# VTK's object factories (OpenGL2 mappers, FreeType text) register through autoinit; without
# it rendering crashes (the Debian packages measured; see reports/README.md).
vtk_module_autoinit(TARGETS lamiflow_reports MODULES VTK::RenderingOpenGL2 VTK::RenderingFreeType
                    VTK::InteractionStyle VTK::RenderingCore)

# Offscreen OpenGL (reports/offscreen_gl.hpp): libOSMesa must be loaded (it is only reached
# through OSMesaGetProcAddress, so --no-as-needed) and every executable that links this
# library must export the GLX shims of offscreen_gl.cpp so that Debian's GLEW finds them
# (a dynamic list: only those five symbols, not the whole executable).
target_link_libraries(lamiflow_reports INTERFACE "-Wl,--no-as-needed" ${LAMIFLOW_OSMESA_LIBRARY} "-Wl,--as-needed")
target_link_options(lamiflow_reports INTERFACE "LINKER:--dynamic-list=${CMAKE_CURRENT_SOURCE_DIR}/glx_exports.list")

# The report templates are built into the library (.incbin in report_templates.cpp).
set(LAMIFLOW_REPORT_TEMPLATE_DIR ${PROJECT_SOURCE_DIR}/templates/report)
target_compile_definitions(lamiflow_reports PRIVATE LAMIFLOW_REPORT_TEMPLATE_DIR="${LAMIFLOW_REPORT_TEMPLATE_DIR}")
set(LAMIFLOW_REPORT_TEMPLATE_FILES index.html report.css report.js chart.umd.min.js chart.js.LICENSE.md view3d.js vtk.js
    vtk.js.LICENSE.md)
list(TRANSFORM LAMIFLOW_REPORT_TEMPLATE_FILES PREPEND ${LAMIFLOW_REPORT_TEMPLATE_DIR}/)
set_source_files_properties(${CMAKE_CURRENT_SOURCE_DIR}/report_templates.cpp PROPERTIES OBJECT_DEPENDS "${LAMIFLOW_REPORT_TEMPLATE_FILES}")
