capgrasp_add_tool(capgrasp-build main.cc)
