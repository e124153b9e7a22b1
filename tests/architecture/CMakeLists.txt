# The CMake library link graph against its description in docs/architecture.md.
# At configure time the direct link dependencies (LINK_LIBRARIES: PUBLIC and
# PRIVATE) of every cpsim_* library of pipeline/, sim/ and python/ are written
# to link_graph.txt; check_link_graph.py compares them with the doc's table and
# checks that the pipeline reaches neither Embree nor assimp.
find_package(Python3 COMPONENTS Interpreter QUIET)
if(NOT Python3_Interpreter_FOUND)
  return()
endif()

function(cpsim_collect_targets dir out)
  get_property(targets DIRECTORY ${dir} PROPERTY BUILDSYSTEM_TARGETS)
  get_property(subdirs DIRECTORY ${dir} PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    cpsim_collect_targets(${sub} sub_targets)
    list(APPEND targets ${sub_targets})
  endforeach()
  set(${out} ${targets} PARENT_SCOPE)
endfunction()

set(graph "")
foreach(root pipeline sim python)
  if(NOT EXISTS ${CMAKE_SOURCE_DIR}/${root})
    continue()
  endif()
  get_property(subdirs DIRECTORY ${CMAKE_SOURCE_DIR} PROPERTY SUBDIRECTORIES)
  foreach(sub ${subdirs})
    if(NOT sub MATCHES "^${CMAKE_SOURCE_DIR}/${root}(/|$)")
      continue()
    endif()
    cpsim_collect_targets(${sub} targets)
    foreach(t ${targets})
      get_target_property(type ${t} TYPE)
      if(t MATCHES "^cpsim_" AND type MATCHES "^(STATIC|SHARED|MODULE)_LIBRARY$")
        get_target_property(libs ${t} LINK_LIBRARIES)
        if(NOT libs)
          set(libs "")
        endif()
        list(JOIN libs " " libs)
        string(APPEND graph "${t}: ${libs}\n")
      endif()
    endforeach()
  endforeach()
endforeach()
file(WRITE ${CMAKE_CURRENT_BINARY_DIR}/link_graph.txt "${graph}")

# The Python module is optional (no pybind11, sanitizer builds).
set(not_built "")
if(NOT TARGET cpsim_python)
  set(not_built --not-built cpsim_python)
endif()
add_test(NAME Architecture.LinkGraphMatchesDocs
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_link_graph.py ${not_built}
                 ${CMAKE_CURRENT_BINARY_DIR}/link_graph.txt ${CMAKE_SOURCE_DIR}/docs/architecture.md)
set_tests_properties(Architecture.LinkGraphMatchesDocs PROPERTIES LABELS architecture TIMEOUT 60)
add_test(NAME Architecture.CheckerFindsPlantedErrors
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_link_graph.py --self-test
                 ${CMAKE_CURRENT_BINARY_DIR}/link_graph.txt ${CMAKE_SOURCE_DIR}/docs/architecture.md)
set_tests_properties(Architecture.CheckerFindsPlantedErrors PROPERTIES LABELS architecture TIMEOUT 60)

# The layout rules of docs/architecture.md: sim/cli files at most 400 lines, no
# sim/ header included from pipeline/ or python/, no function over 80 lines.
add_test(NAME Architecture.LayoutRules
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_layout.py ${CMAKE_SOURCE_DIR})
set_tests_properties(Architecture.LayoutRules PROPERTIES LABELS architecture TIMEOUT 60)
add_test(NAME Architecture.LayoutCheckerFindsPlantedErrors
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_layout.py --self-test)
set_tests_properties(Architecture.LayoutCheckerFindsPlantedErrors PROPERTIES LABELS architecture TIMEOUT 60)
