#include "core/input_error.h"

#include <utility>

namespace feedtune {

namespace {
std::string compose(const std::string& file, const std::string& field, const std::string& value,
                    const std::string& rule) {
  std::string msg = file.empty() ? std::string("<input>") : file;
  if (!field.empty()) msg += ": " + field;
  if (!value.empty()) msg += ": got " + value;
  msg += ": " + rule;
  return msg;
}
}  // namespace

InputError::InputError(std::string file, std::string field, std::string value, std::string rule)
    : std::runtime_error(compose(file, field, value, rule)),
      file_(std::move(file)),
      field_(std::move(field)),
      value_(std::move(value)),
      rule_(std::move(rule)) {}

}  // namespace feedtune
