find_package(GTest REQUIRED)
include(GoogleTest)

# Every tests/*_test.cpp goes into one test program; ctest lists each TEST separately.
file(GLOB FEEDTUNE_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
add_executable(feedtune_tests ${FEEDTUNE_TEST_SOURCES})
target_link_libraries(feedtune_tests PRIVATE feedtune_core Ceres::ceres GTest::gtest GTest::gtest_main feedtune_options)
target_compile_definitions(feedtune_tests PRIVATE
  FEEDTUNE_BINARY="$<TARGET_FILE:feedtune>"
  FEEDTUNE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_dependencies(feedtune_tests feedtune)
gtest_discover_tests(feedtune_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)

if(FEEDTUNE_BENCHMARKS)
  add_subdirectory(bench)
endif()
