# Closed-loop cost benchmark (Google Benchmark); built only with -DFEEDTUNE_BENCHMARKS=ON.
# Run it through scripts/bench.sh, which builds Release and reports medians and the
# framework / flat-loop ratio.
find_package(benchmark REQUIRED)

add_executable(closed_loop_bench closed_loop_bench.cpp)
target_link_libraries(closed_loop_bench PRIVATE feedtune_simulation benchmark::benchmark feedtune_options)
target_compile_definitions(closed_loop_bench PRIVATE
  FEEDTUNE_GIT_REVISION="${FEEDTUNE_GIT_REVISION}"
  FEEDTUNE_BUILD_TYPE="${CMAKE_BUILD_TYPE}")
