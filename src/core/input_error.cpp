#include "core/input_error.h"

#include <utility>

namespace feedtune {

namespace {

// A quoted value is capped: the value of a hostile input can be megabytes (a whole line, a
// string of a JSON file), and one error line must stay readable.
constexpr std::size_t kMaxQuotedValue = 80;

std::string capped(const std::string& value) {
  if (value.size() <= kMaxQuotedValue) return value;
  std::size_t cut = kMaxQuotedValue - 3;
  while (cut > 0 && (static_cast<unsigned char>(value[cut]) & 0xC0) == 0x80)
    --cut;  // whole UTF-8 characters
  return value.substr(0, cut) + "... (" + std::to_string(value.size()) + " bytes)";
}

std::string compose(const std::string& file, const std::string& field, const std::string& value,
                    const std::string& rule) {
  std::string msg = file.empty() ? std::string("<input>") : file;
  if (!field.empty()) msg += ": " + field;
  if (!value.empty()) msg += ": got " + capped(value);
  msg += ": " + rule;
  return msg;
}
}  // namespace

InputError::InputError(std::string file, std::string field, std::string value, std::string rule)
    : std::runtime_error(compose(file, field, value, rule)),
      file_(std::move(file)),
      field_(std::move(field)),
      value_(capped(value)),
      rule_(std::move(rule)) {}

}  // namespace feedtune
