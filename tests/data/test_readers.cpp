#include <omniloc/data/calibration.h>
#include <omniloc/data/camera.h>
#include <omniloc/data/dataset.h>
#include <omniloc/data/encoders.h>
#include <omniloc/data/error.h>
#include <omniloc/data/frames.h>
#include <omniloc/data/optiodom.h>
#include <omniloc/data/trajectory.h>

#include <cmath>

#include <fstream>
#include <iterator>
#include <string>

#include <gtest/gtest.h>

#include "support/temp_dir.h"

namespace omniloc::data {
namespace {

TEST(Encoders, ReadsAndRoundTrips) {
  test::TempDir dir;
  auto path = dir.write("encoders.csv", "t,enc1,enc2,enc3,enc4\r\n0.0,1,2,3,-4\r\n0.001,65535,2,3,-9\r\n");
  const EncoderLog log = readEncoders(path);
  ASSERT_EQ(log.size(), 2u);
  EXPECT_EQ(log.wheel_count, 4);
  EXPECT_EQ(log.at(1, 0), 65535);
  EXPECT_EQ(log.at(1, 3), -9);
  writeEncoders(log, dir.path() / "copy.csv");
  const EncoderLog again = readEncoders(dir.path() / "copy.csv");
  EXPECT_EQ(again.ticks, log.ticks);
  EXPECT_EQ(again.t_encoder_s, log.t_encoder_s);
}

TEST(Encoders, RejectsMalformedLines) {
  test::TempDir dir;
  auto check = [&](const std::string& content, const std::string& message) {
    auto path = dir.write("encoders.csv", content);
    test::expectError<InputError>([&] { readEncoders(path); }, path.string() + ":" + message);
  };
  const std::string h = "t,enc1,enc2,enc3,enc4\n";
  check(h + "0,1,2,3,4\n0.1,1,2,3,12a4\n", "3: enc4: not an integer: \"12a4\"");
  check(h + "0,1,2,3\n", "2: expected 5 columns, got 4");
  check(h + "0,1,2,3,4\n0.2,1,2,3,4\n0.1,1,2,3,4\n", "4: t: time does not increase (0.1 after 0.2)");
  check(h + "0,1,2,3,4\n0,1,2,3,4\n", "3: t: time does not increase (0 after 0)");
  check(h + "nan,1,2,3,4\n", "2: t: not finite: \"nan\"");
  check(h + "0,1,,3,4\n", "2: enc2: empty value");
  check("time,enc1,enc2,enc3\n", "1: header: expected t,enc1,...,encN with N >= 3, got \"time,enc1,enc2,enc3\"");
  check("t,enc1,enc3,enc2\n", "1: header: column 3 must be enc2, got \"enc3\"");
  check(h, "1: no samples after the header");
  check("", " header: empty file (expected header t,enc1,...,encN)");
}

TEST(Frames, ReadsAndRejects) {
  test::TempDir dir;
  auto path = dir.write("frames.csv", "frame,t\n0,10.0\n1,10.033\n3,10.1\n");
  const FrameLog f = readFrames(path);
  ASSERT_EQ(f.size(), 3u);
  EXPECT_EQ(f.frame[2], 3);
  EXPECT_DOUBLE_EQ(f.t_camera_s[1], 10.033);
  auto check = [&](const std::string& content, const std::string& message) {
    auto p = dir.write("frames.csv", content);
    test::expectError<InputError>([&] { readFrames(p); }, p.string() + ":" + message);
  };
  check("frame,time\n", "1: header: expected \"frame,t\", got \"frame,time\"");
  check("frame,t\n0,1\n0,2\n", "3: frame: frame index does not increase (0 after 0)");
  check("frame,t\n0,1\n1,inf\n", "3: t: not finite: \"inf\"");
  check("frame,t\n-1,1\n", "2: frame: negative frame index");
}

TEST(Tum, RoundTripAndErrors) {
  test::TempDir dir;
  Trajectory t;
  t.push_back(1.0, {0.5, -0.25, 3.0});
  t.push_back(1.01, {0.6, -0.2, -3.1});
  writeTum(t, dir.path() / "a.tum");
  const Trajectory r = readTum(dir.path() / "a.tum");
  ASSERT_EQ(r.size(), 2u);
  EXPECT_NEAR(r.T_world_body[0].phi, 3.0, 1e-11);
  EXPECT_NEAR(r.T_world_body[1].phi, -3.1, 1e-11);
  EXPECT_NEAR(r.T_world_body[1].x, 0.6, 1e-9);

  auto check = [&](const std::string& content, const std::string& message) {
    auto p = dir.write("b.tum", content);
    test::expectError<InputError>([&] { readTum(p); }, p.string() + ":" + message);
  };
  check("# c\n1 0 0 0 0 0 0 1\n2 0 0 0 0 0 0\n", "3: expected 8 fields (t x y z qx qy qz qw), got 7");
  check("1 0 0 0 0 0 0 1\n2 0 x 0 0 0 0 1\n", "2: y: not a number: \"x\"");
  check("1 0 0 0 0 0 0.5 0.5\n", "1: qw: quaternion is not of unit norm (|q| = 0.707107)");
  check("1 0 0 0 0 0 0 1\n1 0 0 0 0 0 0 1\n", "2: t: time does not increase (1 after 1)");
}

TEST(Tum, InterpolatesAcrossHeadingWrap) {
  Trajectory t;
  t.push_back(0.0, {0, 0, 3.1});
  t.push_back(1.0, {1, 2, -3.1});
  mrpt::math::TPose2D p;
  ASSERT_TRUE(interpolate(t, 0.5, p));
  EXPECT_NEAR(p.x, 0.5, 1e-15);
  EXPECT_NEAR(p.y, 1.0, 1e-15);
  EXPECT_NEAR(std::abs(p.phi), M_PI, 1e-12);  // through pi, not through 0
  EXPECT_FALSE(interpolate(t, 1.5, p));
}

TEST(Camera, RoundTripAndErrors) {
  test::TempDir dir;
  CameraModel c;
  c.image_width = 640;
  c.image_height = 480;
  c.camera_matrix << 500, 0, 320, 0, 505, 240, 0, 0, 1;
  c.distortion << -0.1, 0.01, 0.001, -0.002, 0.0;
  c.T_camera_world = Eigen::Translation3d(0.1, -0.2, 3.0) * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX());
  writeCamera(c, dir.path() / "camera.yaml");
  const CameraModel r = readCamera(dir.path() / "camera.yaml");
  EXPECT_EQ(r.image_width, 640);
  EXPECT_LT((r.camera_matrix - c.camera_matrix).norm(), 1e-12);
  EXPECT_LT((r.T_camera_world.matrix() - c.T_camera_world.matrix()).norm(), 1e-12);

  auto p = dir.write("bad.yaml",
                     "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n"
                     "  rows: 2\n  cols: 3\n  dt: d\n  data: [1,0,0,0,1,0]\n");
  test::expectError<InputError>([&] { readCamera(p); }, p.string() + ": camera_matrix: must be 3x3, got 2x3");

  // Rolling shutter: absent = global (and not written), else read back; row times about the
  // middle row (readout / height per row).
  EXPECT_EQ(r.rolling_shutter_readout_s, 0.0);
  EXPECT_EQ(r.rowTimeOffset(0), 0.0);
  c.rolling_shutter_readout_s = 0.024;
  writeCamera(c, dir.path() / "rolling.yaml");
  const CameraModel rs = readCamera(dir.path() / "rolling.yaml");
  EXPECT_DOUBLE_EQ(rs.rolling_shutter_readout_s, 0.024);
  EXPECT_DOUBLE_EQ(rs.rowTimeOffset(239.5), 0.0);
  EXPECT_DOUBLE_EQ(rs.rowTimeOffset(479) - rs.rowTimeOffset(0), 0.024 * 479 / 480);
  std::ifstream in(dir.path() / "rolling.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  ASSERT_NE(text.find("rolling_shutter_readout_s"), std::string::npos);
  const auto bad = dir.write("bad_rs.yaml", text.substr(0, text.find("rolling_shutter_readout_s")) +
                                                "rolling_shutter_readout_s: -0.01\n");
  test::expectError<InputError>([&] { readCamera(bad); },
                                bad.string() + ": rolling_shutter_readout_s: must be in [0, 1) s: -0.01");
}

TEST(Calibration, AppliesRadiiAndScalesLayout) {
  test::TempDir dir;
  auto path = dir.write("calib.yaml", "%YAML:1.0\n---\nwheel_radii: [0.1, 0.11, 0.12, 0.13]\nhalf_base: 0.5\n");
  const Calibration c = readCalibration(path);
  Platform p;
  p.wheel_radius_m = 0.1;
  p.half_base_m = 0.25;
  const Platform q = applyCalibration(p, c);
  ASSERT_EQ(q.wheels.size(), 4u);
  EXPECT_DOUBLE_EQ(q.wheels[1].radius_m, 0.11);
  EXPECT_DOUBLE_EQ(q.wheels[1].p_body_m.y(), -0.5);
  const Platform paper_equivalent = [&] {
    Platform e = p;
    e.wheels = paperLayout(0.1, 0.5);
    return e;
  }();
  EXPECT_NEAR(wheelJacobian(q.wheels)(0, 2), wheelJacobian(paper_equivalent.wheels)(0, 2), 1e-12);

  auto bad = dir.write("bad.yaml", "%YAML:1.0\n---\nwheel_radii: [0.1, 0.11, 0.12]\nhalf_base: 0.5\n");
  test::expectError<InputError>([&] { applyCalibration(p, readCalibration(bad), bad.string()); },
                                bad.string() + ": wheel_radii: has 3 radii but the platform has 4 wheels");
}

// The message starts with `prefix` (the rest explains the grammar).
template <typename F>
void expectErrorStartingWith(F&& f, const std::string& prefix) {
  try {
    f();
    ADD_FAILURE() << "no exception; expected: " << prefix;
  } catch (const InputError& e) {
    EXPECT_EQ(std::string(e.what()).substr(0, prefix.size()), prefix) << e.what();
  }
}

// OpenCV 4.6's YAML parser hangs on some malformed files (found by fuzzing); omniloc accepts only
// its own grammar (data/src/yaml_screen.h) and refuses the rest, with the line, before OpenCV sees it.
TEST(Calibration, RefusesYamlOutsideOmnilocsGrammar) {
  test::TempDir dir;
  const auto expectRefused = [&](const std::string& content, const std::string& message) {
    const auto p = dir.write("bad.yaml", content);
    expectErrorStartingWith([&] { readCalibration(p); }, p.string() + ":" + message);
  };
  // Hang families found by fuzzing, old and new.
  expectRefused("%YAML:1.0\nwheels:\n    - a\n  x: -0.1\n", "4: indentation does not match any enclosing level");
  expectRefused("%YAML:1.0\n ---%YAML:1.0\nhalf_base: 0.3\n", "2: document marker: only one ---");
  expectRefused("%YAML:1.0\n---\n[ 0.1, 0.1, 0.1 ]\nhalf_base: 0.3\n", "3: expected a key");
  expectRefused("%YAML:1.0\n %YAML:1.0\nhalf_base: 0.3\n", "2: a % directive may only stand at the start of the first line");
  expectRefused("%YAML:1.0\nhalf_base: 0.3\n \rx: 1\n", "3: control character in the line");
  expectRefused("%YAML:1.0\nhalf_base: `0.3\n", "2: expected a value, got '`'");
  expectRefused("%YAML:1.0\n---\n\x9d\xa7[ 0.1\nhalf_base: 0.3\n", "3: expected a key");              // unbalanced [ after junk
  expectRefused("%YAML:1.0\n---\nhalf_base: 0.3\nwheel_radii: [ 0.1, 0.1,\nx: 1\n", "5: the [ ] or { } opened on line 4");
  expectRefused("%YAML:1.0\n---\nhalf_base: 0.3\n...\nwheel_radii: [ 0.1 ]\n", "4: document marker");  // ... then content
  expectRefused("%YAML:1.0\n---\nwheel_radii: [ 0.1 ]\n---\nhalf_base: 0.3\n", "4: document marker");
  // Everything outside the grammar, not only what is known to hang.
  expectRefused("%YAML:1.1\n---\nhalf_base: 0.3\n", "1: the only directive allowed is %YAML:1.0");
  expectRefused("%YAML:1.0\n---\nhalf_base: &a 0.3\n", "3: expected a value, got '&'");
  expectRefused("%YAML:1.0\n---\nhalf_base: !!float 0.3\n", "3: expected a value, got '!'");
  expectRefused("%YAML:1.0\n---\nhalf_base:\t0.3\n", "3: tab character (indent with spaces)");
  expectRefused("%YAML:1.0\n---\nhalf_base: 0.3 0.4\n", "3: unexpected '0' after the value");
  expectRefused("%YAML:1.0\n---\nhalf_base: 0.3#c\n", "3: unexpected '#' after the value");
  expectRefused("%YAML:1.0\n---\nwheel_radii: [ 0.1, [ 0.2 ] ]\n", "3: expected a value, got '['");
  expectRefused("%YAML:1.0\n---\nwheel_radii: { a: { b: 1 } }\n", "3: expected a value, got '{'");
  expectRefused("%YAML:1.0\n---\nwheel_radii: [ 0.1, 0.2\n", "3: [ or { never closed");
  expectRefused("%YAML:1.0\n---\nwheel_radii:\nhalf_base: 0.3\n", "3: wheel_radii: no value");
  expectRefused("%YAML:1.0\n---\n  half_base: 0.3\n", "3: top level must be a map");
  expectRefused("%YAML:1.0\n---\nhalf_base: 0.3\n- 1\n", "4: a sequence item among map keys");
  expectRefused("%YAML:1.0\n---\na:\n b:\n  c:\n   d:\n    e: 1\n", "7: more than 4 levels of nesting");
  expectRefused("%YAML:1.0\n---\nhalf_base: ...\n", "3: not a plain value: \"...\"");
  expectRefused("%YAML:1.0\n---\nhalf_base: \"a\\\"\n", "3: only printable ASCII without \\ inside a quoted string");
  expectRefused("", " no key: value entries");
  // Comments, CRLF, continuation lines at any deeper indentation, flow maps in a sequence: accepted.
  const auto ok = dir.write("ok.yaml",
                            "%YAML:1.0\r\n---\r\n# calibration\r\nwheel_radii: [ 0.1, 0.11,  # radii [m]\r\n"
                            "         0.12, 0.13 ]\r\n  # indented comment\r\nhalf_base: 0.5   # [m]\r\n"
                            "extra:\r\n  - { a: 1, b: \"x y\" }\r\n  - { a: 2,\r\n      b: -.inf }\r\n  - -1e-3\r\n");
  EXPECT_EQ(readCalibration(ok).wheel_radii_m.size(), 4u);
}

// A fuzzed !!opencv-matrix asked OpenCV for a 64 GB cv::Mat: sizes are screened before it allocates.
TEST(Camera, RefusesImplausibleMatrixSizesBeforeAllocating) {
  test::TempDir dir;
  const std::string head = "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\ncamera_matrix: !!opencv-matrix\n";
  const auto expectRefused = [&](const std::string& matrix, const std::string& message) {
    const auto p = dir.write("camera.yaml", head + matrix);
    expectErrorStartingWith([&] { readCamera(p); }, p.string() + message);
  };
  expectRefused("  rows: 3000000\n  cols: 3\n  dt: d\n  data: [ 1 ]\n",
                ":6: camera_matrix.rows: must be an integer in [1, 10000], got \"3000000\"");
  expectRefused("  rows: 3\n  cols: -3\n  dt: d\n  data: [ 1 ]\n", ":7: camera_matrix.cols: must be an integer in [1, 10000]");
  expectRefused("  rows: 10000\n  cols: 10000\n  dt: d\n  data: [ 1 ]\n",
                ":5: camera_matrix: !!opencv-matrix of 10000 x 10000: more than 1000000 elements");
  expectRefused("  rows: 3\n  cols: 3\n  dt: q\n  data: [ 1 ]\n", ":8: camera_matrix.dt: not an OpenCV element type");
  expectRefused("  rows: 3\n  cols: 3\n  data: [ 1 ]\n", ":5: camera_matrix: !!opencv-matrix needs rows, cols, dt and data");
  expectRefused("  rows: 3\n  cols: 3\n  dt: d\n  data: [ 1 ]\n  step: 1\n",
                ":10: camera_matrix.step: !!opencv-matrix has only rows, cols, dt and data");
  // Within the grammar but not the expected size: refused from rows and cols, before the data is read.
  expectRefused("  rows: 1000\n  cols: 1000\n  dt: d\n  data: [ 1 ]\n", ": camera_matrix: must be 3x3, got 1000x1000");
  expectRefused("  rows: 3\n  cols: 3\n  dt: d\n  data: [ 1 ]\n", ": camera_matrix: not an OpenCV matrix");
}

TEST(Calibration, WrittenFilesPassTheGrammar) {
  test::TempDir dir;
  Calibration c;
  c.wheel_radii_m = {0.1, 0.11, 0.12, 0.13, 0.14, 0.15, 0.16, 0.17};  // long enough for OpenCV to wrap the line
  c.wheel_radii_sigma_m = {1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5, 1e-5};
  c.half_base_m = 0.3;
  c.half_base_sigma_m = 1e-4;
  c.camera_time_offset_s = 0.04;
  writeCalibration(c, dir.path() / "calib.yaml");
  const Calibration r = readCalibration(dir.path() / "calib.yaml");
  EXPECT_EQ(r.wheel_radii_m, c.wheel_radii_m);
  EXPECT_EQ(r.half_base_m, 0.3);
}

// The wheel-travel terms round-trip through calib.yaml and are applied to the platform.
TEST(Calibration, TravelTermsRoundTripAndApply) {
  test::TempDir dir;
  Calibration c;
  c.wheel_radii_m = {0.05, 0.051, 0.049};
  c.half_base_m = 0.2;
  c.wheel_radii_reverse_m = {0.052, 0.05, 0.048};
  c.wheel_radii_reverse_sigma_m = {1e-5, 2e-5, 3e-5};
  c.reference_offset_m = Eigen::Vector2d(0.01, -0.02);
  c.reference_offset_sigma_m = Eigen::Vector2d(1e-4, 2e-4);
  MotionTerms m;
  m.translation_while_rotating = -0.05;
  m.rotation_while_translating = 0.02;
  m.omega0_rad_s = 0.02;
  c.motion = m;
  c.motion_sigma = Eigen::Vector3d(1e-3, 2e-3, 0);
  writeCalibration(c, dir.path() / "calib.yaml");
  const Calibration r = readCalibration(dir.path() / "calib.yaml");
  EXPECT_EQ(r.wheel_radii_reverse_m, c.wheel_radii_reverse_m);
  EXPECT_EQ(r.wheel_radii_reverse_sigma_m, c.wheel_radii_reverse_sigma_m);
  ASSERT_TRUE(r.reference_offset_m && r.motion && r.motion_sigma);
  EXPECT_EQ(*r.reference_offset_m, *c.reference_offset_m);
  EXPECT_EQ(r.motion->translation_while_rotating, -0.05);
  EXPECT_EQ(r.motion->rotation_while_translating, 0.02);
  EXPECT_EQ(r.motion->omega0_rad_s, 0.02);
  const Platform p = optiOdomPlatform({"omni3", {0.195}, {0.102, 0.102, 0.102}, 12, 1024});
  const Platform q = applyCalibration(p, r);
  EXPECT_TRUE(q.hasTravelModel());
  EXPECT_DOUBLE_EQ(q.wheels[0].radius_reverse_m, 0.052);
  // Positions scaled by half_base / L, then moved by -offset (body frame = the reference's).
  EXPECT_NEAR(q.wheels[2].p_body_m.x(), -0.2 - 0.01, 1e-12);
  EXPECT_NEAR(q.wheels[2].p_body_m.y(), 0.02, 1e-12);
  EXPECT_EQ(q.motion.wheel_centre_body_m, -*r.reference_offset_m);

  auto bad = dir.write("bad.yaml", "%YAML:1.0\n---\nwheel_radii: [0.1, 0.11, 0.12]\nhalf_base: 0.5\n"
                                   "wheel_radii_reverse: [0.1, 0.11]\n");
  test::expectError<InputError>([&] { readCalibration(bad); },
                                bad.string() + ": wheel_radii_reverse: must have one entry per wheel radius");
  auto bad2 = dir.write("bad2.yaml", "%YAML:1.0\n---\nwheel_radii: [0.1, 0.11, 0.12]\nhalf_base: 0.5\n"
                                     "motion_terms: [0, 0, 0]\nmotion_omega0: 0.01\nmotion_speed0: 0.01\n");
  test::expectError<InputError>([&] { readCalibration(bad2); }, bad2.string() + ": motion_time_constant: missing");
}

// omni3 metadata and ticks: ngear * encRes ticks per wheel revolution, integer ticks.
TEST(OptiOdom, ReadsOmni3MetadataAndTicks) {
  test::TempDir dir;
  auto meta = dir.write("m.csv", "type,omni3,,\nngear,12,,\nencRes,1024,,\nLi,0.195,,\nDi,0.102,0.102,0.102\nN,1,,\n");
  const OptiOdomMetadata m = readOptiOdomMetadata(meta);
  EXPECT_EQ(m.wheelCount(), 3);
  EXPECT_EQ(m.countsPerUnit(), 1.0);
  const Platform p = optiOdomPlatform(m);
  EXPECT_NEAR(p.radPerCount(), 2 * M_PI / (12 * 1024), 1e-15);
  // The authors' rows: d1 = -(sqrt(3)/2) dx - dy/2 - L dtheta, d2 = (sqrt(3)/2) dx - dy/2 - L dtheta, d3 = dy - L dtheta.
  const Eigen::MatrixX3d J = wheelJacobian(p.layout()) * 0.051;
  const double s3 = std::sqrt(3.0) / 2;
  Eigen::Matrix3d expected;
  expected << -s3, -0.5, -0.195, s3, -0.5, -0.195, 0, 1, -0.195;
  EXPECT_LT((J - expected).norm(), 1e-12);
  auto run = dir.write("r.csv", "0,0,0,0,-0,-0,-0\n0.04,0,0,0,-4,10,1\n");
  const OptiOdomRun r = readOptiOdomRun(run, 3, m.countsPerUnit());
  EXPECT_EQ(r.encoders.at(1, 1), 10);
  auto frac = dir.write("f.csv", "0,0,0,0,-0,-0,-0\n0.04,0,0,0,-4,10.5,1\n");
  test::expectError<InputError>([&] { readOptiOdomRun(frac, 3, 1.0); }, frac.string() + ":2: w2: 10.5 ticks is not a whole number");
  auto wrong = dir.write("w.csv", "type,omni3,,\nngear,12,,\nencRes,1024,,\nLi,0.195,,\nDi,0.102,0.102,0.102,0.102\n");
  test::expectError<InputError>([&] { readOptiOdomMetadata(wrong); }, wrong.string() + ":5: Di: needs 3 values for type omni3, got 4");
}

TEST(Dataset, ChecksWheelCount) {
  test::TempDir dir;
  dir.write("platform.yaml",
            "%YAML:1.0\n---\nwheel_radius: 0.1\nhalf_base: 0.25\ngear_ratio: 1\n"
            "encoder_counts_per_rev: 1000\nencoder_bits: 0\n");
  dir.write("encoders.csv", "t,enc1,enc2,enc3\n0,0,0,0\n");
  test::expectError<InputError>([&] { loadDataset(dir.path()); },
                                (dir.path() / "encoders.csv").string() +
                                    ":1: header: 3 encoder columns but platform.yaml describes 4 wheels");
}

TEST(OptiOdom, RejectsFractionalCounts) {
  test::TempDir dir;
  // 1/11520 rev = 8.68e-5; 0.0001 rev is 1.152 counts.
  auto path = dir.write("run.csv", "0,0,0,0,-0,-0,-0,-0\n0.01,0,0,0,8.68055555555556e-05,0.0001,0,0\n");
  test::expectError<InputError>([&] { readOptiOdomRun(path, 4); },
                                path.string() + ":2: w2: 0.0001 rev is not a whole number of 1/11520 rev (off by 0.152 counts)");
  auto good = dir.write("good.csv", "0,0,0,0,-0,-0,-0,-0\n0.01,0,0,0,8.68055555555556e-05,-0.000173611111111111,0,0\n");
  const OptiOdomRun run = readOptiOdomRun(good, 4);
  EXPECT_EQ(run.encoders.at(1, 0), 1);
  EXPECT_EQ(run.encoders.at(1, 1), -2);
}

}  // namespace
}  // namespace omniloc::data
