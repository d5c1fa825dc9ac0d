#pragma once
// Errors in user input (files, flags, devices), reported as "file:line: field: reason".
// line 0 means the whole file (or a value with no line, such as a YAML node).

#include <stdexcept>
#include <string>

namespace omniloc::data {

class InputError : public std::runtime_error {
 public:
  InputError(std::string file, int line, std::string field, std::string reason);

  const std::string& file() const { return file_; }
  int line() const { return line_; }
  const std::string& field() const { return field_; }
  const std::string& reason() const { return reason_; }

 private:
  std::string file_;
  int line_;
  std::string field_;
  std::string reason_;
};

}  // namespace omniloc::data
