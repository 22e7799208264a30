#pragma once
// Shared by the libFuzzer targets: each writes the fuzzer's bytes to a file and calls the
// reader a user's file goes through (path in, InputError or a value out), so the fuzzer also
// exercises the file reading in front of the parser. An InputError is the expected refusal;
// any other exception escaping the reader is a finding and aborts with its message, so that
// libFuzzer records the input.

#include "core/input_error.h"
#include "fuzz_readers.h"

#include <unistd.h>

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <fstream>
#include <string>

namespace feedtune::fuzz {

/// A folder of this process's own (fuzzers run as parallel jobs), created once.
inline const std::filesystem::path& scratch_folder() {
  static const std::filesystem::path folder = [] {
    const char* tmp = std::getenv("TMPDIR");
    std::filesystem::path p = std::filesystem::path(tmp != nullptr && *tmp != '\0' ? tmp : "/tmp") /
                              ("feedtune-fuzz-" + std::to_string(getpid()));
    std::filesystem::create_directories(p);
    // A user path CSV next to the input, so a scenario's "file": "figure_eight.csv" resolves
    // and the fuzzer reaches the path reader too.
    std::error_code ignored;
    std::filesystem::copy_file(
        std::filesystem::path(FEEDTUNE_SOURCE_DIR) / "scenarios" / "figure_eight.csv",
        p / "figure_eight.csv", std::filesystem::copy_options::overwrite_existing, ignored);
    // Removed at a normal exit (a crash leaves it, with the input, for inspection). The path
    // outlives static destruction: the handler runs after `folder` is destroyed.
    static const std::filesystem::path* const kept = new std::filesystem::path(p);
    std::atexit([] {
      std::error_code ignored;
      std::filesystem::remove_all(*kept, ignored);
    });
    return p;
  }();
  return folder;
}

/// Writes `data` to `name` in the scratch folder and returns its path.
inline std::string write_input(const std::uint8_t* data, std::size_t size,
                               const std::string& name) {
  const std::filesystem::path path = scratch_folder() / name;
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  out.close();
  if (!out) {
    std::fprintf(stderr, "fuzz: cannot write %s\n", path.c_str());
    std::abort();
  }
  return path.string();
}

/// Runs `read`; InputError is a refusal (fine), anything else a finding.
template <typename Read>
void expect_value_or_input_error(Read&& read) {
  try {
    read();
  } catch (const InputError&) {
    // the expected refusal of bad input
  } catch (const std::exception& e) {
    std::fprintf(stderr, "fuzz: finding: exception other than InputError escaped: %s\n", e.what());
    std::abort();
  } catch (...) {
    std::fprintf(stderr, "fuzz: finding: non-standard exception escaped\n");
    std::abort();
  }
}

/// The body of each fuzz target: `data` as a file for `reader`.
inline int fuzz_one(Reader reader, const std::uint8_t* data, std::size_t size) {
  const std::string path = write_input(data, size, file_name(reader));
  expect_value_or_input_error([&] { read_as(reader, path); });
  return 0;
}

}  // namespace feedtune::fuzz
