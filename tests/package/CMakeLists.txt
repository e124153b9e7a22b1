# The installed package (cmake/CpsimInstall.cmake, docs/library.md): install this
# build into a scratch prefix, then configure, build and run an outside project
# (consumer/) against it with find_package(cpsim). Chained with fixtures.
set(cpsim_pkg_dir ${CMAKE_BINARY_DIR}/package-test)
add_test(NAME Package.CleanPrefix
         COMMAND ${CMAKE_COMMAND} -E rm -rf ${cpsim_pkg_dir})
add_test(NAME Package.InstallTree
         COMMAND ${CMAKE_COMMAND} --install ${CMAKE_BINARY_DIR} --prefix ${cpsim_pkg_dir}/install)
add_test(NAME Package.ConfigureOutsideProject
         COMMAND ${CMAKE_COMMAND} -S ${CMAKE_CURRENT_SOURCE_DIR}/consumer -B ${cpsim_pkg_dir}/consumer
                 -G ${CMAKE_GENERATOR} -DCMAKE_BUILD_TYPE=Release -DCMAKE_PREFIX_PATH=${cpsim_pkg_dir}/install
                 -DCMAKE_CXX_COMPILER=${CMAKE_CXX_COMPILER})
add_test(NAME Package.BuildOutsideProject
         COMMAND ${CMAKE_COMMAND} --build ${cpsim_pkg_dir}/consumer)
add_test(NAME Package.OutsideProjectDecodesSolvesAndScores
         COMMAND ${cpsim_pkg_dir}/consumer/cpsim_consumer ${CMAKE_SOURCE_DIR}/tests/data/reference/decode/single_clean
                 ${CMAKE_SOURCE_DIR}/tests/data/reference/iou_pairs.json)
set_tests_properties(Package.CleanPrefix PROPERTIES FIXTURES_SETUP cpsim_pkg_clean LABELS package)
set_tests_properties(Package.InstallTree PROPERTIES FIXTURES_REQUIRED cpsim_pkg_clean
                     FIXTURES_SETUP cpsim_pkg_installed LABELS package)
set_tests_properties(Package.ConfigureOutsideProject PROPERTIES FIXTURES_REQUIRED cpsim_pkg_installed
                     FIXTURES_SETUP cpsim_pkg_configured LABELS package)
set_tests_properties(Package.BuildOutsideProject PROPERTIES FIXTURES_REQUIRED cpsim_pkg_configured
                     FIXTURES_SETUP cpsim_pkg_built LABELS package TIMEOUT 600)
# The program prints one "ok"/"FAIL" line per check and exits 1 on any FAIL;
# the test also requires its summary line, so a run that checked nothing fails.
set_tests_properties(Package.OutsideProjectDecodesSolvesAndScores PROPERTIES FIXTURES_REQUIRED cpsim_pkg_built
                     LABELS package PASS_REGULAR_EXPRESSION "ok  [^\n]*\nok  [^\n]*\nok  [^\n]*\nok  [^\n]*\nok  [^\n]*\n0 failures"
                     FAIL_REGULAR_EXPRESSION "FAIL")
# The installed tree holds the headers the consumer needs and no test or source file.
add_test(NAME Package.InstalledTreeHasHeadersNotSources
         COMMAND ${CMAKE_COMMAND} -DPREFIX=${cpsim_pkg_dir}/install -P ${CMAKE_CURRENT_SOURCE_DIR}/check_tree.cmake)
set_tests_properties(Package.InstalledTreeHasHeadersNotSources PROPERTIES FIXTURES_REQUIRED cpsim_pkg_installed
                     LABELS package)
