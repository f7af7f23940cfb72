# Small helpers shared by the CMakeLists of the project.

# Generates a header holding every schema/NNN_*.sql file as a string, in version order.
function(capgrasp_embed_schema)
  cmake_parse_arguments(ARG "" "OUTPUT;SOURCES" "" ${ARGN})
  file(GLOB sql_files CONFIGURE_DEPENDS ${ARG_SOURCES}/*.sql)
  list(SORT sql_files)
  # The list itself is a dependency: removing a migration (switching branches) must regenerate
  # the header too, and only a changed list touches the file.
  set(list_file ${ARG_OUTPUT}.sources)
  string(REPLACE ";" "\n" sql_list "${sql_files}")
  file(CONFIGURE OUTPUT ${list_file} CONTENT "${sql_list}\n")
  add_custom_command(
    OUTPUT ${ARG_OUTPUT}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${ARG_OUTPUT} -DSOURCES=${ARG_SOURCES}
            -P ${CMAKE_SOURCE_DIR}/cmake/EmbedSchema.cmake
    DEPENDS ${sql_files} ${list_file} ${CMAKE_SOURCE_DIR}/cmake/EmbedSchema.cmake
    COMMENT "Embedding schema/*.sql")
endfunction()

# capgrasp_add_module(NAME [DEPS module...] [LIBS target...] [PRIVATE_LIBS target...]
#                     [SOURCES extra...] [PRIVATE_INCLUDES dir...] [PRIVATE_DEFINITIONS def...])
#
# One library per folder common/capgrasp/NAME/ (every *.cc in it), target capgrasp_NAME, added
# to the aggregate capgrasp_common that binaries and tests link. DEPS are modules declared
# before this one (the module order of docs/modules.md); LIBS are third-party targets its
# headers expose, PRIVATE_LIBS those only its .cc files use.
#
# The layering is checked by the build: before a module compiles, a check
# (CheckModuleIncludes.cmake) reads every #include "capgrasp/M/..." of its folder and fails,
# naming file and line, when M is not the module itself or one of its DEPS (transitively). The
# check reruns whenever a file of the module changes. tests/modules/ shows planted climbing
# includes failing the build.
#
# A folder of common/capgrasp/ without its capgrasp_add_module line fails the configure step
# (capgrasp_check_modules). A module declared before its folder exists is skipped.
function(capgrasp_add_module name)
  cmake_parse_arguments(ARG "" ""
    "DEPS;LIBS;PRIVATE_LIBS;SOURCES;PRIVATE_INCLUDES;PRIVATE_DEFINITIONS" ${ARGN})
  set(dir ${CMAKE_SOURCE_DIR}/common/capgrasp/${name})
  if(NOT IS_DIRECTORY ${dir})
    message(STATUS "capgrasp module ${name}: no folder common/capgrasp/${name} yet, skipped")
    return()
  endif()
  set(allowed ${name})
  foreach(dep ${ARG_DEPS})
    if(NOT TARGET capgrasp_${dep})
      message(FATAL_ERROR "capgrasp module ${name}: DEPS ${dep} is not a module declared "
        "before it (a module depends only on modules earlier in the order)")
    endif()
    get_property(dep_allowed GLOBAL PROPERTY CAPGRASP_MODULE_ALLOWED_${dep})
    list(APPEND allowed ${dep_allowed})
  endforeach()
  list(REMOVE_DUPLICATES allowed)
  set_property(GLOBAL PROPERTY CAPGRASP_MODULE_ALLOWED_${name} ${allowed})
  list(JOIN allowed "," allowed_arg)

  file(GLOB sources CONFIGURE_DEPENDS ${dir}/*.cc)
  file(GLOB headers CONFIGURE_DEPENDS ${dir}/*.h)
  set(target capgrasp_${name})
  set(stamp ${CMAKE_BINARY_DIR}/module_checks/${name}.stamp)
  add_custom_command(OUTPUT ${stamp}
    COMMAND ${CMAKE_COMMAND} -DMODULE=${name} -DDIR=${dir} -DALLOWED=${allowed_arg}
            -DSTAMP=${stamp} -P ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/CheckModuleIncludes.cmake
    DEPENDS ${sources} ${headers} ${CMAKE_CURRENT_FUNCTION_LIST_DIR}/CheckModuleIncludes.cmake
    COMMENT "Checking the includes of module ${name}" VERBATIM)
  add_custom_target(${target}_includes DEPENDS ${stamp})
  if(sources OR ARG_SOURCES)
    add_library(${target} STATIC ${sources} ${headers} ${ARG_SOURCES})
    set(scope PUBLIC)
    target_include_directories(${target} PRIVATE ${ARG_PRIVATE_INCLUDES})
    target_compile_definitions(${target} PRIVATE ${ARG_PRIVATE_DEFINITIONS})
    target_link_libraries(${target} PRIVATE ${ARG_PRIVATE_LIBS})
  else()
    add_library(${target} INTERFACE)
    set(scope INTERFACE)
  endif()
  if(scope STREQUAL PUBLIC)
    add_dependencies(${target} ${target}_includes)
  endif()
  target_include_directories(${target} ${scope} ${CMAKE_SOURCE_DIR}/common)
  list(TRANSFORM ARG_DEPS PREPEND capgrasp_ OUTPUT_VARIABLE dep_targets)
  target_link_libraries(${target} ${scope} ${dep_targets} ${ARG_LIBS})
  target_link_libraries(capgrasp_common INTERFACE ${target})
  set_property(GLOBAL APPEND PROPERTY CAPGRASP_MODULES ${name})
endfunction()

# Fails the configure step when a folder of common/capgrasp/ is not a module.
function(capgrasp_check_modules)
  get_property(modules GLOBAL PROPERTY CAPGRASP_MODULES)
  file(GLOB dirs LIST_DIRECTORIES true CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/common/capgrasp/*)
  foreach(d ${dirs})
    get_filename_component(name ${d} NAME)
    if(IS_DIRECTORY ${d} AND NOT name IN_LIST modules)
      message(FATAL_ERROR "common/capgrasp/${name}/ is not a module: add "
        "capgrasp_add_module(${name} DEPS ...) to CMakeLists.txt at its place in the order")
    endif()
  endforeach()
endfunction()

# capgrasp_add_tool(NAME SOURCES...): a thin binary over capgrasp_common.
function(capgrasp_add_tool name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE capgrasp_common)
endfunction()

# Generates OUTPUT, a header holding FILES (NAME=PATH each) as bytes in namespace NAMESPACE
# (cmake/EmbedFiles.cmake); rebuilt when a file or the list changes.
function(capgrasp_embed_files)
  cmake_parse_arguments(ARG "" "OUTPUT;NAMESPACE" "FILES" ${ARGN})
  set(manifest ${ARG_OUTPUT}.files)
  string(REPLACE ";" "\n" lines "${ARG_FILES}")
  file(CONFIGURE OUTPUT ${manifest} CONTENT "${lines}\n")
  set(paths "")
  foreach(pair ${ARG_FILES})
    string(REGEX REPLACE "^[^=]*=" "" path "${pair}")
    list(APPEND paths ${path})
  endforeach()
  add_custom_command(
    OUTPUT ${ARG_OUTPUT}
    COMMAND ${CMAKE_COMMAND} -DOUTPUT=${ARG_OUTPUT} -DMANIFEST=${manifest}
            -DNAMESPACE=${ARG_NAMESPACE} -P ${CMAKE_SOURCE_DIR}/cmake/EmbedFiles.cmake
    DEPENDS ${paths} ${manifest} ${CMAKE_SOURCE_DIR}/cmake/EmbedFiles.cmake
    COMMENT "Embedding ${ARG_NAMESPACE} files")
endfunction()
