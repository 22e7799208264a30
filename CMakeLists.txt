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
# FEEDTUNE_FUZZ implies FEEDTUNE_SANITIZE's instrumentation, so one sanitized build serves the
# suite and the fuzz targets (CI's stages 2 and 4 share build-sanitize/).
option(FEEDTUNE_FUZZ "Build the libFuzzer targets of tests/fuzz under ASan+UBSan (clang only)" OFF)
option(FEEDTUNE_TSAN "Build with ThreadSanitizer (clang with libomp: libgomp is not instrumented)" OFF)
option(FEEDTUNE_PCH "Precompile the library headers most objects parse (Eigen, fmt, json, Ceres, GoogleTest)" ON)
# MPI (README "Running over MPI"): AUTO uses it when CMake finds it, ON requires it, OFF leaves
# it out. Without it, a process is always a single process.
set(FEEDTUNE_MPI AUTO CACHE STRING "Distribute batch and tune jobs over MPI ranks: AUTO, ON or OFF")
set_property(CACHE FEEDTUNE_MPI PROPERTY STRINGS AUTO ON OFF)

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
find_package(Pagmo REQUIRED)  # tuner/population_search.cpp only (NSGA-II, MOEA/D, NSPSO)

set(FEEDTUNE_WARNINGS -Wall -Wextra -Wpedantic -Wshadow -Wconversion -Wsign-conversion
    -Wnon-virtual-dtor -Wold-style-cast -Woverloaded-virtual)
if(FEEDTUNE_WERROR)
  list(APPEND FEEDTUNE_WARNINGS -Werror)
endif()

add_library(feedtune_options INTERFACE)
target_compile_options(feedtune_options INTERFACE ${FEEDTUNE_WARNINGS})
if(FEEDTUNE_SANITIZE OR FEEDTUNE_FUZZ)
  target_compile_options(feedtune_options INTERFACE -fsanitize=address,undefined -fno-sanitize-recover=all -fno-omit-frame-pointer)
  target_link_options(feedtune_options INTERFACE -fsanitize=address,undefined)
  # GCC's maybe-uninitialized analysis gives false positives under the sanitizers' instrumentation
  # (GCC's manual says so; libstdc++'s <regex> triggered one). The Release build keeps the warning.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(feedtune_options INTERFACE -Wno-maybe-uninitialized)
  endif()
endif()
# libFuzzer's coverage instrumentation, on the objects that read files (the io layer and the
# tuner, whose tune_json.cpp reads tuning jobs) and the fuzz targets; only the targets link its
# main. The layers below stay uninstrumented (still sanitized): the readers check their input
# there only in a user path's points (src/trajectory/user_path.cpp, which its unit tests cover),
# and the sanitized suite in the same build runs the engine at ASan's speed, not slowed further
# by counters on every edge and comparison.
add_library(feedtune_fuzz_coverage INTERFACE)
if(FEEDTUNE_FUZZ)
  target_compile_options(feedtune_fuzz_coverage INTERFACE -fsanitize=fuzzer-no-link)
endif()
if(FEEDTUNE_TSAN)
  target_compile_options(feedtune_options INTERFACE -fsanitize=thread -fno-omit-frame-pointer -g)
  target_link_options(feedtune_options INTERFACE -fsanitize=thread)
endif()

# Parsing Eigen, fmt, nlohmann-json, Ceres and GoogleTest is most of the cost of an object (an
# empty file that includes json.hpp alone takes 4.4 s at -O2), paid again in each of ~100
# objects and in each of the four CI builds. Each target precompiles the headers its layer may
# see (a layer below io gets no json, one below identification no Ceres), so the layers' rule
# holds. FEEDTUNE_PCH=OFF builds without (to find a missing #include: the prefix header hides one).
set(FEEDTUNE_PCH_MODEL <algorithm> <cmath> <limits> <stdexcept> <string> <vector> <Eigen/Dense>
    <fmt/format.h>)
set(FEEDTUNE_PCH_IDENTIFICATION ${FEEDTUNE_PCH_MODEL} <ceres/ceres.h>)
set(FEEDTUNE_PCH_IO ${FEEDTUNE_PCH_IDENTIFICATION} <nlohmann/json.hpp>)
function(feedtune_precompile target)
  if(FEEDTUNE_PCH)
    target_precompile_headers(${target} PRIVATE ${ARGN})
  endif()
endfunction()

# Git revision for the results' context block, taken at configure time.
execute_process(COMMAND git rev-parse --short=12 HEAD
  WORKING_DIRECTORY ${CMAKE_SOURCE_DIR} OUTPUT_VARIABLE FEEDTUNE_GIT_REVISION
  OUTPUT_STRIP_TRAILING_WHITESPACE ERROR_QUIET)
if(NOT FEEDTUNE_GIT_REVISION)
  set(FEEDTUNE_GIT_REVISION "unknown")
endif()

# Layers, bottom to top (README "Architecture"): each is one static library, and a layer sees
# only its own headers and those of the layers it links. A layer's include root is a folder of
# the build tree, layers/<layer>/, holding one link per source folder of the layer
# (layers/model/plant -> src/plant, ...): `#include "plant/feed_drive.h"` works wherever the
# model is linked, and `#include "sim/simulator.h"` from the model is "No such file", a build
# error. New .cpp and .h files in a folder are picked up; a new folder must be given a layer
# (configuring fails until it is). tests/layering/check_layer.cmake proves the rule (ctest
# -R layering).
set(FEEDTUNE_LAYERS model simulation identification io tuner program)
set(FEEDTUNE_LAYER_model_FOLDERS core plant trajectory controller disturbance)
set(FEEDTUNE_LAYER_simulation_FOLDERS sim metrics batch distributed analysis)
set(FEEDTUNE_LAYER_identification_FOLDERS identification)
set(FEEDTUNE_LAYER_io_FOLDERS io)
set(FEEDTUNE_LAYER_tuner_FOLDERS)  # tuner/, outside src/: its headers are included by bare name
set(FEEDTUNE_LAYER_program_FOLDERS cli)
set(FEEDTUNE_LAYER_ROOT ${CMAKE_BINARY_DIR}/layers)

file(GLOB FEEDTUNE_SOURCE_FOLDERS LIST_DIRECTORIES true RELATIVE ${CMAKE_SOURCE_DIR}/src
  CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/*)
foreach(folder ${FEEDTUNE_SOURCE_FOLDERS})
  if(IS_DIRECTORY ${CMAKE_SOURCE_DIR}/src/${folder})
    set(layer_of_folder "")
    foreach(layer ${FEEDTUNE_LAYERS})
      if(folder IN_LIST FEEDTUNE_LAYER_${layer}_FOLDERS)
        set(layer_of_folder ${layer})
      endif()
    endforeach()
    if(NOT layer_of_folder)
      message(FATAL_ERROR "src/${folder} is in no layer: add it to one FEEDTUNE_LAYER_<layer>_FOLDERS "
        "list in CMakeLists.txt (README \"Architecture\")")
    endif()
  endif()
endforeach()

# Makes layers/<layer>/ (links only, rebuilt at every configure so that a removed folder's link
# goes) and returns the layer's .cpp files in <sources>.
function(feedtune_stage_layer layer sources)
  set(root ${FEEDTUNE_LAYER_ROOT}/${layer})
  file(GLOB stale LIST_DIRECTORIES true ${root}/*)
  foreach(link ${stale})
    file(REMOVE ${link})  # the link, never what it points to
  endforeach()
  file(MAKE_DIRECTORY ${root})
  set(found)
  foreach(folder ${FEEDTUNE_LAYER_${layer}_FOLDERS})
    if(NOT IS_DIRECTORY ${CMAKE_SOURCE_DIR}/src/${folder})
      message(FATAL_ERROR "layer ${layer} lists src/${folder}, which does not exist: take it off "
        "FEEDTUNE_LAYER_${layer}_FOLDERS in CMakeLists.txt")
    endif()
    file(CREATE_LINK ${CMAKE_SOURCE_DIR}/src/${folder} ${root}/${folder} SYMBOLIC)
    file(GLOB folder_sources CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/src/${folder}/*.cpp)
    list(APPEND found ${folder_sources})
  endforeach()
  set(${sources} ${found} PARENT_SCOPE)
endfunction()

# Eigen, fmt and OpenMP are on every object as before the split (Eigen parallelises its
# products under _OPENMP: one setting everywhere keeps the numbers where they were).
feedtune_stage_layer(model FEEDTUNE_MODEL_SOURCES)
add_library(feedtune_model STATIC ${FEEDTUNE_MODEL_SOURCES})
target_include_directories(feedtune_model PUBLIC ${FEEDTUNE_LAYER_ROOT}/model)
target_link_libraries(feedtune_model PUBLIC Eigen3::Eigen fmt::fmt OpenMP::OpenMP_CXX
  PRIVATE feedtune_options)
feedtune_precompile(feedtune_model ${FEEDTUNE_PCH_MODEL})

feedtune_stage_layer(simulation FEEDTUNE_SIMULATION_SOURCES)
add_library(feedtune_simulation STATIC ${FEEDTUNE_SIMULATION_SOURCES})
target_include_directories(feedtune_simulation PUBLIC ${FEEDTUNE_LAYER_ROOT}/simulation)
target_link_libraries(feedtune_simulation PUBLIC feedtune_model PRIVATE feedtune_options)
feedtune_precompile(feedtune_simulation ${FEEDTUNE_PCH_MODEL})
# cereal (header-only) writes the job results the ranks exchange (src/distributed/wire.cpp).
find_path(CEREAL_INCLUDE_DIR cereal/cereal.hpp REQUIRED)
target_include_directories(feedtune_simulation PRIVATE ${CEREAL_INCLUDE_DIR})
set(FEEDTUNE_HAVE_MPI 0)
if(NOT FEEDTUNE_MPI STREQUAL "OFF")
  if(FEEDTUNE_MPI STREQUAL "ON")
    find_package(MPI REQUIRED COMPONENTS CXX)
  else()
    find_package(MPI QUIET COMPONENTS CXX)
  endif()
  if(MPI_CXX_FOUND)
    set(FEEDTUNE_HAVE_MPI 1)
    target_link_libraries(feedtune_simulation PRIVATE MPI::MPI_CXX)
  endif()
endif()
message(STATUS "feedtune: MPI ${FEEDTUNE_HAVE_MPI} (FEEDTUNE_MPI=${FEEDTUNE_MPI})")
# Only the cluster's one file sees the setting, so switching it rebuilds one object.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/distributed/cluster.cpp PROPERTIES
  COMPILE_DEFINITIONS "FEEDTUNE_HAVE_MPI=${FEEDTUNE_HAVE_MPI}")

# Identification's headers name the gantry's dynamics (src/plant, model) and Ceres types; it sits
# on the simulation layer in the stack, though it includes nothing of it.
feedtune_stage_layer(identification FEEDTUNE_IDENTIFICATION_SOURCES)
add_library(feedtune_identification STATIC ${FEEDTUNE_IDENTIFICATION_SOURCES})
target_include_directories(feedtune_identification PUBLIC ${FEEDTUNE_LAYER_ROOT}/identification)
target_link_libraries(feedtune_identification PUBLIC feedtune_simulation Ceres::ceres
  PRIVATE feedtune_options)
feedtune_precompile(feedtune_identification ${FEEDTUNE_PCH_IDENTIFICATION})
# CHOLMOD, under Ceres' sparse solvers, prints through SuiteSparse_config's printf hook, which
# the identification routes (src/identification/solver_logging.cpp).
find_path(SUITESPARSE_CONFIG_INCLUDE_DIR SuiteSparse_config.h PATH_SUFFIXES suitesparse REQUIRED)
find_library(SUITESPARSE_CONFIG_LIBRARY suitesparseconfig REQUIRED)
target_include_directories(feedtune_identification PRIVATE ${SUITESPARSE_CONFIG_INCLUDE_DIR})
target_link_libraries(feedtune_identification PRIVATE ${SUITESPARSE_CONFIG_LIBRARY})

# io reads and writes the files of every layer below it (scenarios, studies, logs, results).
feedtune_stage_layer(io FEEDTUNE_IO_SOURCES)
add_library(feedtune_io STATIC ${FEEDTUNE_IO_SOURCES})
target_include_directories(feedtune_io PUBLIC ${FEEDTUNE_LAYER_ROOT}/io)
target_link_libraries(feedtune_io PUBLIC feedtune_identification nlohmann_json::nlohmann_json
  PRIVATE feedtune_options feedtune_fuzz_coverage)
feedtune_precompile(feedtune_io ${FEEDTUNE_PCH_IO})
# Only the results' context block reads these: defined on that one file, so a new revision at
# reconfigure time rebuilds one object, not the library.
set_source_files_properties(${CMAKE_SOURCE_DIR}/src/io/results_json.cpp PROPERTIES COMPILE_DEFINITIONS
  "FEEDTUNE_GIT_REVISION=\"${FEEDTUNE_GIT_REVISION}\";FEEDTUNE_BUILD_TYPE=\"${CMAKE_BUILD_TYPE}\";FEEDTUNE_VERSION=\"${PROJECT_VERSION}\"")

# The tuner (tuner/): NLopt searches over the batch engine. Its headers show the simulation
# layer only; its job and results files go through io, privately.
file(GLOB FEEDTUNE_TUNER_SOURCES CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/tuner/*.cpp)
add_library(feedtune_tuner STATIC ${FEEDTUNE_TUNER_SOURCES})
target_include_directories(feedtune_tuner PUBLIC ${CMAKE_SOURCE_DIR}/tuner)
target_link_libraries(feedtune_tuner PUBLIC feedtune_simulation nlohmann_json::nlohmann_json
  PRIVATE feedtune_io NLopt::nlopt Pagmo::pagmo feedtune_options feedtune_fuzz_coverage)
feedtune_precompile(feedtune_tuner ${FEEDTUNE_PCH_IO})

feedtune_stage_layer(program FEEDTUNE_CLI_SOURCES)
add_executable(feedtune ${FEEDTUNE_CLI_SOURCES})
target_include_directories(feedtune PRIVATE ${FEEDTUNE_LAYER_ROOT}/program)
target_link_libraries(feedtune PRIVATE feedtune_tuner feedtune_io CLI11::CLI11 feedtune_options)
feedtune_precompile(feedtune ${FEEDTUNE_PCH_IO})

enable_testing()
add_subdirectory(tests)
if(FEEDTUNE_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
