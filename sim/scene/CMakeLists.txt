# sim/scene: scene files (YAML), category models, samplers, assets
# (docs/scene-format.md, docs/categories.md).

# The scene files and assets are compiled into the library (BuiltinScene("mug")
# works without the source tree): cpsim_embed_files turns them into byte arrays.
add_executable(cpsim_embed_files embed_files.cc)
target_link_libraries(cpsim_embed_files PRIVATE cpsim_warnings)
file(GLOB CPSIM_SCENE_EMBEDDED CONFIGURE_DEPENDS
  RELATIVE ${CMAKE_SOURCE_DIR}
  ${CMAKE_SOURCE_DIR}/scenes/*.yaml
  ${CMAKE_SOURCE_DIR}/assets/*.obj
  ${CMAKE_SOURCE_DIR}/assets/*.png
  ${CMAKE_SOURCE_DIR}/assets/*.exr)
list(SORT CPSIM_SCENE_EMBEDDED)
set(CPSIM_SCENE_EMBEDDED_ABS "")
foreach(rel IN LISTS CPSIM_SCENE_EMBEDDED)
  list(APPEND CPSIM_SCENE_EMBEDDED_ABS ${CMAKE_SOURCE_DIR}/${rel})
endforeach()
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cc
  COMMAND cpsim_embed_files ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cc ${CMAKE_SOURCE_DIR}
          ${CPSIM_SCENE_EMBEDDED}
  DEPENDS cpsim_embed_files ${CPSIM_SCENE_EMBEDDED_ABS}
  COMMENT "Embedding scenes/ and assets/ into cpsim_scene"
  VERBATIM)

cpsim_add_library(cpsim_scene
  SOURCES
    assets.cc
    categories.cc
    geometry.cc
    sampler.cc
    scene_spec.cc
    yaml_reader.cc
    ${CMAKE_CURRENT_BINARY_DIR}/embedded_files.cc
  PUBLIC_DEPS
    cpsim_core
  PRIVATE_DEPS
    yaml-cpp
    assimp::assimp
    opencv_imgcodecs
)

# Asset generator: <build>/make_assets [--out DIR] rewrites assets/ (deterministic).
add_executable(make_assets ${CMAKE_SOURCE_DIR}/tools/make_assets.cc)
target_link_libraries(make_assets PRIVATE cpsim_core opencv_imgcodecs OpenEXR::OpenEXR cpsim_warnings cpsim_opt)
target_compile_definitions(make_assets PRIVATE CPSIM_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
