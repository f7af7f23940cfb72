# The query server (capgrasp-serve) and its command-line client (capgrasp-query): HTTP lives
# here only (cpp-httplib, Debian's libcpp-httplib-dev, through pkg-config for its defines).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

add_library(capgrasp_server STATIC http_server.cc metrics.cc openapi.cc)
target_include_directories(capgrasp_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(capgrasp_server PUBLIC capgrasp_common PkgConfig::HTTPLIB)

add_executable(capgrasp-serve main.cc)
target_link_libraries(capgrasp-serve PRIVATE capgrasp_server)

add_executable(capgrasp-query capgrasp-query.cc)
target_link_libraries(capgrasp-query PRIVATE capgrasp_common PkgConfig::HTTPLIB)
