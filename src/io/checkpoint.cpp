#include "io/checkpoint.h"

#include "core/input_error.h"

#include <fcntl.h>
#include <fmt/format.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>

namespace feedtune {

JsonlCheckpoint::JsonlCheckpoint(const std::string& path, const std::string& fingerprint_key,
                                 const std::string& fingerprint, bool resume,
                                 const nlohmann::ordered_json& header_extra)
    : path_(path) {
  namespace fs = std::filesystem;
  if (fs::path(path).has_parent_path()) fs::create_directories(fs::path(path).parent_path());
  std::size_t valid_bytes = 0;
  bool have_header = false;
  if (resume && fs::exists(path)) {
    std::ifstream in(path, std::ios::binary);
    std::string line;
    std::size_t offset = 0;
    int line_number = 0;
    // A record is written whole with its newline, so only the last line can be torn (a kill
    // mid-write); it is dropped. Any complete line that does not read is damage from outside:
    // refused, the file untouched, since reading on past it or starting afresh would destroy
    // the records it holds.
    const auto damaged = [&](const std::string& rule) {
      const std::string excerpt = nlohmann::json(line.substr(0, 40)).dump(
          -1, ' ', false, nlohmann::json::error_handler_t::replace);
      return InputError(path, fmt::format("line {}", line_number), excerpt,
                        rule + ": move the file away, or give --restart to replace it");
    };
    while (std::getline(in, line)) {
      if (in.eof()) break;  // torn last line (no newline): drop it
      ++line_number;
      nlohmann::ordered_json j;
      try {
        j = nlohmann::ordered_json::parse(line);
      } catch (const nlohmann::json::parse_error&) {
        throw damaged(have_header ? "a complete record that is not JSON (a damaged checkpoint)"
                                  : "not a feedtune checkpoint (its first line is not JSON)");
      }
      if (!have_header) {
        if (!j.is_object() || !j.contains(fingerprint_key)) {
          throw damaged("not a feedtune checkpoint (no " + fingerprint_key + " in its first line)");
        }
        if (j[fingerprint_key] != fingerprint) {
          throw InputError(path, fingerprint_key, j[fingerprint_key].dump(),
                           "this checkpoint belongs to another version of the input (" + fingerprint +
                               "): delete it or run without --resume");
        }
        have_header = true;
      } else {
        resumed_.push_back(std::move(j));
      }
      offset += line.size() + 1;
      valid_bytes = offset;
    }
  }
  const int flags = O_WRONLY | O_CREAT | O_APPEND | O_CLOEXEC | (have_header ? 0 : O_TRUNC);
  fd_ = ::open(path.c_str(), flags, 0644);
  if (fd_ < 0) throw std::runtime_error(fmt::format("{}: cannot open checkpoint: {}", path, std::strerror(errno)));
  if (have_header) {
    if (::ftruncate(fd_, static_cast<off_t>(valid_bytes)) != 0) {
      throw std::runtime_error(fmt::format("{}: cannot truncate torn checkpoint: {}", path, std::strerror(errno)));
    }
  } else {
    nlohmann::ordered_json header = {{"feedtune_checkpoint", 1}, {fingerprint_key, fingerprint}};
    for (auto it = header_extra.begin(); it != header_extra.end(); ++it) header[it.key()] = *it;
    append(header);
  }
}

JsonlCheckpoint::~JsonlCheckpoint() {
  if (fd_ >= 0) ::close(fd_);
}

void JsonlCheckpoint::append(const nlohmann::ordered_json& record) {
  const std::string line = record.dump() + "\n";
  std::size_t written = 0;
  while (written < line.size()) {
    const ssize_t n = ::write(fd_, line.data() + written, line.size() - written);
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(fmt::format("{}: cannot append to checkpoint: {}", path_, std::strerror(errno)));
    }
    written += static_cast<std::size_t>(n);
  }
}

void JsonlCheckpoint::remove() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
  std::error_code ec;
  std::filesystem::remove(path_, ec);
}

}  // namespace feedtune
