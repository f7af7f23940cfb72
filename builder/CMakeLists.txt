capgrasp_add_tool(capgrasp-build main.cc build_flags.cc work_commands.cc)
