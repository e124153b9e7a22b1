# One folder per module, mirroring the source tree (ARCHITECTURE.md).
foreach(module core heads decode pose eval scene render dataset cli reliability)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${module}/CMakeLists.txt)
    add_subdirectory(${module})
  endif()
endforeach()
