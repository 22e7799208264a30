#pragma once
// The input readers under fuzzing, each called as for a user's file: a path in, a value or an
// InputError out. Shared by the libFuzzer targets (tests/fuzz/fuzz_*.cpp) and the regression
// test that replays their findings (tests/fuzz_regression_test.cpp).

#include "io/gantry_json.h"
#include "io/log_csv.h"
#include "io/scenario_json.h"
#include "io/study_json.h"
#include "tune_json.h"

#include <array>
#include <string>

namespace feedtune::fuzz {

enum class Reader { kScenario, kStudy, kTuningJob, kGantry, kLogCsv };

inline constexpr std::array<Reader, 5> kReaders = {
    Reader::kScenario, Reader::kStudy, Reader::kTuningJob, Reader::kGantry, Reader::kLogCsv};

/// The folder of a reader's regression inputs (tests/fuzz/regressions/<name>/) and the file name
/// the fuzzer writes its input to.
inline const char* name(Reader reader) {
  switch (reader) {
    case Reader::kScenario:
      return "scenario";
    case Reader::kStudy:
      return "study";
    case Reader::kTuningJob:
      return "tuning_job";
    case Reader::kGantry:
      return "gantry";
    case Reader::kLogCsv:
      return "log_csv";
  }
  return "unknown";
}

inline const char* file_name(Reader reader) {
  return reader == Reader::kLogCsv ? "log.csv" : "input.json";
}

/// Reads `path` as the command that takes such a file does (simulate, batch, tune, trials,
/// identify). The log is read with the simulator's column layout and `--min-samples 3` (the
/// smallest the option takes), so that short inputs reach the checks behind the length check
/// (intervals, the dropped last row).
/// The gantry file is read both as a trial file and for its `gantry` block. Throws what the
/// reader throws.
inline void read_as(Reader reader, const std::string& path) {
  switch (reader) {
    case Reader::kScenario:
      (void)load_scenario(path);
      return;
    case Reader::kStudy:
      (void)load_study(path);
      return;
    case Reader::kTuningJob:
      (void)load_tuning_job(path);
      return;
    case Reader::kGantry:
      // A gantry scenario is read whole, an identify-gantry result's block alone.
      (void)load_gantry_parameters(path);
      return;
    case Reader::kLogCsv: {
      LogFormat format;
      format.minimum_samples = 3;
      (void)read_motion_log(path, format);
      return;
    }
  }
}

}  // namespace feedtune::fuzz
