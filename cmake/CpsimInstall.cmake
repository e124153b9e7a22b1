# `cmake --install BUILD [--prefix P]`: the cpsim command, the libraries and
# their headers, the trained models, and a CMake package (docs/library.md):
#
#   find_package(cpsim CONFIG REQUIRED)
#   target_link_libraries(app PRIVATE cpsim::pipeline)   # core heads decode pose eval infer calibrate
#                                                        # experiment report
#   target_link_libraries(app PRIVATE cpsim::sim)        # + scene render dataset jobs (Embree, assimp)
#
# The two export sets are separate files so that cpsim::pipeline never needs
# Embree or assimp: cpsimConfig.cmake looks for them only when the sim
# targets are loaded (the sim component, loaded by default).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(CPSIM_PIPELINE_LIBRARIES cpsim_core cpsim_heads cpsim_decode cpsim_pose cpsim_eval cpsim_infer cpsim_calibrate
    cpsim_experiment cpsim_report)
set(CPSIM_SIM_LIBRARIES cpsim_scene cpsim_render cpsim_dataset cpsim_jobs)

add_library(cpsim_pipeline INTERFACE)
target_link_libraries(cpsim_pipeline INTERFACE ${CPSIM_PIPELINE_LIBRARIES})
add_library(cpsim_sim INTERFACE)
target_link_libraries(cpsim_sim INTERFACE ${CPSIM_SIM_LIBRARIES} cpsim_pipeline)
add_library(cpsim::pipeline ALIAS cpsim_pipeline)
add_library(cpsim::sim ALIAS cpsim_sim)

# Exported names drop the prefix: cpsim_core -> cpsim::core.
foreach(target IN LISTS CPSIM_PIPELINE_LIBRARIES CPSIM_SIM_LIBRARIES ITEMS cpsim_pipeline cpsim_sim cpsim_warnings cpsim_opt)
  string(REGEX REPLACE "^cpsim_" "" export_name ${target})
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${export_name})
endforeach()

set(CPSIM_INSTALL_CMAKEDIR ${CMAKE_INSTALL_LIBDIR}/cmake/cpsim)
# cpsim_warnings and cpsim_opt are link-only dependencies of the static
# libraries (compile options, nothing to link); exported so that the link
# interface is complete.
install(TARGETS cpsim_warnings cpsim_opt ${CPSIM_PIPELINE_LIBRARIES} cpsim_pipeline
        EXPORT cpsimPipelineTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS ${CPSIM_SIM_LIBRARIES} cpsim_sim
        EXPORT cpsimSimTargets
        ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS cpsim RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(EXPORT cpsimPipelineTargets NAMESPACE cpsim:: DESTINATION ${CPSIM_INSTALL_CMAKEDIR})
install(EXPORT cpsimSimTargets NAMESPACE cpsim:: DESTINATION ${CPSIM_INSTALL_CMAKEDIR})

# Headers keep their repository paths: #include "pipeline/decode/decoder.h".
install(DIRECTORY ${PROJECT_SOURCE_DIR}/pipeline/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cpsim/pipeline
        FILES_MATCHING PATTERN "*.h")
foreach(module scene render dataset jobs)
  install(DIRECTORY ${PROJECT_SOURCE_DIR}/sim/${module}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/cpsim/sim/${module}
          FILES_MATCHING PATTERN "*.h")
endforeach()
install(DIRECTORY ${PROJECT_SOURCE_DIR}/assets/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/cpsim/models
        FILES_MATCHING PATTERN "*.onnx" PATTERN "*.preset.yaml")

configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/cpsimConfig.cmake.in
                              ${PROJECT_BINARY_DIR}/cpsimConfig.cmake
                              INSTALL_DESTINATION ${CPSIM_INSTALL_CMAKEDIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/cpsimConfigVersion.cmake
                                 VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/cpsimConfig.cmake ${PROJECT_BINARY_DIR}/cpsimConfigVersion.cmake
        DESTINATION ${CPSIM_INSTALL_CMAKEDIR})
