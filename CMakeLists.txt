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

file(GLOB CAPGRASP_COMMON_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/common/capgrasp/*/*.cc)
add_library(capgrasp_common STATIC ${CAPGRASP_COMMON_SOURCES}
  ${CMAKE_BINARY_DIR}/generated/capgrasp/store/schema_sql.h)
target_include_directories(capgrasp_common PUBLIC
  ${CMAKE_SOURCE_DIR}/common ${CMAKE_BINARY_DIR}/generated)
target_compile_definitions(capgrasp_common PUBLIC
  CAPGRASP_VERSION="${PROJECT_VERSION}")
# Hand descriptions are read from the source tree unless $CAPGRASP_HANDS_DIR says otherwise.
target_compile_definitions(capgrasp_common PRIVATE
  CAPGRASP_HANDS_DIR="${CMAKE_SOURCE_DIR}/hands")
# Export capgrasp's Assimp::aiAssertViolation from every binary so it overrides the aborting
# one inside libassimp (see common/capgrasp/geometry/load.cc).
target_link_options(capgrasp_common INTERFACE
  "LINKER:--export-dynamic-symbol=_ZN6Assimp17aiAssertViolationEPKcS1_i")
target_link_libraries(capgrasp_common PUBLIC
  Eigen3::Eigen ${OpenCV_LIBS} SQLite::SQLite3 embree assimp::assimp
  nlohmann_json::nlohmann_json Qhull::qhull_r PkgConfig::ODE Threads::Threads)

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
