#pragma once
// `encoders.csv`: header `t,enc1,...,encN`; t [s] on the encoder clock, strictly increasing;
// raw counter values (integers, wrapping modulo 2^encoder_bits when the platform says so).

#include <cstdint>
#include <filesystem>
#include <vector>

namespace omniloc::data {

struct EncoderLog {
  int wheel_count = 0;
  std::vector<double> t_encoder_s;  // one per sample
  std::vector<int64_t> ticks;       // row-major: sample k, wheel i at k * wheel_count + i

  size_t size() const { return t_encoder_s.size(); }
  int64_t at(size_t sample, int wheel) const {
    return ticks[sample * static_cast<size_t>(wheel_count) + static_cast<size_t>(wheel)];
  }
};

struct EncoderReadOptions {
  // Keep samples whose t does not exceed the previous one (odometry::decodeEncoders reports
  // and drops them by its stated rule) instead of rejecting the file.
  bool allow_non_increasing_time = false;
};

// Throws InputError (file:line: field: reason) on any malformed line.
EncoderLog readEncoders(const std::filesystem::path& path, const EncoderReadOptions& options = {});
void writeEncoders(const EncoderLog& log, const std::filesystem::path& path);

}  // namespace omniloc::data
