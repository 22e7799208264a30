find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/*_test.cpp goes into one test program; ctest lists each TEST separately.
# FEEDTUNE_TEST_FILES names a subset instead (file names in tests/, e.g.
# "batch_test.cpp;tuner_test.cpp"): scripts/tsan.sh builds only the files of the threaded tests
# it runs, 4 of the 35, which saves most of the test program's build under ThreadSanitizer.
set(FEEDTUNE_TEST_FILES "" CACHE STRING
  "Build the test program from these tests/*_test.cpp files only (empty: every one)")
if(FEEDTUNE_TEST_FILES)
  set(FEEDTUNE_TEST_SOURCES)
  foreach(file ${FEEDTUNE_TEST_FILES})
    if(NOT file MATCHES "_test\\.cpp$" OR NOT EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${file})
      message(FATAL_ERROR "FEEDTUNE_TEST_FILES: '${file}' is not a tests/*_test.cpp file")
    endif()
    list(APPEND FEEDTUNE_TEST_SOURCES ${CMAKE_CURRENT_SOURCE_DIR}/${file})
  endforeach()
else()
  file(GLOB FEEDTUNE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
endif()
add_executable(feedtune_tests ${FEEDTUNE_TEST_SOURCES})
target_link_libraries(feedtune_tests PRIVATE feedtune_tuner feedtune_io Ceres::ceres GTest::gtest GTest::gtest_main feedtune_options)
feedtune_precompile(feedtune_tests ${FEEDTUNE_PCH_IO} <filesystem> <gtest/gtest.h>)
target_compile_definitions(feedtune_tests PRIVATE
  FEEDTUNE_BINARY="$<TARGET_FILE:feedtune>"
  FEEDTUNE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(feedtune_tests feedtune)
# The MPI tests (mpi_test.cpp) run mpirun on the binary and on a worker that fails on purpose;
# without MPI they are skipped, saying so.
if(FEEDTUNE_HAVE_MPI)
  add_executable(feedtune_faulty_worker mpi/faulty_worker.cpp)
  target_include_directories(feedtune_faulty_worker PRIVATE ${FEEDTUNE_LAYER_ROOT}/io)
  target_link_libraries(feedtune_faulty_worker PRIVATE feedtune_io feedtune_options)
  add_dependencies(feedtune_tests feedtune_faulty_worker)
  target_compile_definitions(feedtune_tests PRIVATE FEEDTUNE_MPIEXEC="${MPIEXEC_EXECUTABLE}"
    FEEDTUNE_FAULTY_WORKER="$<TARGET_FILE:feedtune_faulty_worker>")
endif()
gtest_discover_tests(feedtune_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

if(FEEDTUNE_BENCHMARKS)
  add_subdirectory(bench)
endif()

# Report tests (scripts/report, tests/report/): Python's unittest on results that the feedtune
# binary writes for short shipped scenarios, and headless Chromium rendering the page. Debian's
# python3 carries python3-numpy and python3-matplotlib (scripts/install-deps.sh); another
# python3 earlier on PATH (pyenv, a venv) may not, so /usr/bin/python3 is preferred.
find_program(FEEDTUNE_PYTHON3 NAMES python3 PATHS /usr/bin NO_DEFAULT_PATH)
if(NOT FEEDTUNE_PYTHON3)
  find_program(FEEDTUNE_PYTHON3 NAMES python3 REQUIRED)
endif()
add_test(NAME report_tests
  COMMAND ${FEEDTUNE_PYTHON3} -m unittest discover -s ${CMAKE_SOURCE_DIR}/tests/report -v)
set_tests_properties(report_tests PROPERTIES
  ENVIRONMENT "FEEDTUNE_BINARY=$<TARGET_FILE:feedtune>"
  TIMEOUT 900)

# Layering (README "Architecture"): for each layer, its headers and those below it preprocess
# with the include path its own sources compile with, and no header of a layer above does.
# layering_check_detects_a_leak gives the model layer src/ as well (every folder visible) and
# passes only when the check names the leak.
set(FEEDTUNE_LAYERING_BELOW "")
set(FEEDTUNE_LAYERING_ABOVE "")
foreach(layer ${FEEDTUNE_LAYERS})
  set(entries "")
  if(layer STREQUAL "tuner")
    list(APPEND entries "tuner|tuner|")
  endif()
  foreach(folder ${FEEDTUNE_LAYER_${layer}_FOLDERS})
    list(APPEND entries "${layer}|src/${folder}|${folder}/")
  endforeach()
  set(FEEDTUNE_LAYERING_OWN_${layer} ${entries})
  list(APPEND FEEDTUNE_LAYERING_ALL ${entries})
endforeach()
foreach(layer ${FEEDTUNE_LAYERS})
  set(target feedtune_${layer})
  if(layer STREQUAL "program")
    set(target feedtune)
  endif()
  set(hidden ${FEEDTUNE_LAYERING_ALL})
  list(REMOVE_ITEM hidden ${FEEDTUNE_LAYERING_OWN_${layer}} ${FEEDTUNE_LAYERING_BELOW})
  set(config ${CMAKE_CURRENT_BINARY_DIR}/layering/${layer}.cmake)
  file(GENERATE OUTPUT ${config} CONTENT "set(LAYER ${layer})
set(COMPILER [[${CMAKE_CXX_COMPILER}]])
set(STD_FLAG [[${CMAKE_CXX20_STANDARD_COMPILE_OPTION}]])
set(SOURCE_DIR [[${CMAKE_SOURCE_DIR}]])
set(WORK_DIR [[${CMAKE_CURRENT_BINARY_DIR}/layering/${layer}]])
set(INCLUDES [[$<TARGET_PROPERTY:${target},INCLUDE_DIRECTORIES>]])
set(OWN [[${FEEDTUNE_LAYERING_OWN_${layer}}]])
set(VISIBLE [[${FEEDTUNE_LAYERING_BELOW}]])
set(HIDDEN [[${hidden}]])
")
  add_test(NAME layering_${layer}
    COMMAND ${CMAKE_COMMAND} -DCONFIG=${config} -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layer.cmake)
  list(APPEND FEEDTUNE_LAYERING_BELOW ${FEEDTUNE_LAYERING_OWN_${layer}})
endforeach()
add_test(NAME layering_check_detects_a_leak
  COMMAND ${CMAKE_COMMAND} -DCONFIG=${CMAKE_CURRENT_BINARY_DIR}/layering/model.cmake
          -DEXTRA_INCLUDE=${CMAKE_SOURCE_DIR}/src
          -P ${CMAKE_CURRENT_SOURCE_DIR}/layering/check_layer.cmake)
set_tests_properties(layering_check_detects_a_leak PROPERTIES
  PASS_REGULAR_EXPRESSION "layer model can include \"sim/simulator.h\" of layer simulation")
