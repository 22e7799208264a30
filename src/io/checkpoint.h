#pragma once
// Append-only JSON-lines checkpoint shared by the long jobs (batch studies, tuning runs).
//
// Line 1 is a header naming what the checkpoint belongs to (a fingerprint of the input
// file); every further line is one finished unit of work, written with a single write(2), so a
// SIGKILL leaves at most a torn last line, which resuming drops.

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

class JsonlCheckpoint {
 public:
  /// Opens `path`. With `resume` and an existing file, reads back the records after the header
  /// (a torn last line, without its newline, is cut off) and throws InputError, the file
  /// untouched, if the header's `fingerprint_key` differs from `fingerprint`, if the first
  /// complete line is no such header, or if a later complete line is not JSON (naming the
  /// line); an empty file, or one holding only a torn header, starts afresh. Otherwise starts a
  /// new file whose header is {"feedtune_checkpoint": 1, fingerprint_key: fingerprint} plus
  /// `header_extra`.
  /// Throws std::runtime_error on I/O failure.
  JsonlCheckpoint(const std::string& path, const std::string& fingerprint_key, const std::string& fingerprint,
                  bool resume, const nlohmann::ordered_json& header_extra = nlohmann::ordered_json::object());
  ~JsonlCheckpoint();
  JsonlCheckpoint(const JsonlCheckpoint&) = delete;
  JsonlCheckpoint& operator=(const JsonlCheckpoint&) = delete;

  /// Records read back on resume, in file order.
  const std::vector<nlohmann::ordered_json>& resumed() const { return resumed_; }
  /// Appends one record as one line (one write(2)). Not thread-safe: callers serialise.
  void append(const nlohmann::ordered_json& record);
  /// Deletes the file (after the final results are safely written).
  void remove();
  const std::string& path() const { return path_; }

 private:
  std::string path_;
  int fd_ = -1;
  std::vector<nlohmann::ordered_json> resumed_;
};

}  // namespace feedtune
