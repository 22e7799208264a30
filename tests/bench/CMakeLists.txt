# Closed-loop cost benchmark (Google Benchmark); built only with -DFEEDTUNE_BENCHMARKS=ON.
# Run it through scripts/bench.sh, which builds Release and reports medians and the
# framework / flat-loop ratio.
find_package(benchmark REQUIRED)
find_package(xsimd REQUIRED)

# simd_yardstick.cpp holds the flat SIMD yardstick (64 lanes, xsimd): only it is built for
# AVX2 + FMA (called after a CPU check), and without contraction so that its arithmetic is the
# scalar loops'. closed_loop_bench.cpp keeps the library's flags: its scalar flat loops must
# stay bit-identical to simulate().
add_executable(closed_loop_bench closed_loop_bench.cpp simd_yardstick.cpp)
set_source_files_properties(simd_yardstick.cpp PROPERTIES COMPILE_OPTIONS "-mavx2;-mfma;-ffp-contract=off")
target_link_libraries(closed_loop_bench PRIVATE feedtune_simulation benchmark::benchmark feedtune_options)
# Debian's xsimd target names "xtl" as a link library without finding it (xtl is only for its
# complex-number extension, unused here): take the header-only target's include directories.
target_include_directories(closed_loop_bench SYSTEM PRIVATE
  $<TARGET_PROPERTY:xsimd,INTERFACE_INCLUDE_DIRECTORIES>)
target_compile_definitions(closed_loop_bench PRIVATE
  FEEDTUNE_GIT_REVISION="${FEEDTUNE_GIT_REVISION}"
  FEEDTUNE_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

# Tuner quality (issue 16): fronts of every algorithm on ZDT1-3 and DTLZ2 (and shipped jobs
# with --job), 5 seeds; tuner/README.md "Population algorithms" quotes it.
add_executable(tuner_quality_bench tuner_quality_bench.cpp)
target_link_libraries(tuner_quality_bench PRIVATE feedtune_tuner feedtune_io feedtune_options)
