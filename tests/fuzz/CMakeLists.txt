# libFuzzer targets (FEEDTUNE_FUZZ=ON, clang): one per input reader, each fed through the same
# entry a user's file goes through. scripts/fuzz.sh builds and runs them; README "Fuzzing".
set(FEEDTUNE_FUZZ_TARGETS fuzz_scenario fuzz_study fuzz_tuning_job fuzz_gantry fuzz_log_csv)
foreach(target ${FEEDTUNE_FUZZ_TARGETS})
  add_executable(${target} ${target}.cpp)
  target_link_libraries(${target} PRIVATE feedtune_tuner feedtune_io feedtune_options
    feedtune_fuzz_coverage)
  target_link_options(${target} PRIVATE -fsanitize=fuzzer)
  target_compile_definitions(${target} PRIVATE FEEDTUNE_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endforeach()
add_custom_target(fuzz_targets DEPENDS ${FEEDTUNE_FUZZ_TARGETS})
