#include "cli/command_support.h"

#include "distributed/cluster.h"

#include "core/input_error.h"
#include "io/results_json.h"

#include <fmt/format.h>

#include <charconv>
#include <cmath>
#include <csignal>
#include <filesystem>

namespace feedtune {

std::string default_results_path(const std::string& name, const std::string& command) {
  return (std::filesystem::path("results") / (name + "_" + command + ".json")).string();
}

nlohmann::ordered_json command_context(const OutputFiles& out, int threads) {
  nlohmann::ordered_json extra = {{"cli11", CLI11_VERSION}};
  if (threads > 0) extra["threads"] = threads;
  if (cluster::active()) extra["mpi_ranks"] = cluster::size();  // rank 0 and its workers
  const nlohmann::ordered_json provenance = out.provenance();
  for (auto it = provenance.begin(); it != provenance.end(); ++it) extra[it.key()] = *it;
  return make_context(extra);
}

InterruptScope::InterruptScope(void (*handler)(int)) {
  std::signal(SIGINT, handler);
  if (cluster::active()) std::signal(SIGTERM, handler);
}

void InterruptScope::end() const {
  std::signal(SIGINT, SIG_DFL);
  if (cluster::active()) std::signal(SIGTERM, SIG_DFL);
}

std::string claim_checkpoint(OutputFiles& out, const std::string& default_results, bool resume,
                             bool restart) {
  if (resume && restart)
    throw InputError("command line", "--restart", "", "--resume and --restart exclude each other");
  const std::string base = out.results_to_stdout() ? default_results : out.results_path();
  const std::string path = base + ".checkpoint.jsonl";
  out.claim(path, "--resume", /*existing_ok=*/true);
  std::error_code ec;
  if (std::filesystem::exists(path, ec) && !resume && !restart) {
    throw InputError(
        path, "--resume", "",
        "an earlier run left this checkpoint of its finished work: --resume continues it, "
        "--restart discards it and starts over");
  }
  return path;
}

CLI::Option* add_output_option(CLI::App* command, std::string& output,
                               const std::string& default_name) {
  return command->add_option(
      "-o,--output", output,
      fmt::format("Results JSON; - writes it to stdout (default {})", default_name));
}

CLI::Option* add_force_flag(CLI::App* command, bool& force) {
  return command->add_flag(
      "--force", force,
      "Replace existing output files that another command or input wrote (never an input)");
}

namespace {
CLI::Validator integer_from_one_to(int maximum) {
  return CLI::Validator(
      [maximum](std::string& text) -> std::string {
        long long value = 0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
        if (ec != std::errc() || end != text.data() + text.size() || value < 1 || value > maximum) {
          return fmt::format("must be an integer from 1 to {} (got {})", maximum, text);
        }
        return {};
      },
      "");
}
}  // namespace

const CLI::Validator& at_least_one() {
  static const CLI::Validator validator = integer_from_one_to(std::numeric_limits<int>::max());
  return validator;
}

const CLI::Validator& thread_count() {
  static const CLI::Validator validator = integer_from_one_to(kMaxThreads);
  return validator;
}

namespace {
CLI::Validator real_at_least(double minimum, bool strict) {
  return CLI::Validator(
      [minimum, strict](std::string& text) -> std::string {
        double value = 0.0;
        const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
        const bool ok = ec == std::errc() && end == text.data() + text.size() &&
                        std::isfinite(value) && (strict ? value > minimum : value >= minimum);
        return ok ? std::string()
                  : fmt::format("must be a finite number {} {} (got {})",
                                strict ? ">" : ">=", minimum, text);
      },
      "");
}
}  // namespace

const CLI::Validator& positive_number() {
  static const CLI::Validator validator = real_at_least(0.0, true);
  return validator;
}

const CLI::Validator& non_negative_number() {
  static const CLI::Validator validator = real_at_least(0.0, false);
  return validator;
}

std::string version_text() {
  return fmt::format("feedtune {} (git {}, {} build)", feedtune_version(), feedtune_git_revision(),
                     feedtune_build_type());
}

}  // namespace feedtune
