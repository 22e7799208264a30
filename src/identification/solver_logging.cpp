#include "identification/solver_logging.h"

#include <SuiteSparse_config.h>
#include <fmt/format.h>
#include <glog/logging.h>

#include <atomic>
#include <cstdarg>
#include <cstdio>
#include <mutex>
#include <string>
#include <string_view>

namespace feedtune {

namespace {

std::atomic<bool> g_quiet{false};
std::once_flag g_setup;
std::atomic<bool> g_configured{false};

/// The first non-blank line of a message (Ceres' evaluation errors add a page of explanation
/// that the results' own status replaces).
std::string_view first_line(std::string_view text) {
  while (!text.empty() && (text.front() == '\n' || text.front() == ' ')) text.remove_prefix(1);
  const std::size_t end = text.find('\n');
  std::string_view line = text.substr(0, end);
  while (!line.empty() && line.back() == ' ') line.remove_suffix(1);
  return line;
}

class StderrSink final : public google::LogSink {
 public:
  void send(google::LogSeverity severity, const char*, const char* base_filename, int line,
            const google::LogMessageTime&, const char* message, std::size_t length) override {
    if (g_quiet || severity < google::GLOG_WARNING) return;
    fmt::print(stderr, "ceres: {} ({}:{})\n", first_line(std::string_view(message, length)),
               base_filename, line);
  }
};

StderrSink g_sink;

std::mutex g_cholmod_mutex;
std::string g_cholmod_line;  ///< CHOLMOD writes a message in pieces: one line is printed whole

/// SuiteSparse's printf hook: CHOLMOD's warnings and errors, to stderr unless quiet.
extern "C" int cholmod_printf(const char* format, ...) {
  std::va_list args;
  va_start(args, format);
  char buffer[512];
  const int n = std::vsnprintf(buffer, sizeof buffer, format, args);
  va_end(args);
  const std::lock_guard<std::mutex> lock(g_cholmod_mutex);
  for (const char* c = buffer; *c != '\0'; ++c) {
    if (*c != '\n') {
      g_cholmod_line += *c;
      continue;
    }
    const std::string_view text = first_line(g_cholmod_line);
    if (!g_quiet && !text.empty()) fmt::print(stderr, "cholmod: {}\n", text);
    g_cholmod_line.clear();
  }
  return n;
}

void set_up() {
  // glog: no log files, no copy of its own on stderr (below FATAL, which aborts anyway); the
  // sink prints instead.
  FLAGS_logtostderr = false;
  FLAGS_alsologtostderr = false;
  FLAGS_logtostdout = false;
  FLAGS_stderrthreshold = google::GLOG_FATAL;
  FLAGS_minloglevel = google::GLOG_WARNING;
  if (!google::IsGoogleLoggingInitialized()) google::InitGoogleLogging("feedtune");
  for (const google::LogSeverity s :
       {google::GLOG_INFO, google::GLOG_WARNING, google::GLOG_ERROR, google::GLOG_FATAL})
    google::SetLogDestination(s, "");
  google::AddLogSink(&g_sink);
  SuiteSparse_config.printf_func = cholmod_printf;
}

}  // namespace

void configure_solver_logging(bool quiet) {
  std::call_once(g_setup, set_up);
  g_quiet = quiet;
  g_configured = true;
}

void ensure_solver_logging() {
  if (!g_configured) configure_solver_logging(false);
}

}  // namespace feedtune
