#include "io/output_files.h"

#include "core/input_error.h"
#include "io/json_reader.h"
#include "io/text_file.h"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <stdexcept>

namespace feedtune {

namespace fs = std::filesystem;

namespace {

constexpr int kMaxLinkHops = 40;  // as the kernel's own limit (ELOOP)

fs::path resolved(const std::string& path) {
  std::error_code ec;
  fs::path p = fs::weakly_canonical(fs::absolute(path), ec);
  return ec ? fs::absolute(path).lexically_normal() : p;
}

bool same_file(const std::string& a, const std::string& b) {
  std::error_code ec;
  if (fs::exists(a, ec) && fs::exists(b, ec)) {
    const bool equivalent = fs::equivalent(a, b, ec);
    if (!ec) return equivalent;
  }
  return resolved(a) == resolved(b);
}

// The file a path finally names, following a chain of symbolic links (also a dangling one,
// whose target is yet to be created).
fs::path link_target(const fs::path& path) {
  fs::path p = path;
  for (int hop = 0;; ++hop) {
    std::error_code ec;
    if (!fs::is_symlink(fs::symlink_status(p, ec))) return p;
    if (hop == kMaxLinkHops)
      throw std::runtime_error(fmt::format("{}: too many levels of symbolic links", path.string()));
    const fs::path to = fs::read_symlink(p, ec);
    if (ec)
      throw std::runtime_error(
          fmt::format("{}: cannot read the link: {}", p.string(), ec.message()));
    p = to.is_absolute() ? to : p.parent_path() / to;
  }
}

// The paths of the sidecar files a results document names (keys ending in "_file"), relative
// to the results' folder as the writers record them.
void collect_named_files(const nlohmann::json& value, const fs::path& folder,
                         std::vector<std::string>& out) {
  if (value.is_object()) {
    for (auto it = value.begin(); it != value.end(); ++it) {
      const std::string& key = it.key();
      if (it->is_string() && key.size() > 5 && key.compare(key.size() - 5, 5, "_file") == 0) {
        const fs::path named(it->get<std::string>());
        if (!named.empty())
          out.push_back(resolved((named.is_absolute() ? named : folder / named).string()).string());
      } else {
        collect_named_files(*it, folder, out);
      }
    }
  } else if (value.is_array()) {
    for (const nlohmann::json& v : value) collect_named_files(v, folder, out);
  }
}

// An output file's content, read without recording it as an input.
bool read_output(const std::string& path, std::string& text) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return !in.bad();
}

}  // namespace

OutputFiles::OutputFiles(std::string command, std::vector<std::string> inputs, bool force)
    : command_(std::move(command)), force_(force) {
  for (const std::string& in : inputs) inputs_.push_back(resolved(in).string());
}

std::string OutputFiles::claim_results(const std::string& requested,
                                       const std::string& default_path, const std::string& option) {
  if (requested == "-") {
    to_stdout_ = true;
    results_ = "-";
    // Keep the real stdout for the JSON and send every other stdout print to stderr.
    std::fflush(stdout);
    results_fd_ = ::dup(STDOUT_FILENO);
    if (results_fd_ < 0 || ::dup2(STDERR_FILENO, STDOUT_FILENO) < 0) {
      throw std::runtime_error(
          fmt::format("stdout: cannot set it aside for the results: {}", std::strerror(errno)));
    }
    return results_;
  }
  results_ = requested.empty() ? default_path : requested;
  claim(results_, requested.empty() ? option + " (its default, " + default_path + ")" : option);
  return results_;
}

void OutputFiles::refuse_stdout(const std::string& path, const std::string& option) {
  if (path == "-") {
    throw InputError(path, option, "-", "only the results JSON (-o -) can go to stdout");
  }
}

void OutputFiles::claim(const std::string& path, const std::string& option, bool existing_ok) {
  // claim_results() takes "-" itself; here it is always another output, with -o - or without.
  refuse_stdout(path, option);
  check_not_input(path, option);
  const std::string r = resolved(path).string();
  if (std::find(claimed_.begin(), claimed_.end(), r) != claimed_.end()) {
    throw InputError(path, option, "", "the same file is named for two outputs of this command");
  }
  std::error_code ec;
  const fs::file_status status = fs::status(path, ec);
  if (fs::is_directory(status)) {
    throw InputError(path, option, "", "is a directory: name a file");
  }
  if (fs::exists(status) && !existing_ok && !force_) {
    const bool is_results = path == results_;
    const bool ours = is_results ? written_by_us(path)
                                 : std::find(owned_sidecars_.begin(), owned_sidecars_.end(), r) !=
                                       owned_sidecars_.end();
    if (!ours) {
      throw InputError(
          path, option, "",
          fmt::format("the file exists and was not written by `feedtune {}` from the same input: "
                      "name another file, or give --force to replace it",
                      command_));
    }
  }
  claimed_.push_back(r);
}

void OutputFiles::check_not_input(const std::string& path, const std::string& option) const {
  std::vector<std::string> inputs = files_read();
  inputs.insert(inputs.end(), inputs_.begin(), inputs_.end());
  for (const std::string& in : inputs) {
    if (same_file(path, in)) {
      throw InputError(
          path, option, "",
          fmt::format("is an input of this command ({}): writing it would destroy it", in));
    }
  }
}

bool OutputFiles::written_by_us(const std::string& path) {
  std::string text;
  if (!read_output(path, text)) return false;
  nlohmann::json doc;
  try {
    doc = parse_json_text(text, path);
  } catch (const InputError&) {
    return false;
  }
  if (!doc.is_object() || !doc.contains("context") || !doc["context"].is_object()) return false;
  const nlohmann::json& c = doc["context"];
  if (c.value("command", std::string()) != command_ || !c.contains("inputs") ||
      c["inputs"] != nlohmann::json(inputs_)) {
    return false;
  }
  collect_named_files(doc, resolved(path).parent_path(), owned_sidecars_);
  return true;
}

nlohmann::ordered_json OutputFiles::provenance() const {
  return {{"command", command_}, {"inputs", inputs_}};
}

void OutputFiles::write_results(const std::string& text) const {
  if (!to_stdout_) {
    write_file_atomically(results_, text);
    return;
  }
  std::fflush(stdout);
  std::size_t written = 0;
  while (written < text.size()) {
    const ssize_t n = ::write(results_fd_, text.data() + written, text.size() - written);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0)
      throw std::runtime_error(
          fmt::format("stdout: cannot write the results: {}", std::strerror(errno)));
    written += static_cast<std::size_t>(n);
  }
}

void write_file_atomically(const std::string& path, const std::string& text) {
  const fs::path target = link_target(fs::path(path));
  if (target.has_parent_path()) fs::create_directories(target.parent_path());
  const fs::path temp = target.string() + fmt::format(".tmp{}", static_cast<long>(getpid()));
  {
    std::ofstream out(temp, std::ios::binary | std::ios::trunc);
    if (!out)
      throw std::runtime_error(
          fmt::format("{}: cannot write: {}", temp.string(), std::strerror(errno)));
    out << text;
    out.flush();
    if (!out) {
      std::error_code ec;
      fs::remove(temp, ec);
      throw std::runtime_error(fmt::format("{}: write failed", temp.string()));
    }
  }
  std::error_code ec;
  fs::rename(temp, target, ec);
  if (ec) {
    fs::remove(temp, ec);
    throw std::runtime_error(fmt::format("{}: cannot rename into place: {}", path, ec.message()));
  }
}

}  // namespace feedtune
