find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/*_test.cpp goes into one test program; ctest lists each TEST separately.
file(GLOB FEEDTUNE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(feedtune_tests ${FEEDTUNE_TEST_SOURCES})
target_link_libraries(feedtune_tests PRIVATE feedtune_tuner feedtune_core Ceres::ceres GTest::gtest GTest::gtest_main feedtune_options)
target_compile_definitions(feedtune_tests PRIVATE
  FEEDTUNE_BINARY="$<TARGET_FILE:feedtune>"
  FEEDTUNE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(feedtune_tests feedtune)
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
