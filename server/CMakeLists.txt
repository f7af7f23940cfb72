# The query server (capgrasp-serve) and its command-line client (capgrasp-query): HTTP lives
# here only (cpp-httplib, Debian's libcpp-httplib-dev, through pkg-config for its defines).
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)

# The web viewer's files (server/viewer/) and three.js, pinned in server/viewer/package.json and
# installed there by `make deps` (npm ci), are compiled into the server: it needs no internet
# and no files beside it at run time.
set(viewer_dir ${CMAKE_CURRENT_SOURCE_DIR}/viewer)
set(three_dir ${viewer_dir}/node_modules/three)
set(viewer_files
  index.html=${viewer_dir}/index.html
  app.js=${viewer_dir}/app.js
  scene.js=${viewer_dir}/scene.js
  api.js=${viewer_dir}/api.js
  style.css=${viewer_dir}/style.css)
if(EXISTS ${three_dir}/build/three.module.js)
  list(APPEND viewer_files
    three.module.js=${three_dir}/build/three.module.js
    three.core.js=${three_dir}/build/three.core.js
    OrbitControls.js=${three_dir}/examples/jsm/controls/OrbitControls.js
    three-LICENSE.txt=${three_dir}/LICENSE)
  set(CAPGRASP_VIEWER_THREE 1)
else()
  message(WARNING "three.js is not installed in ${viewer_dir}/node_modules (make deps runs "
                  "npm ci there): the server's viewer will say so instead of drawing")
  set(CAPGRASP_VIEWER_THREE 0)
endif()
capgrasp_embed_files(OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/generated/viewer_files_generated.h
  NAMESPACE capgrasp::server::viewer FILES ${viewer_files})

add_library(capgrasp_server STATIC http_server.cc metrics.cc openapi.cc viewer_files.cc
  ${CMAKE_CURRENT_BINARY_DIR}/generated/viewer_files_generated.h)
target_include_directories(capgrasp_server PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}
  PRIVATE ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_compile_definitions(capgrasp_server PRIVATE CAPGRASP_VIEWER_THREE=${CAPGRASP_VIEWER_THREE})
target_link_libraries(capgrasp_server PUBLIC capgrasp_common PkgConfig::HTTPLIB)

add_executable(capgrasp-serve main.cc)
target_link_libraries(capgrasp-serve PRIVATE capgrasp_server)

add_executable(capgrasp-query capgrasp-query.cc)
target_link_libraries(capgrasp-query PRIVATE capgrasp_common PkgConfig::HTTPLIB)
