#pragma once
// Raw encoder counters to wheel angle increments [rad] per sample.
// A counter of `encoder_bits` bits wraps modulo 2^bits: the increment between samples is the
// difference taken modulo 2^bits in [-2^(bits-1), 2^(bits-1)), valid while no wheel turns
// half the counter range within one sample. Angle per count: 2 pi / (counts_per_rev * gear).

#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>

#include <Eigen/Core>

namespace omniloc::odometry {

// Count difference a -> b of a counter with `bits` bits (0 = no wrap).
int64_t countDelta(int64_t a, int64_t b, int bits);

// N x K matrix: column k holds the wheel angle increments [rad] from sample k-1 to k
// (column 0 is zero).
Eigen::MatrixXd wheelIncrements(const data::EncoderLog& log, const data::Platform& platform);

}  // namespace omniloc::odometry
