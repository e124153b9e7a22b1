# The cpsim Python module's tests (test_module.py), run by the interpreter the
# module was built for (Debian's python3). Only when the module is built.
if(NOT TARGET cpsim_python)
  return()
endif()

set(fixture_dir ${CMAKE_BINARY_DIR}/tests/python-fixture)
# A small rendered dataset and the cpsim command's outputs on it, made once.
add_test(NAME Python.Fixture
         COMMAND ${CPSIM_PYTHON_EXECUTABLE} -B ${CMAKE_CURRENT_SOURCE_DIR}/make_fixture.py $<TARGET_FILE:cpsim> ${fixture_dir})
set_tests_properties(Python.Fixture PROPERTIES FIXTURES_SETUP cpsim_python_fixture TIMEOUT 300 LABELS python)

foreach(suite DatasetTest EncodeTargetsTest DecodeTest ReferenceDecodeTest PoseTest IouTest EvaluateTest)
  add_test(NAME Python.${suite}
           COMMAND ${CPSIM_PYTHON_EXECUTABLE} -B -m unittest -v test_module.${suite}
           WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR})
  set_tests_properties(Python.${suite} PROPERTIES
    FIXTURES_REQUIRED cpsim_python_fixture TIMEOUT 300 LABELS python
    ENVIRONMENT "PYTHONPATH=${CPSIM_PYTHON_DIR};CPSIM_PY_FIXTURE=${fixture_dir};CPSIM_TEST_DATA_DIR=${CMAKE_SOURCE_DIR}/tests/data;PYTHONDONTWRITEBYTECODE=1")
endforeach()
