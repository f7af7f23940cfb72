# Each bench/NAME_bench.cc is one Google Benchmark binary, capgrasp_NAME_bench.
find_package(benchmark REQUIRED)
get_filename_component(CAPGRASP_DEFAULT_SHARED_DATA ${CMAKE_SOURCE_DIR}/../shared/data ABSOLUTE)
file(GLOB bench_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${bench_sources})
  get_filename_component(name ${src} NAME_WE)
  add_executable(capgrasp_${name} ${src})
  target_link_libraries(capgrasp_${name} PRIVATE capgrasp_common benchmark::benchmark)
  target_compile_definitions(capgrasp_${name} PRIVATE
    CAPGRASP_DEFAULT_SHARED_DATA="${CAPGRASP_DEFAULT_SHARED_DATA}")
endforeach()

# The query server's load client (a separate process on loopback; bench/serve_load.sh).
pkg_check_modules(BENCH_HTTPLIB IMPORTED_TARGET cpp-httplib)
if(BENCH_HTTPLIB_FOUND)
  add_executable(capgrasp-load capgrasp-load.cc)
  target_link_libraries(capgrasp-load PRIVATE capgrasp_common PkgConfig::BENCH_HTTPLIB)
endif()
