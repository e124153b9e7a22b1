# One folder per module, mirroring the source tree (README.md, "What is where"),
# and source_tree: checks on the tree itself.
foreach(module core heads decode pose eval infer calibrate scene render dataset cli reliability source_tree python architecture train package tools)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
