#pragma once
// Helpers for the tests that drive the feedtune binary: run a command and capture its output,
// start one in the background (to interrupt it), a per-test scratch folder, JSON and line
// counts of the files it writes.

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <sys/wait.h>
#include <unistd.h>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <vector>

namespace feedtune::testing {

struct CommandResult {
  int exit_code = -1;
  std::string output;  ///< stdout and stderr together
};

/// Runs `program args` through the shell and waits; `args` is shell syntax.
inline CommandResult run_feedtune(const std::string& args,
                                  const std::string& program = FEEDTUNE_BINARY) {
  const std::string command = program + " " + args + " 2>&1";
  CommandResult r;
  FILE* pipe = popen(command.c_str(), "r");
  if (!pipe) return r;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) r.output += buffer;
  const int status = pclose(pipe);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

/// Starts feedtune with `args` (no shell) in the background, output discarded; returns its pid.
inline pid_t start_feedtune(const std::vector<std::string>& args) {
  const pid_t pid = fork();
  if (pid == 0) {
    std::vector<char*> argv;
    std::string binary = FEEDTUNE_BINARY;
    argv.push_back(binary.data());
    std::vector<std::string> copy = args;
    for (std::string& a : copy) argv.push_back(a.data());
    argv.push_back(nullptr);
    if (!std::freopen("/dev/null", "w", stdout) || !std::freopen("/dev/null", "w", stderr))
      _exit(126);
    execv(binary.c_str(), argv.data());
    _exit(127);
  }
  return pid;
}

inline int count_lines(const std::string& file) {
  std::ifstream in(file);
  int n = 0;
  for (std::string line; std::getline(in, line);) ++n;
  return n;
}

/// A file's bytes.
inline std::string file_bytes(const std::filesystem::path& file) {
  std::ifstream in(file, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

/// Every regular file below `dir`, by its path relative to `dir`, with its bytes: what a
/// refusal must leave exactly as it was.
inline std::map<std::string, std::string> snapshot(const std::filesystem::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file())
      files[std::filesystem::relative(entry.path(), dir).string()] = file_bytes(entry.path());
  }
  return files;
}

/// What a shell command prints on stdout alone.
inline std::string stdout_of(const std::string& shell) {
  std::string out;
  FILE* pipe = popen(shell.c_str(), "r");
  if (!pipe) return out;
  char buffer[4096];
  while (std::fgets(buffer, sizeof buffer, pipe)) out += buffer;
  pclose(pipe);
  return out;
}

inline nlohmann::json read_json(const std::string& file) {
  std::ifstream in(file);
  return nlohmann::json::parse(in);
}

/// A fresh folder per test under the system temp dir, removed afterwards.
class ScratchDirTest : public ::testing::Test {
 protected:
  explicit ScratchDirTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           (prefix_ + std::string(::testing::UnitTest::GetInstance()->current_test_info()->name()));
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) const {
    const std::filesystem::path p = dir_ / name;
    std::ofstream(p) << text;
    return p.string();
  }
  std::string write(const std::string& name, const char* text) const {
    return write(name, std::string(text));
  }
  std::string write(const std::string& name, const nlohmann::json& j) const {
    return write(name, j.dump(2));
  }

 public:
  std::string path(const std::string& name) const { return (dir_ / name).string(); }

 protected:
  std::string prefix_;
  std::filesystem::path dir_;
};

}  // namespace feedtune::testing
