#include <omniloc/odometry/encoder_decoder.h>

namespace omniloc::odometry {

int64_t countDelta(int64_t a, int64_t b, int bits) {
  if (bits == 0) return b - a;
  const uint64_t modulus = uint64_t{1} << bits;
  const uint64_t d = (static_cast<uint64_t>(b) - static_cast<uint64_t>(a)) & (modulus - 1);
  return d >= modulus / 2 ? static_cast<int64_t>(d) - static_cast<int64_t>(modulus)
                          : static_cast<int64_t>(d);
}

Eigen::MatrixXd wheelIncrements(const data::EncoderLog& log, const data::Platform& platform) {
  const double rad_per_count = platform.radPerCount();
  Eigen::MatrixXd dtheta = Eigen::MatrixXd::Zero(log.wheel_count, static_cast<Eigen::Index>(log.size()));
  for (size_t k = 1; k < log.size(); ++k)
    for (int i = 0; i < log.wheel_count; ++i)
      dtheta(i, static_cast<Eigen::Index>(k)) =
          rad_per_count * static_cast<double>(countDelta(log.at(k - 1, i), log.at(k, i), platform.encoder_bits));
  return dtheta;
}

}  // namespace omniloc::odometry
