# geometry: see README (planned; built only when it has sources).
file(GLOB_RECURSE SRC CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(SRC)
  add_library(lamiflow_geometry STATIC ${SRC})
  target_link_libraries(lamiflow_geometry PUBLIC lamiflow_core)
endif()
