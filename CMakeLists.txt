cmake_minimum_required(VERSION 3.25)
project(feedtune VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(FEEDTUNE_WERROR "Treat warnings as errors (CI turns this on)" OFF)
option(FEEDTUNE_SANITIZE "Build with address and undefined-behaviour sanitizers" OFF)
option(FEEDTUNE_BENCHMARKS "Build the Google Benchmark programs" OFF)
option(FEEDTUNE_FUZZ "Build the libFuzzer targets of tests/fuzz under ASan+UBSan (clang only)" OFF)
option(FEEDTUNE_TSAN "Build with ThreadSanitizer (clang with libomp: libgomp is not instrumented)" OFF)

if(FEEDTUNE_FUZZ AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "FEEDTUNE_FUZZ needs clang (libFuzzer), not ${CMAKE_CXX_COMPILER_ID}: "
    "configure a fresh build folder with -DCMAKE_CXX_COMPILER=clang++ (scripts/fuzz.sh does)")
endif()
if(FEEDTUNE_TSAN AND NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
  message(FATAL_ERROR "FEEDTUNE_TSAN needs clang with libomp (GCC's libgomp is not instrumented "
    "and gives false reports), not ${CMAKE_CXX_COMPILER_ID}: configure a fresh build folder with "
    "-DCMAKE_CXX_COMPILER=clang++ (scripts/tsan.sh does)")
endif()
if(FEEDTUNE_TSAN AND (FEEDTUNE_SANITIZE OR FEEDTUNE_FUZZ))
  message(FATAL_ERROR "FEEDTUNE_TSAN cannot be combined with FEEDTUNE_SANITIZE or FEEDTUNE_FUZZ "
    "(ThreadSanitizer excludes AddressSanitizer): use separate build folders")
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(Ceres REQUIRED)
find_package(NLopt REQUIRED)

set(FEEDTUNE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual)
if(FEEDTUNE_WERROR)
  list(APPEND FEEDTUNE_WARNINGS -Werror)
endif()

add_library(feedtune_options INTERFACE)
target_compile_options(feedtune_options INTERFACE ${FEEDTUNE_WARNINGS})
if(FEEDTUNE_SANITIZE)
  target_compile_options(feedtune_options INTERFACE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(feedtune_options INTERFACE -fsanitize=address,undefined)
endif()
if(FEEDTUNE_FUZZ)
  # Coverage instrumentation for libFuzzer in every object; only the fuzz targets link its main.
  target_compile_options(feedtune_options INTERFACE -fsanitize=fuzzer-no-link,address,undefined
    -fno-sanitize-recover=all -fno-omit-frame-pointer -g)
  target_link_options(feedtune_options INTERFACE -fsanitize=address,undefined)
endif()
if(FEEDTUNE_TSAN)
  target_compile_options(feedtune_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer -g)
  target_link_options(feedtune_options INTERFACE -fsanitize=thread)
endif()

# Git revision for the results' context block, taken at configure time.
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE FEEDTUNE_GIT_REVISION
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT FEEDTUNE_GIT_REVISION)
  set(FEEDTUNE_GIT_REVISION "unknown")
endif()

# One folder per concept under src/; every .cpp there belongs to the core library.
file(GLOB FEEDTUNE_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*/*.cpp)
list(FILTER FEEDTUNE_SOURCES EXCLUDE REGEX ".*/src/cli/.*")
add_library(feedtune_core STATIC ${FEEDTUNE_SOURCES})
target_include_directories(feedtune_core PUBLIC ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(feedtune_core PUBLIC Eigen3::Eigen nlohmann_json::nlohmann_json fmt::fmt Ceres::ceres
  OpenMP::OpenMP_CXX PRIVATE feedtune_options)
# CHOLMOD, under Ceres' sparse solvers, prints through SuiteSparse_config's printf hook, which
# the identification routes (src/identification/solver_logging.cpp).
find_path(SUITESPARSE_CONFIG_INCLUDE_DIR SuiteSparse_config.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)
target_include_directories(feedtune_core PRIVATE ${SUITESPARSE_CONFIG_INCLUDE_DIR})
target_link_libraries(feedtune_core PRIVATE ${SUITESPARSE_CONFIG_LIBRARY})
# Only the results' context block reads these: defined on that one file, so a new revision at
# reconfigure time rebuilds one object, not the library.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/io/results_json.cpp PROPERTIES COMPILE_DEFINITIONS
  "FEEDTUNE_GIT_REVISION=\"${FEEDTUNE_GIT_REVISION}\";FEEDTUNE_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\";FEEDTUNE_VERSION=\"${PROJECT_VERSION}\"")

# The tuner (tuner/): NLopt searches over the batch engine. It uses src/, never the reverse;
# only the program (src/cli) sits above both.
file(GLOB FEEDTUNE_TUNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tuner/*.cpp)
add_library(feedtune_tuner STATIC ${FEEDTUNE_TUNER_SOURCES})
target_include_directories(feedtune_tuner PUBLIC ${CMAKE_SOURCE_DIR}/tuner)
target_link_libraries(feedtune_tuner PUBLIC feedtune_core NLopt::nlopt PRIVATE feedtune_options)

file(GLOB FEEDTUNE_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/cli/*.cpp)
add_executable(feedtune ${FEEDTUNE_CLI_SOURCES})
target_link_libraries(feedtune PRIVATE feedtune_tuner feedtune_core CLI11::CLI11 feedtune_options)

enable_testing()
add_subdirectory(tests)
if(FEEDTUNE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
