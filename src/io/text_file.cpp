#include "io/text_file.h"

#include <fstream>
#include <iterator>
#include <mutex>

namespace feedtune {

namespace {
std::mutex g_files_read_mutex;
std::vector<std::string> g_files_read;
}  // namespace

std::vector<std::string> files_read() {
  const std::lock_guard<std::mutex> lock(g_files_read_mutex);
  return g_files_read;
}

bool read_text_file(const std::string& path, std::string& text) {
  {
    const std::lock_guard<std::mutex> lock(g_files_read_mutex);
    g_files_read.push_back(path);
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  text.clear();
  // A regular file: its size, and one read. A pipe (or /dev/stdin) has no size: then, and for
  // anything beyond the size (a file that grew), read to the end in chunks.
  in.seekg(0, std::ios::end);
  const std::streamoff size = in ? static_cast<std::streamoff>(in.tellg()) : -1;
  if (size > 0) {
    in.seekg(0);
    text.resize(static_cast<std::size_t>(size));
    in.read(text.data(), static_cast<std::streamsize>(size));
    text.resize(static_cast<std::size_t>(in.gcount()));
  } else {
    in.clear();
    in.seekg(0);  // a no-op failure on a pipe, which is at its start anyway
  }
  in.clear();
  text.append(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return !in.bad();
}

}  // namespace feedtune
