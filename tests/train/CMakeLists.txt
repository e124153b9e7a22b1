# Training code (train/, docs/training.md): registered only where Debian's
# python3 has PyTorch and OpenCV (tools/quickstart test installs python3-torch
# and python3-opencv).
set(CPSIM_TRAIN_PYTHON /usr/bin/python3 CACHE FILEPATH "Python with torch and cv2 for the training tests")
execute_process(COMMAND ${CPSIM_TRAIN_PYTHON} -c "import torch, cv2, numpy, onnx"
                RESULT_VARIABLE cpsim_train_python_rc OUTPUT_QUIET ERROR_QUIET)
if(cpsim_train_python_rc EQUAL 0)
  # train --quick on a tiny dataset rendered in the test: the loss falls by the
  # stated factor, a resumed run repeats the uninterrupted one, the ONNX export
  # runs in OpenCV dnn like PyTorch.
  add_test(NAME Train.QuickRunLossFallsAndResumes
           COMMAND ${CPSIM_TRAIN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_train_quick.py
                   --cpsim $<TARGET_FILE:cpsim> --work ${CMAKE_CURRENT_BINARY_DIR}/quick)
  # The training pre-processing equals cpsim's ONNX source on rendered frames.
  add_test(NAME Train.PreprocessingMatchesCpsim
           COMMAND ${CPSIM_TRAIN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_preprocess.py
                   --cpsim $<TARGET_FILE:cpsim> --work ${CMAKE_CURRENT_BINARY_DIR}/preprocess)
  # CenterPose's symmetric-copy hps targets and loss on rendered bottle frames.
  add_test(NAME Train.SymmetricCopiesOfBottles
           COMMAND ${CPSIM_TRAIN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_symmetric.py
                   --cpsim $<TARGET_FILE:cpsim> --work ${CMAKE_CURRENT_BINARY_DIR}/symmetric)
  set_tests_properties(Train.SymmetricCopiesOfBottles PROPERTIES LABELS train TIMEOUT 120)
  set_tests_properties(Train.QuickRunLossFallsAndResumes PROPERTIES LABELS train TIMEOUT 600)
  set_tests_properties(Train.PreprocessingMatchesCpsim PROPERTIES LABELS train TIMEOUT 120)
endif()
# The committed models: OpenCV dnn reproduces PyTorch's heads on two stored inputs
# to 1e-4 (tests/data/models/<model>/, written by `cpsim_train.py export --reference`).
execute_process(COMMAND ${CPSIM_TRAIN_PYTHON} -c "import cv2, numpy"
                RESULT_VARIABLE cpsim_parity_python_rc OUTPUT_QUIET ERROR_QUIET)
file(GLOB cpsim_models RELATIVE ${CMAKE_SOURCE_DIR}/assets/models ${CMAKE_SOURCE_DIR}/assets/models/*.onnx)
foreach(model_file ${cpsim_models})
  get_filename_component(model ${model_file} NAME_WE)
  if(cpsim_parity_python_rc EQUAL 0 AND EXISTS ${CMAKE_SOURCE_DIR}/tests/data/models/${model})
    add_test(NAME Train.ModelParity.${model}
             COMMAND ${CPSIM_TRAIN_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/test_model_parity.py
                     ${CMAKE_SOURCE_DIR}/assets/models/${model_file} ${CMAKE_SOURCE_DIR}/tests/data/models/${model})
    set_tests_properties(Train.ModelParity.${model} PROPERTIES LABELS train TIMEOUT 60)
  endif()
endforeach()
if(NOT cpsim_train_python_rc EQUAL 0)
  message(STATUS "${CPSIM_TRAIN_PYTHON} lacks torch, cv2 or onnx: the training tests are not registered "
                 "(apt-get install python3-torch python3-opencv python3-onnx)")
endif()
# Each committed model's metrics on a few frames of its built-in scene, against
# tests/golden/model-<model>.json (`cpsim regress`; tools/update-golden rewrites
# the values deliberately). Run from the source root: the golden names the model
# as assets/models/<model>.onnx.
foreach(model_file ${cpsim_models})
  get_filename_component(model ${model_file} NAME_WE)
  if(EXISTS ${CMAKE_SOURCE_DIR}/tests/golden/model-${model}.json)
    add_test(NAME Train.ModelRegression.${model}
             COMMAND $<TARGET_FILE:cpsim> regress --golden ${CMAKE_SOURCE_DIR}/tests/golden/model-${model}.json
                     --threads 2
             WORKING_DIRECTORY ${CMAKE_SOURCE_DIR})
    set_tests_properties(Train.ModelRegression.${model} PROPERTIES LABELS "train;regression" TIMEOUT 300)
  endif()
endforeach()
