#include "io/text_file.h"

#include <fstream>

namespace feedtune {

bool read_text_file(const std::string& path, std::string& text) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  if (!in) return false;
  const std::streamoff size = in.tellg();
  if (size < 0) return false;
  text.resize(static_cast<std::size_t>(size));
  in.seekg(0);
  in.read(text.data(), static_cast<std::streamsize>(size));
  return static_cast<std::streamoff>(in.gcount()) == size;
}

}  // namespace feedtune
