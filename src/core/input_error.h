#pragma once
// InputError: the one exception type for bad user input (scenario files, logs, CSV paths).
// It names the file, the field (a JSON pointer, or "line L, column C" for CSV), the value
// found and the rule it broke, so a user can fix the input without reading code.

#include <stdexcept>
#include <string>

namespace feedtune {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, std::string field, std::string value, std::string rule);

  const std::string& file() const { return file_; }
  const std::string& field() const { return field_; }
  const std::string& value() const { return value_; }
  const std::string& rule() const { return rule_; }

 private:
  std::string file_, field_, value_, rule_;
};

}  // namespace feedtune
