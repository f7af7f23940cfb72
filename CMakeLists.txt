cmake_minimum_required(VERSION 3.20)
project(capgrasp VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CAPGRASP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CAPGRASP_BUILD_BENCH "Build the Google Benchmark programs" ON)
option(CAPGRASP_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)

add_compile_options(-Wall -Wextra)
if(CAPGRASP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Threads REQUIRED)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(OpenCV REQUIRED COMPONENTS core imgproc imgcodecs features2d)
find_package(SQLite3 REQUIRED)
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(Qhull REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(ODE REQUIRED IMPORTED_TARGET ode)

include(cmake/CapgraspHelpers.cmake)

# Schema SQL files are compiled into the library so a binary never needs the source tree.
capgrasp_embed_schema(
  OUTPUT ${CMAKE_BINARY_DIR}/generated/capgrasp/store/schema_sql.h
  SOURCES ${CMAKE_SOURCE_DIR}/schema)

# The library: one module per folder of common/capgrasp/, in the order of the data's way
# (docs/modules.md). A module depends only on modules above it; an include that climbs the
# order fails to compile (see capgrasp_add_module). Adding a module is one line here.
add_library(capgrasp_common INTERFACE)
# A module's sources compile without waiting for the static libraries below it to link.
set(CMAKE_OPTIMIZE_DEPENDENCIES ON)
capgrasp_add_module(util LIBS Threads::Threads nlohmann_json::nlohmann_json)
# CAPGRASP_VERSION is seen by every module (the release file records it).
target_compile_definitions(capgrasp_util PUBLIC CAPGRASP_VERSION="${PROJECT_VERSION}")
capgrasp_add_module(geometry DEPS util LIBS Eigen3::Eigen PRIVATE_LIBS assimp::assimp Qhull::qhull_r)
# Export capgrasp's Assimp::aiAssertViolation from every binary so it overrides the aborting
# one inside libassimp (see common/capgrasp/geometry/load.cc).
target_link_options(capgrasp_geometry INTERFACE
  "LINKER:--export-dynamic-symbol=_ZN6Assimp17aiAssertViolationEPKcS1_i")
# Hand descriptions are read from the source tree unless $CAPGRASP_HANDS_DIR says otherwise.
capgrasp_add_module(hand DEPS geometry PRIVATE_LIBS nlohmann_json::nlohmann_json
  PRIVATE_DEFINITIONS CAPGRASP_HANDS_DIR="${CMAKE_SOURCE_DIR}/hands")
capgrasp_add_module(views DEPS hand LIBS embree ${OpenCV_LIBS}
  PRIVATE_LIBS nlohmann_json::nlohmann_json)
capgrasp_add_module(features DEPS views LIBS ${OpenCV_LIBS}
  PRIVATE_LIBS nlohmann_json::nlohmann_json)
capgrasp_add_module(grasp DEPS hand LIBS nlohmann_json::nlohmann_json PRIVATE_LIBS Qhull::qhull_r)
capgrasp_add_module(dynamics DEPS grasp hand PRIVATE_LIBS PkgConfig::ODE)
capgrasp_add_module(query DEPS features views)
capgrasp_add_module(store DEPS query features grasp LIBS SQLite::SQLite3
  PRIVATE_LIBS nlohmann_json::nlohmann_json
  SOURCES ${CMAKE_BINARY_DIR}/generated/capgrasp/store/schema_sql.h
  PRIVATE_INCLUDES ${CMAKE_BINARY_DIR}/generated)
capgrasp_add_module(align DEPS query features views)
capgrasp_add_module(release DEPS align store grasp dynamics features views
  PRIVATE_LIBS nlohmann_json::nlohmann_json)
# The online pipeline (scan -> neighbours -> alignment -> ranked grasps) and the query
# server's requests and answers (HTTP itself stays in server/).
capgrasp_add_module(plan DEPS align store dynamics PRIVATE_LIBS nlohmann_json::nlohmann_json)
capgrasp_add_module(serve DEPS plan LIBS nlohmann_json::nlohmann_json)
capgrasp_add_module(eval DEPS geometry LIBS ${OpenCV_LIBS})
capgrasp_check_modules()

add_subdirectory(builder)
add_subdirectory(tools)
if(EXISTS ${CMAKE_SOURCE_DIR}/server/CMakeLists.txt)
  add_subdirectory(server)
endif()
if(EXISTS ${CMAKE_SOURCE_DIR}/eval/CMakeLists.txt)
  add_subdirectory(eval)
endif()

if(CAPGRASP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(CAPGRASP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
