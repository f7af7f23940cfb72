# One GoogleTest binary per module folder, tests/<module>/*_test.cc -> capgrasp_<module>_tests.
# Tests that need ../shared/data find it through CAPGRASP_SHARED_DATA and skip, saying so,
# when it is absent.
find_package(GTest REQUIRED)
include(GoogleTest)
get_filename_component(CAPGRASP_DEFAULT_SHARED_DATA ${CMAKE_SOURCE_DIR}/../shared/data ABSOLUTE)
file(GLOB module_dirs LIST_DIRECTORIES true ${CMAKE_CURRENT_SOURCE_DIR}/*)
foreach(dir ${module_dirs})
  if(IS_DIRECTORY ${dir})
    file(GLOB test_sources CONFIGURE_DEPENDS ${dir}/*_test.cc)
    if(test_sources)
      get_filename_component(module ${dir} NAME)
      set(target capgrasp_${module}_tests)
      add_executable(${target} ${test_sources} ${CMAKE_CURRENT_SOURCE_DIR}/test_support.cc)
      target_include_directories(${target} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
      target_link_libraries(${target} PRIVATE capgrasp_common GTest::gtest GTest::gtest_main)
      if(module STREQUAL "server")
        # The server's tests talk HTTP to the real binaries.
        target_link_libraries(${target} PRIVATE capgrasp_server)
        add_dependencies(${target} capgrasp-serve capgrasp-query capgrasp-build capgrasp-render)
      endif()
      if(module STREQUAL "eval")
        # The grasp experiment's test builds a release and runs the real binary.
        add_dependencies(${target} capgrasp-eval capgrasp-build)
      endif()
      target_compile_definitions(${target} PRIVATE
        CAPGRASP_DEFAULT_SHARED_DATA="${CAPGRASP_DEFAULT_SHARED_DATA}"
        CAPGRASP_BINARY_DIR="${CMAKE_BINARY_DIR}"
        CAPGRASP_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
      # Labelled by module folder: `ctest -L align` runs one module's tests (test names are
      # GoogleTest's Suite.Name, so `ctest -R align` would not find them).
      gtest_discover_tests(${target} DISCOVERY_TIMEOUT 60
        PROPERTIES ENVIRONMENT "CAPGRASP_BINARY_DIR=${CMAKE_BINARY_DIR}" LABELS ${module})
    endif()
  endif()
endforeach()

# Formatting: the tree as .clang-format has it (a check that changes nothing), and the check
# itself failing on a planted long line.
find_program(CLANG_FORMAT clang-format)
if(CLANG_FORMAT)
  add_test(NAME format.tree COMMAND ${CMAKE_SOURCE_DIR}/tools/check-format.sh ${CMAKE_SOURCE_DIR})
  add_test(NAME format.planted_long_line
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/format_planted_test.sh ${CMAKE_SOURCE_DIR}/tools/check-format.sh)
  set_tests_properties(format.tree format.planted_long_line PROPERTIES LABELS format)
else()
  message(FATAL_ERROR "clang-format not found (make deps installs it): the format tests need it")
endif()

# Module layering: the helper on a two-module fixture (a planted climbing include fails the
# build), and the real views module's check (passes as it is, fails with a planted include).
get_property(views_allowed GLOBAL PROPERTY CAPGRASP_MODULE_ALLOWED_views)
list(JOIN views_allowed "," views_allowed)
add_test(NAME modules.helper_fixture COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/modules/module_helper_test.sh
  ${CMAKE_COMMAND} ${CMAKE_SOURCE_DIR}/cmake/CapgraspHelpers.cmake)
add_test(NAME modules.planted_include COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/modules/planted_include_test.sh
  ${CMAKE_COMMAND} ${CMAKE_SOURCE_DIR}/cmake/CheckModuleIncludes.cmake ${CMAKE_SOURCE_DIR}
  "${views_allowed}")
set_tests_properties(modules.helper_fixture modules.planted_include PROPERTIES LABELS modules)

# Documentation: every command line quoted in the Markdown files names only flags of its
# binary's --help, every relative link resolves, every binary and flag is documented; and the
# check itself failing on a planted bad link, anchor and flag.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME docs.tree
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/check-docs.py
    --root ${CMAKE_SOURCE_DIR} --bin-dir ${CMAKE_BINARY_DIR} --require-documented)
add_test(NAME docs.planted_faults
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/docs_planted_test.sh
    ${Python3_EXECUTABLE} ${CMAKE_SOURCE_DIR}/tools/check-docs.py ${CMAKE_BINARY_DIR})
set_tests_properties(docs.tree docs.planted_faults PROPERTIES LABELS docs)
