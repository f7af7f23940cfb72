# Accuracy experiments (thin binaries over capgrasp_common); runtime benchmarks live in bench/.
capgrasp_add_tool(capgrasp-eval capgrasp-eval.cc)
