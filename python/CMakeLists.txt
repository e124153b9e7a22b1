# python: the `cpsim` Python module (pybind11; docs/python.md). Built into
# <build>/python/cpsim.<abi>.so when Python 3 (interpreter, headers, NumPy) and
# pybind11 are found: Debian's python3-dev, python3-numpy and pybind11-dev.
# Links the pipeline libraries only (no Embree, no assimp).
if(CPSIM_SANITIZE OR CPSIM_FUZZ)
  # An instrumented module cannot be loaded by an uninstrumented python3.
  message(STATUS "cpsim Python module: not built with CPSIM_SANITIZE/CPSIM_FUZZ")
  return()
endif()
# Debian's interpreter (a python3 earlier on PATH may lack Debian's numpy).
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module NumPy)
find_package(pybind11 CONFIG QUIET)
if(NOT Python3_FOUND OR NOT Python3_NumPy_FOUND OR NOT pybind11_FOUND)
  message(STATUS "cpsim Python module: not built (needs python3-dev, python3-numpy, pybind11-dev)")
  return()
endif()
message(STATUS "cpsim Python module: ${Python3_EXECUTABLE} (${Python3_VERSION}), pybind11 ${pybind11_VERSION}")

# NO_EXTRAS: no LTO (the static libraries are not LTO objects; it only slowed the link).
pybind11_add_module(cpsim_python MODULE NO_EXTRAS cpsim_module.cc convert.cc)
target_link_libraries(cpsim_python PRIVATE cpsim_infer cpsim_eval cpsim_heads cpsim_core opencv_imgcodecs
                      opencv_imgproc cpsim_warnings cpsim_opt)
set_target_properties(cpsim_python PROPERTIES OUTPUT_NAME cpsim
                      LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
set(CPSIM_PYTHON_DIR ${CMAKE_BINARY_DIR}/python PARENT_SCOPE)
set(CPSIM_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
