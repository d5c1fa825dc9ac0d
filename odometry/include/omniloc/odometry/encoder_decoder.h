#pragma once
// Raw encoder counters to wheel angle increments [rad] per sample.
// A counter of `encoder_bits` bits wraps modulo 2^bits: the increment between samples is the
// difference taken modulo 2^bits in [-2^(bits-1), 2^(bits-1)), valid while no wheel turns
// half the counter range within one sample. Angle per count: 2 pi / (counts_per_rev * gear).

#include <omniloc/data/encoders.h>
#include <omniloc/data/platform.h>

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace omniloc::odometry {

// Count difference a -> b of a counter with `bits` bits (0 = no wrap).
int64_t countDelta(int64_t a, int64_t b, int bits);

// N x K matrix: column k holds the wheel angle increments [rad] from sample k-1 to k
// (column 0 is zero). Raw counts times the angle per count: the travel model of the platform
// (travel_model.h) is not applied here (decodeEncoders and deadReckon apply it).
Eigen::MatrixXd wheelIncrements(const data::EncoderLog& log, const data::Platform& platform);

// Glitch rules of decodeEncoders (each glitch is reported with its sample index):
// - kTimeRepeat / kTimeBackwards: t_k <= t of the last accepted sample. The sample is
//   dropped; no motion is lost because the next accepted sample's increment is taken from the
//   last accepted counts (counters are cumulative).
// - kJump: |increment| / dt above max_wheel_rate_rad_s (no motor turns that fast). That
//   wheel's increment of that sample is excluded (the body motion comes from the others) and
//   decoding continues from the new counter value (a one-sample spike gives two jumps).
// - kStuck: a counter unchanged over samples [sample, last_sample] while the rigid motion
//   fitted to the other wheels (summed over the samples where all of them move) turns it by
//   more than stuck_min_counts counts. That wheel is
//   excluded over the run. Needs N >= 4 (a prediction from the other wheels).
struct DecodeOptions {
  bool report_only = false;  // report jumps and stuck runs but keep the increments as decoded
  double max_wheel_rate_rad_s = 100.0;
  double stuck_min_counts = 8.0;  // several counts above the +-3-count quantisation error
};

enum class GlitchKind { kTimeRepeat, kTimeBackwards, kJump, kStuck };
const char* toString(GlitchKind kind);

struct Glitch {
  GlitchKind kind;
  size_t sample;       // index into the EncoderLog (0-based)
  size_t last_sample;  // == sample except for kStuck
  int wheel;           // 0-based; -1 for time glitches
  std::string detail;  // human-readable numbers
};

struct DecodedEncoders {
  std::vector<double> t_s;            // accepted samples, strictly increasing
  std::vector<size_t> source_sample;  // index into the EncoderLog of each accepted sample
  Eigen::MatrixXd dtheta;             // N x K wheel angle increments [rad]; column 0 zero
  std::vector<uint32_t> excluded;     // per accepted sample: bit i set = wheel i excluded
  std::vector<Glitch> glitches;       // by sample index
  size_t size() const { return t_s.size(); }
};

// glitches.csv: header sample,last_sample,kind,wheel,detail (sample 0-based in the log,
// wheel 1-based, 0 for time glitches).
void writeGlitchesCsv(const std::vector<Glitch>& glitches, const std::filesystem::path& path);

// Decodes with the rules above, then applies the platform's travel model (travel_model.h) to
// the increments. At most 32 wheels.
DecodedEncoders decodeEncoders(const data::EncoderLog& log, const data::Platform& platform,
                               const DecodeOptions& options = {});
// The same into `out`, reusing its storage.
void decodeEncoders(const data::EncoderLog& log, const data::Platform& platform, const DecodeOptions& options,
                    DecodedEncoders& out);

}  // namespace omniloc::odometry
