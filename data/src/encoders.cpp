#include <omniloc/data/encoders.h>

#include <omniloc/data/error.h>

#include <fmt/format.h>
#include <fmt/os.h>

#include "csv.h"

namespace omniloc::data {

EncoderLog readEncoders(const std::filesystem::path& path, const EncoderReadOptions& options) {
  detail::LineReader reader(path);
  std::string_view line;
  if (!reader.next(line)) reader.fail("header", "empty file (expected header t,enc1,...,encN)");
  std::vector<std::string_view> header = detail::splitFields(line, ',');
  if (header.size() < 4 || header[0] != "t")
    reader.fail("header", fmt::format("expected t,enc1,...,encN with N >= 3, got \"{}\"", line));
  for (size_t i = 1; i < header.size(); ++i)
    if (header[i] != fmt::format("enc{}", i))
      reader.fail("header", fmt::format("column {} must be enc{}, got \"{}\"", i + 1, i, header[i]));

  EncoderLog log;
  log.wheel_count = static_cast<int>(header.size()) - 1;
  std::vector<std::string> names;
  for (size_t i = 1; i < header.size(); ++i) names.emplace_back(header[i]);
  while (reader.next(line)) {
    if (line.empty()) reader.fail("", "empty line");
    std::vector<std::string_view> f = detail::splitFields(line, ',');
    if (f.size() != header.size())
      reader.fail("", fmt::format("expected {} columns, got {}", header.size(), f.size()));
    const double t = reader.parseDouble(f[0], "t");
    if (!options.allow_non_increasing_time && !log.t_encoder_s.empty() && !(t > log.t_encoder_s.back()))
      reader.fail("t", fmt::format("time does not increase ({} after {})", t, log.t_encoder_s.back()));
    log.t_encoder_s.push_back(t);
    for (size_t i = 1; i < f.size(); ++i) log.ticks.push_back(reader.parseInt(f[i], names[i - 1]));
  }
  if (log.t_encoder_s.empty()) reader.fail("", "no samples after the header");
  return log;
}

void writeEncoders(const EncoderLog& log, const std::filesystem::path& path) {
  auto out = fmt::output_file(path.string());
  out.print("t");
  for (int i = 1; i <= log.wheel_count; ++i) out.print(",enc{}", i);
  out.print("\n");
  for (size_t k = 0; k < log.size(); ++k) {
    out.print("{:.6f}", log.t_encoder_s[k]);
    for (int i = 0; i < log.wheel_count; ++i) out.print(",{}", log.at(k, i));
    out.print("\n");
  }
}

}  // namespace omniloc::data
