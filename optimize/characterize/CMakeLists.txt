# characterize: material characterization (optimize/README.md "Material characterization"):
# rheometer, tensile, 2-point tracking, adaptive kappa, homogeneous orientation. Fitting and
# identification loops on the NLopt minimiser of optimize/, hence beside it; a library of its
# own so that the studies do not carry image readers. VTK (image files) is PRIVATE.
find_package(VTK 9.1 REQUIRED COMPONENTS CommonCore CommonDataModel IOImage)
find_package(nlohmann_json REQUIRED)
# PNG and JPEG are decoded with libpng and libjpeg themselves (their error handlers: a
# truncated file is an error, not a crash; track_tool.cpp).
find_package(PNG REQUIRED)
find_package(JPEG REQUIRED)
file(GLOB SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_library(lamiflow_characterize STATIC ${SRC})
target_link_libraries(lamiflow_characterize PUBLIC lamiflow_core lamiflow_optimize lamiflow_reports
                      PRIVATE VTK::CommonCore VTK::CommonDataModel VTK::IOImage nlohmann_json::nlohmann_json PNG::PNG JPEG::JPEG)
