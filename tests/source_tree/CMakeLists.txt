# The source tree names no path outside itself (check_paths.py says which
# patterns and why), and the check itself reports every planted case.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  add_test(NAME SourceTree.NamesNoPathOutsideIt
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_paths.py ${CMAKE_SOURCE_DIR})
  add_test(NAME SourceTree.CheckReportsPlantedPaths
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_paths.py --self-test)
  # docs/reference.md names existing tests, and every cited anchor exists.
  add_test(NAME SourceTree.ReferenceDocCitesRealTestsAndAnchors
           COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/check_reference_doc.py ${CMAKE_SOURCE_DIR})
  set_tests_properties(SourceTree.NamesNoPathOutsideIt SourceTree.CheckReportsPlantedPaths
                       SourceTree.ReferenceDocCitesRealTestsAndAnchors
                       PROPERTIES LABELS source_tree TIMEOUT 60)
else()
  # Without an interpreter the check cannot run: say so as a failing test
  # rather than leaving it out (tools/quickstart installs python3).
  add_test(NAME SourceTree.NamesNoPathOutsideIt
           COMMAND ${CMAKE_COMMAND} -E false)
  message(WARNING "python3 not found: SourceTree.NamesNoPathOutsideIt will fail")
endif()
