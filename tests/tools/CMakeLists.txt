# Tools under tools/ that users run on their own data.
set(CPSIM_TOOLS_PYTHON /usr/bin/python3 CACHE FILEPATH "Debian's python3, for the tools' tests")
if(EXISTS ${CPSIM_TOOLS_PYTHON})
  # tools/isaac-ros-to-cpsim: Detection3DArray messages -> external predictions -> cpsim eval.
  add_test(NAME Tools.IsaacRosToCpsim
           COMMAND ${CPSIM_TOOLS_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_isaac_ros_to_cpsim.py
                   --cpsim $<TARGET_FILE:cpsim> --work ${CMAKE_CURRENT_BINARY_DIR}/isaac_ros)
  set_tests_properties(Tools.IsaacRosToCpsim PROPERTIES LABELS tools TIMEOUT 120)
endif()
