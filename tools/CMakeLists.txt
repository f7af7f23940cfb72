# Each tools/capgrasp-NAME.cc is one thin binary, capgrasp-NAME.
file(GLOB tool_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/capgrasp-*.cc)
foreach(src ${tool_sources})
  get_filename_component(name ${src} NAME_WE)
  capgrasp_add_tool(${name} ${src})
endforeach()
