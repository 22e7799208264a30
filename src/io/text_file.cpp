#include "io/text_file.h"

#include "core/input_error.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <mutex>
#include <system_error>

namespace feedtune {

namespace {

[[noreturn]] void fail(const std::string& path, std::string_view what, int error) {
  std::string reason;
  switch (error) {
    case ENOENT:
      reason = "no such file";
      break;
    case EISDIR:
      reason = "it is a directory, not a file";
      break;
    case EACCES:
    case EPERM:
      reason = "permission denied";
      break;
    case ENOTDIR:
      reason = "a part of the path is a file, not a directory";
      break;
    default:
      reason = std::generic_category().message(error);
  }
  throw InputError(path, "", "", "cannot open " + std::string(what) + ": " + reason);
}

std::mutex g_files_read_mutex;
std::vector<std::string> g_files_read;

/// Closes the descriptor on every path out.
struct Descriptor {
  int fd;
  ~Descriptor() {
    if (fd >= 0) ::close(fd);
  }
};

}  // namespace

std::string read_text_file(const std::string& path, std::string_view what) {
  {
    const std::lock_guard<std::mutex> lock(g_files_read_mutex);
    g_files_read.push_back(path);
  }
  // POSIX calls rather than std::ifstream: it opens a directory and reports its size as
  // 2^63 (std::bad_alloc), and it loses errno, which names why a file cannot be read.
  const Descriptor file{::open(path.c_str(), O_RDONLY | O_CLOEXEC)};
  if (file.fd < 0) fail(path, what, errno);
  struct stat info {};
  if (::fstat(file.fd, &info) != 0) fail(path, what, errno);
  if (S_ISDIR(info.st_mode)) fail(path, what, EISDIR);

  std::string text;
  // A regular file: its size (and one byte to see the end without growing), one read. A pipe
  // has no size: then, and for anything beyond the size (a file that grew), read in chunks.
  std::size_t filled = 0;
  if (S_ISREG(info.st_mode) && info.st_size > 0)
    text.resize(static_cast<std::size_t>(info.st_size) + 1);
  constexpr std::size_t kChunk = 1 << 16;
  while (true) {
    if (filled == text.size()) text.resize(text.size() + kChunk);
    const ssize_t got = ::read(file.fd, text.data() + filled, text.size() - filled);
    if (got < 0) {
      if (errno == EINTR) continue;
      fail(path, what, errno);
    }
    if (got == 0) break;
    filled += static_cast<std::size_t>(got);
  }
  text.resize(filled);
  return text;
}

std::vector<std::string> files_read() {
  const std::lock_guard<std::mutex> lock(g_files_read_mutex);
  return g_files_read;
}

}  // namespace feedtune
