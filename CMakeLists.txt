cmake_minimum_required(VERSION 3.25)
project(cpsim VERSION 0.1.0 LANGUAGES CXX)

# cpsim: offline synthetic-validation simulator for CenterPose-style
# category-level 6-DoF pose estimation. See README.md and docs/.
#
# Module layers (bottom to top; a module may depend only on those above it):
#   pipeline/core    cpsim_core     Eigen, nlohmann_json, OpenEXR
#   pipeline/heads   cpsim_heads    core, OpenCV (dnn, imgproc, imgcodecs)
#   pipeline/decode  cpsim_decode   heads
#   pipeline/pose    cpsim_pose     core, OpenCV (calib3d)
#   pipeline/eval    cpsim_eval     core, Qhull
#   pipeline/infer   cpsim_infer    decode, heads, pose, core (no Embree, no assimp)
#   pipeline/calibrate cpsim_calibrate decode, heads, core (fits the synthetic network to a real one)
#   pipeline/experiment cpsim_experiment infer, eval (ablation grids and sweeps, regression golden files)
#   pipeline/report  cpsim_report   experiment, eval, OpenCV (HTML page, overlays, plots, ablation tables)
#   sim/scene        cpsim_scene    core, yaml-cpp, assimp
#   sim/render       cpsim_render   scene, Embree 3, OpenEXR
#   sim/dataset      cpsim_dataset  render, core, OpenCV (imgcodecs)
#   sim/jobs         cpsim_jobs     dataset, experiment, report (cpsim run / ablate / regress)
#   sim/cli          cpsim          jobs, calibrate: the subcommands and their options

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(CPSIM_BUILD_TESTS "Build the GoogleTest suite" ON)
option(CPSIM_BUILD_BENCHMARKS "Build the Google Benchmark programs" ON)
option(CPSIM_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CPSIM_FUZZ "Build libFuzzer targets (requires clang)" OFF)
option(CPSIM_WERROR "Treat warnings as errors" OFF)
option(CPSIM_PYTHON "Build the cpsim Python module when Python 3 (with NumPy) and pybind11 are found" ON)

# The built executable lands at <build>/cpsim.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR})

list(APPEND CMAKE_MODULE_PATH ${CMAKE_SOURCE_DIR}/cmake)
include(CpsimPolicy)

# ---- Dependencies: Debian 12 packages only, nothing downloaded. ----
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(OpenCV 4 REQUIRED COMPONENTS core imgproc imgcodecs calib3d dnn)
find_package(embree 3 REQUIRED)
find_package(assimp REQUIRED)
find_package(OpenEXR 3 REQUIRED)
find_package(Imath REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(Qhull REQUIRED)
find_package(Protobuf REQUIRED)  # libprotobuf-dev: what the ONNX protobuf library links
find_package(ONNX REQUIRED)      # libonnx-dev: onnx_proto, an ONNX model's declared inputs and outputs
find_package(Threads REQUIRED)
find_package(ZLIB REQUIRED)  # CRC-32 of the image files (pipeline/core/checksum.h); tests read PNG streams back
if(CPSIM_BUILD_TESTS)
  find_package(GTest REQUIRED)
endif()
if(CPSIM_BUILD_BENCHMARKS)
  find_package(benchmark REQUIRED)
endif()

# Every target includes from the repository root: #include "pipeline/core/cuboid.h".
include_directories(${CMAKE_SOURCE_DIR})

if(CPSIM_BUILD_TESTS)
  enable_testing()
  include(GoogleTest)
endif()

add_subdirectory(pipeline/core)
add_subdirectory(pipeline/heads)
add_subdirectory(pipeline/decode)
add_subdirectory(pipeline/pose)
add_subdirectory(pipeline/eval)
add_subdirectory(pipeline/infer)
add_subdirectory(pipeline/calibrate)
add_subdirectory(pipeline/experiment)
add_subdirectory(pipeline/report)
add_subdirectory(sim/scene)
add_subdirectory(sim/render)
add_subdirectory(sim/dataset)
add_subdirectory(sim/jobs)
add_subdirectory(sim/cli)
if(CPSIM_PYTHON)
  add_subdirectory(python)
endif()
include(CpsimInstall)

if(CPSIM_BUILD_TESTS)
  add_subdirectory(tests)
endif()
if(CPSIM_BUILD_BENCHMARKS)
  add_subdirectory(bench)
endif()
if(CPSIM_FUZZ)
  add_subdirectory(fuzz)
endif()
