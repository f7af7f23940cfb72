# Small helpers shared by the CMakeLists of the project.

# Generates a header holding every schema/NNN_*.sql file as a string, in version order.
function(capgrasp_embed_schema)
  cmake_parse_arguments(ARG "" "OUTPUT;SOURCES" "" ${ARGN})
  file(GLOB sql_files CONFIGURE_DEPENDS ${ARG_SOURCES}/*.sql)
  list(SORT sql_files)
  add_custom_command(
    OUTPUT ${ARG_OUTPUT}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${ARG_OUTPUT} -DSOURCES=${ARG_SOURCES}
            -P ${CMAKE_SOURCE_DIR}/cmake/EmbedSchema.cmake
    DEPENDS ${sql_files} ${CMAKE_SOURCE_DIR}/cmake/EmbedSchema.cmake
    COMMENT "Embedding schema/*.sql")
endfunction()

# capgrasp_add_tool(NAME SOURCES...): a thin binary over capgrasp_common.
function(capgrasp_add_tool name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE capgrasp_common)
endfunction()
