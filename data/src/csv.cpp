#include "csv.h"

#include <charconv>
#include <cmath>

#include <fmt/format.h>

namespace omniloc::data::detail {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.back() == '\r' || s.back() == ' ' || s.back() == '\t')) s.remove_suffix(1);
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  return s;
}

std::vector<std::string_view> splitFields(std::string_view line, char sep) {
  std::vector<std::string_view> out;
  if (sep == ' ') {
    size_t i = 0;
    while (i < line.size()) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t')) ++i;
      if (i >= line.size()) break;
      size_t j = i;
      while (j < line.size() && line[j] != ' ' && line[j] != '\t') ++j;
      out.push_back(line.substr(i, j - i));
      i = j;
    }
    return out;
  }
  size_t start = 0;
  while (true) {
    size_t pos = line.find(sep, start);
    out.push_back(trim(line.substr(start, pos == std::string_view::npos ? pos : pos - start)));
    if (pos == std::string_view::npos) break;
    start = pos + 1;
  }
  return out;
}

LineReader::LineReader(const std::filesystem::path& path) : file_(path.string()), in_(path) {
  if (!in_) throw InputError(file_, 0, "", "cannot open file");
}

bool LineReader::next(std::string_view& line) {
  if (!std::getline(in_, buffer_)) return false;
  ++line_number_;
  line = trim(buffer_);
  return true;
}

void LineReader::fail(const std::string& field, const std::string& reason) const {
  throw InputError(file_, line_number_, field, reason);
}

double LineReader::parseDouble(std::string_view text, const std::string& field) const {
  double value = 0.0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty()) fail(field, "empty value");
  if (ec != std::errc() || ptr != end) fail(field, fmt::format("not a number: \"{}\"", text));
  if (!std::isfinite(value)) fail(field, fmt::format("not finite: \"{}\"", text));
  return value;
}

int64_t LineReader::parseInt(std::string_view text, const std::string& field) const {
  int64_t value = 0;
  const char* end = text.data() + text.size();
  auto [ptr, ec] = std::from_chars(text.data(), end, value);
  if (text.empty()) fail(field, "empty value");
  if (ec == std::errc::result_out_of_range) fail(field, fmt::format("integer out of range: \"{}\"", text));
  if (ec != std::errc() || ptr != end) fail(field, fmt::format("not an integer: \"{}\"", text));
  return value;
}

}  // namespace omniloc::data::detail
