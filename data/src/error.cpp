#include <omniloc/data/error.h>

#include <fmt/format.h>

namespace omniloc::data {
namespace {
std::string formatMessage(const std::string& file, int line, const std::string& field,
                          const std::string& reason) {
  std::string where = line > 0 ? fmt::format("{}:{}", file, line) : file;
  if (field.empty()) return fmt::format("{}: {}", where, reason);
  return fmt::format("{}: {}: {}", where, field, reason);
}
}  // namespace

InputError::InputError(std::string file, int line, std::string field, std::string reason)
    : std::runtime_error(formatMessage(file, line, field, reason)),
      file_(std::move(file)),
      line_(line),
      field_(std::move(field)),
      reason_(std::move(reason)) {}

}  // namespace omniloc::data
