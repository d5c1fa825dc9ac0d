#pragma once
// Private helpers for the line-oriented text formats (CSV and TUM): every parse failure
// becomes an InputError naming the file, the 1-based line and the field.

#include <omniloc/data/error.h>

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <string>
#include <string_view>
#include <vector>

namespace omniloc::data::detail {

// Splits on `sep`; when `sep` is ' ', any run of spaces or tabs separates fields.
std::vector<std::string_view> splitFields(std::string_view line, char sep);

// Strips a trailing '\r' (files written on Windows) and surrounding blanks.
std::string_view trim(std::string_view s);

class LineReader {
 public:
  explicit LineReader(const std::filesystem::path& path);
  // Next line (without '\n'); false at end of file.
  bool next(std::string_view& line);
  int lineNumber() const { return line_number_; }
  const std::string& file() const { return file_; }

  [[noreturn]] void fail(const std::string& field, const std::string& reason) const;
  double parseDouble(std::string_view text, const std::string& field) const;
  int64_t parseInt(std::string_view text, const std::string& field) const;

 private:
  std::string file_;
  std::ifstream in_;
  std::string buffer_;
  int line_number_ = 0;
};

}  // namespace omniloc::data::detail
