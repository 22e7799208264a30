# Closed-loop cost benchmark (Google Benchmark); built only with -DFEEDTUNE_BENCHMARKS=ON.
# Run it through scripts/bench.sh, which builds Release and reports medians and the
# framework / flat-loop ratio.
find_package(benchmark REQUIRED)

add_executable(closed_loop_bench closed_loop_bench.cpp)
target_link_libraries(closed_loop_bench PRIVATE feedtune_simulation benchmark::benchmark feedtune_options)
target_compile_definitions(closed_loop_bench PRIVATE
  FEEDTUNE_GIT_REVISION="${FEEDTUNE_GIT_REVISION}"
  FEEDTUNE_BUILD_TYPE="${CMAKE_BUILD_TYPE}")

# Tuner quality (issue 16): fronts of every algorithm on ZDT1-3 and DTLZ2 (and shipped jobs
# with --job), 5 seeds; tuner/README.md "Population algorithms" quotes it.
add_executable(tuner_quality_bench tuner_quality_bench.cpp)
target_link_libraries(tuner_quality_bench PRIVATE feedtune_tuner feedtune_io feedtune_options)
