// Replays the inputs the fuzzers found (tests/fuzz/regressions/<reader>/, README "Fuzzing")
// through the same readers, in the normal build: each must be read or refused with an
// InputError, never crash or throw anything else. Among them, the findings fixed in the JSON
// reader: 100,000 nested arrays (a stack overflow in an error message's dump of the value),
// numbers beyond a double (`1e400`, found by every JSON target: nlohmann's out_of_range, exit
// 1, no file named) and a directory as a tuning job's scenario set (std::bad_alloc).

#include "fuzz/fuzz_readers.h"

#include <gtest/gtest.h>

#include <exception>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace feedtune {
namespace {

namespace fs = std::filesystem;

// An error message quotes capped values (house rule): whatever the input, one message stays
// readable on a terminal. Generous against the longest legitimate message (file path, pointer,
// a capped value, the rule with the allowed names).
constexpr std::size_t kMaxMessageChars = 2000;

const fs::path kRegressions = fs::path(FEEDTUNE_SOURCE_DIR) / "tests" / "fuzz" / "regressions";

std::vector<fs::path> inputs_in(const fs::path& folder) {
  std::vector<fs::path> files;
  if (fs::is_directory(folder))
    for (const auto& entry : fs::directory_iterator(folder))
      if (entry.is_regular_file()) files.push_back(entry.path());
  return files;
}

// Replays one input the way the fuzz target ran it: copied into a folder of its own, beside the
// user path CSV the fuzzer's folder has, under the target's file name.
void expect_read_or_refused(fuzz::Reader reader, const fs::path& input) {
  SCOPED_TRACE(input.string());
  const fs::path folder = fs::path(::testing::TempDir()) /
                          ("feedtune_fuzz_regression_" + std::string(fuzz::name(reader)));
  fs::remove_all(folder);
  fs::create_directories(folder);
  fs::copy_file(fs::path(FEEDTUNE_SOURCE_DIR) / "scenarios" / "figure_eight.csv",
                folder / "figure_eight.csv");
  const fs::path path = folder / fuzz::file_name(reader);
  fs::copy_file(input, path);
  try {
    fuzz::read_as(reader, path.string());
  } catch (const InputError& e) {
    EXPECT_EQ(e.file().empty(), false) << "an InputError names the file";
    EXPECT_LE(std::string(e.what()).size(), kMaxMessageChars) << "the message quotes capped values";
  } catch (const std::exception& e) {
    ADD_FAILURE() << "an exception other than InputError escaped: " << e.what();
  }
  fs::remove_all(folder);
}

TEST(FuzzRegression, EveryFoundInputIsReadOrRefusedWithAnInputError) {
  int replayed = 0;
  for (const fuzz::Reader reader : fuzz::kReaders) {
    for (const fs::path& input : inputs_in(kRegressions / fuzz::name(reader))) {
      expect_read_or_refused(reader, input);
      ++replayed;
    }
  }
  // The folders ship with inputs: an empty replay means the folder moved, not that all is well.
  EXPECT_GT(replayed, 0) << "no inputs under " << kRegressions;
}

}  // namespace
}  // namespace feedtune
