#pragma once
// What every subcommand shares: default output names, the results' context with the
// provenance that makes them replaceable, the checkpoint policy, and option conventions.

#include "io/output_files.h"

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include <string>

namespace feedtune {

/// results/<name>_<command>.json: the command in the name, so the results of `simulate` and
/// `tune` on files of one name never collide.
std::string default_results_path(const std::string& name, const std::string& command);

/// The results' `context` block (make_context) with the CLI library's version, the
/// provenance (`command`, `inputs`) and, when `threads` > 0, the thread count.
nlohmann::ordered_json command_context(const OutputFiles& out, int threads = 0);

/// The checkpoint of a batch or tuning run: <results path>.checkpoint.jsonl (with -o -, beside
/// the default results path). An existing checkpoint is never discarded silently: without
/// --resume or --restart the command is refused naming both; --restart starts over.
/// Claims the path as an output. Throws InputError.
std::string claim_checkpoint(OutputFiles& out, const std::string& default_results, bool resume,
                             bool restart);

/// "-o,--output" with the house text: "-" for stdout, the default shown.
CLI::Option* add_output_option(CLI::App* command, std::string& output,
                               const std::string& default_name);
/// --force: replace existing files that another command or input wrote.
CLI::Option* add_force_flag(CLI::App* command, bool& force);

/// An integer option that must be >= 1 (evaluations, every-n-th), with a readable message:
/// "must be an integer from 1 to 2147483647 (got X)".
const CLI::Validator& at_least_one();

/// The most threads a command takes (--jobs, --threads): far above a machine's cores, and far
/// below what an operating system lets one process start (100,000 OpenMP threads crashed the
/// process here, past the user's process limit, instead of an error).
inline constexpr int kMaxThreads = 1024;

/// A thread count: an integer from 1 to kMaxThreads, with the same kind of message.
const CLI::Validator& thread_count();

/// A real-valued option that must be finite and > 0 (or >= 0), with a readable message
/// (CLI11's own prints the whole range of a double).
const CLI::Validator& positive_number();
const CLI::Validator& non_negative_number();

/// While it lives, SIGINT calls `handler` (which sets the command's interrupt flag), and so does
/// SIGTERM in an MPI job: mpirun forwards a Ctrl-C to the ranks as SIGTERM
/// (distributed/cluster.h). end() (or the destructor) restores the default actions.
class InterruptScope {
 public:
  explicit InterruptScope(void (*handler)(int));
  ~InterruptScope() { end(); }
  InterruptScope(const InterruptScope&) = delete;
  InterruptScope& operator=(const InterruptScope&) = delete;
  void end() const;
};

/// `feedtune --version`: version and git revision.
std::string version_text();

}  // namespace feedtune
