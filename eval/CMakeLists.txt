# Accuracy experiments (thin binaries over capgrasp_common); runtime benchmarks live in bench/.
capgrasp_add_tool(capgrasp-eval
                  capgrasp-eval.cc
                  alignment_eval.cc
                  grasping_eval.cc
                  grasping_report.cc
                  grasping_summary.cc
                  repair_eval.cc
                  scan_sim.cc)

# The alignment benchmark's Open3D baseline (FPFH + RANSAC + ICP): optional, built only when
# Debian's libopen3d-dev is installed; nothing else depends on it.
find_package(Open3D QUIET)
if(Open3D_FOUND)
  add_executable(capgrasp-align-open3d capgrasp-align-open3d.cc)
  target_link_libraries(capgrasp-align-open3d PRIVATE Open3D::Open3D)
  message(STATUS "Open3D ${Open3D_VERSION}: building capgrasp-align-open3d")
else()
  message(STATUS "Open3D not found: capgrasp-align-open3d (alignment baseline) not built")
endif()
