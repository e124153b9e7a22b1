# A project outside cpsim's tree that uses the installed package, as a user's
# own code would (tests/package/CMakeLists.txt builds and runs it against
# `cmake --install`). It sees cpsim only through find_package.
cmake_minimum_required(VERSION 3.25)
project(cpsim_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(cpsim 0.1 CONFIG REQUIRED COMPONENTS pipeline)
if(TARGET cpsim::sim)
  message(FATAL_ERROR "COMPONENTS pipeline loaded cpsim::sim too")
endif()

# cpsim::pipeline's whole link interface, followed through every target: no
# Embree and no assimp anywhere in it.
function(cpsim_consumer_collect target out_var)
  set(seen ${${out_var}})
  if(target IN_LIST seen)
    return()
  endif()
  list(APPEND seen ${target})
  if(TARGET ${target})
    get_target_property(deps ${target} INTERFACE_LINK_LIBRARIES)
    if(deps)
      foreach(dep IN LISTS deps)
        string(REGEX REPLACE "^\\$<LINK_ONLY:(.*)>$" "\\1" dep "${dep}")
        cpsim_consumer_collect("${dep}" seen)
      endforeach()
    endif()
  endif()
  set(${out_var} ${seen} PARENT_SCOPE)
endfunction()
set(cpsim_link_closure "")
cpsim_consumer_collect(cpsim::pipeline cpsim_link_closure)
foreach(item IN LISTS cpsim_link_closure)
  if(item MATCHES "[Ee]mbree|assimp")
    message(FATAL_ERROR "cpsim::pipeline links ${item}")
  endif()
endforeach()
list(LENGTH cpsim_link_closure cpsim_link_count)
message(STATUS "cpsim::pipeline link closure: ${cpsim_link_count} items, no Embree, no assimp")

add_executable(cpsim_consumer main.cc)
target_link_libraries(cpsim_consumer PRIVATE cpsim::pipeline)
