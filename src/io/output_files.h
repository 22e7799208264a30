#pragma once
// Output files: which files a command may write, decided before any work starts, and how it
// writes them. One policy for every command (README "Output files"):
//
// - An output is never a file the command read (every file opened through read_text_file
//   counts, so a scenario's user path CSV is an input too), nor another output of the same
//   command. Paths are compared resolved: symbolic links followed, hard links by inode.
// - An existing file is replaced only when the same command wrote it from the same inputs: a
//   results JSON whose `context.command` and `context.inputs` match, or a file that such
//   results name in a `*_file` key (the log, the validation log, the points scenario, the CSV).
//   Any other existing file needs --force. A directory is never replaced.
// - A results path of "-" writes the results JSON to stdout. From the claim on, everything
//   else the process prints on stdout (the human summary, any library's chatter) goes to
//   stderr, so stdout carries nothing but the JSON.
// - Writing is atomic (a temporary file in the target's folder, then rename(2)). Through a
//   symbolic link the link's target is replaced and the link is kept.
//
// Misuse of the rules is an InputError naming the file, the option and the rule.

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

namespace feedtune {

class OutputFiles {
 public:
  /// `command` is the subcommand ("simulate", "tune", ...); `inputs` the files whose content
  /// determines the results (recorded in the results' context as provenance). `force` is the
  /// command's --force.
  OutputFiles(std::string command, std::vector<std::string> inputs, bool force);

  /// The results file: `requested` as given to -o, "" for `default_path`, "-" for stdout.
  /// Returns the path to report (the requested one, or "-"). Throws InputError.
  std::string claim_results(const std::string& requested, const std::string& default_path,
                            const std::string& option = "-o");
  /// A further output (a log, a sidecar, a checkpoint) named by `option`. With `existing_ok`
  /// an existing file is accepted as it is (a checkpoint that --resume continues). Throws
  /// InputError.
  void claim(const std::string& path, const std::string& option, bool existing_ok = false);
  /// The stdout rule claim() applies, for a name other outputs' names are derived from (a log
  /// per controller): "-" is refused, since only the results JSON goes to stdout.
  static void refuse_stdout(const std::string& path, const std::string& option);

  bool results_to_stdout() const { return to_stdout_; }
  const std::string& results_path() const { return results_; }
  /// The context entries `command` and `inputs` (absolute paths) that make the results
  /// replaceable by the same command later.
  nlohmann::ordered_json provenance() const;
  /// Writes the results JSON text to stdout or atomically to the results file.
  void write_results(const std::string& text) const;

 private:
  void check_not_input(const std::string& path, const std::string& option) const;
  bool written_by_us(const std::string& path);

  std::string command_;
  std::vector<std::string> inputs_;  ///< absolute, as given (provenance)
  bool force_;
  bool to_stdout_ = false;
  int results_fd_ = -1;  ///< the original stdout, with -o - (stdout itself then is stderr)
  std::string results_;
  std::vector<std::string> owned_sidecars_;  ///< resolved paths the old results name
  std::vector<std::string> claimed_;         ///< resolved paths of outputs claimed so far
};

/// Writes `text` to `path` atomically (temporary file in the same folder, then rename), so a
/// reader never sees a half-written file and a failure leaves any old file untouched. A
/// symbolic link is kept: its target is replaced. Creates missing parent folders. Throws
/// std::runtime_error on I/O failure.
void write_file_atomically(const std::string& path, const std::string& text);

}  // namespace feedtune
