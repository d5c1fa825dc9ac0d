// vision::VideoReader: several decoders on chunks of an intra-only video give exactly the
// frames of one decoder, in order, whatever the chunk boundaries; a truncated or longer file is
// seen as one decoder sees it; inter-frame codecs get one decoder.
#include <omniloc/data/error.h>
#include <omniloc/vision/detector.h>
#include <omniloc/vision/video_reader.h>

#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include <gtest/gtest.h>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "support/temp_dir.h"

namespace omniloc::vision {
namespace {

namespace fs = std::filesystem;

// n frames of 96x64 noise (every frame different), colour or gray.
fs::path writeVideo(const fs::path& path, const char* fourcc, size_t n, bool colour) {
  cv::VideoWriter w(path.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc(fourcc[0], fourcc[1], fourcc[2], fourcc[3]),
                    30.0, cv::Size(96, 64), colour);
  EXPECT_TRUE(w.isOpened()) << path << " " << fourcc;
  cv::RNG rng(7);
  for (size_t k = 0; k < n; ++k) {
    cv::Mat f(64, 96, colour ? CV_8UC3 : CV_8UC1);
    rng.fill(f, cv::RNG::UNIFORM, 0, 256);
    w.write(f);
  }
  return path;
}

std::vector<cv::Mat> readAll(const fs::path& video, size_t expected, const VideoReaderOptions& o,
                             std::string* describe = nullptr) {
  VideoReader r(video, expected, o);
  if (describe) *describe = r.describe();
  std::vector<cv::Mat> frames;
  for (cv::Mat f; r.read(f);) frames.push_back(f);
  return frames;
}

VideoReaderOptions decoders(int k, size_t chunk) {
  VideoReaderOptions o;
  o.decoders = k;
  o.chunk_frames = chunk;
  return o;
}

void expectSameFrames(const std::vector<cv::Mat>& a, const std::vector<cv::Mat>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (size_t k = 0; k < a.size(); ++k) {
    ASSERT_EQ(a[k].size(), b[k].size()) << "frame " << k;
    ASSERT_EQ(a[k].type(), b[k].type()) << "frame " << k;
    EXPECT_EQ(cv::norm(a[k], b[k], cv::NORM_INF), 0.0) << "frame " << k;
  }
}

TEST(VideoReader, ChunkedDecodersGiveTheFramesOfOneDecoder) {
  test::TempDir dir;
  for (const auto& [name, fourcc, colour] : {std::tuple{"ffv1.mkv", "FFV1", false}, std::tuple{"mjpg.avi", "MJPG", true}}) {
    SCOPED_TRACE(fourcc);
    const fs::path v = writeVideo(dir.path() / name, fourcc, 100, colour);
    std::string one_text;
    const std::vector<cv::Mat> one = readAll(v, 100, decoders(1, 0), &one_text);
    ASSERT_EQ(one.size(), 100u);
    EXPECT_NE(one_text.find("1 decoder"), std::string::npos) << one_text;
    for (const auto& [k, chunk] : {std::pair{2, size_t{7}}, std::pair{3, size_t{10}}, std::pair{2, size_t{99}}}) {
      SCOPED_TRACE(std::to_string(k) + " decoders, chunk " + std::to_string(chunk));
      std::string text;
      expectSameFrames(readAll(v, 100, decoders(k, chunk), &text), one);
      EXPECT_NE(text.find(std::to_string(k) + " decoders, chunks of " + std::to_string(chunk) + " frames"),
                std::string::npos)
          << text;
    }
    // tracking_image: the brightest channel of what one decoder gives (MJPG: with --mjpg-colour).
    VideoReaderOptions t = decoders(2, 9);
    t.tracking_image = true;
    t.mjpg_luma = false;
    const std::vector<cv::Mat> gray = readAll(v, 100, t);
    ASSERT_EQ(gray.size(), one.size());
    for (size_t k = 0; k < gray.size(); ++k) {
      ASSERT_EQ(gray[k].channels(), 1);
      EXPECT_EQ(cv::norm(gray[k], one[k].channels() == 3 ? brightestChannel(one[k]) : one[k], cv::NORM_INF), 0.0);
    }
  }
}

// The JPEG luma of every packet, decoded on this thread.
std::vector<cv::Mat> lumaOfPackets(const fs::path& video) {
  cv::VideoCapture cap(video.string(), cv::CAP_FFMPEG);
  EXPECT_TRUE(cap.set(cv::CAP_PROP_FORMAT, -1));
  std::vector<cv::Mat> frames;
  for (cv::Mat packet; cap.read(packet);) frames.push_back(cv::imdecode(packet, cv::IMREAD_GRAYSCALE));
  return frames;
}

TEST(VideoReader, MjpgLumaFrameParallelGivesTheLumaOfEveryPacketInOrder) {
  test::TempDir dir;
  const fs::path v = writeVideo(dir.path() / "mjpg.avi", "MJPG", 100, true);
  const std::vector<cv::Mat> luma = lumaOfPackets(v);
  ASSERT_EQ(luma.size(), 100u);
  for (int k : {1, 2, 3}) {
    SCOPED_TRACE(std::to_string(k) + " decoders");
    VideoReaderOptions o = decoders(k, 0);
    o.tracking_image = true;
    std::string text;
    expectSameFrames(readAll(v, 100, o, &text), luma);
    EXPECT_NE(text.find(std::to_string(k) + " JPEG luma decoder"), std::string::npos) << text;
  }
  // Cut at 70 % of its bytes: what one luma decoder gives, whatever the number of decoders.
  const fs::path cut = dir.path() / "cut.avi";
  fs::copy_file(v, cut);
  fs::resize_file(cut, fs::file_size(v) * 7 / 10);
  VideoReaderOptions one = decoders(1, 0), two = decoders(2, 0);
  one.tracking_image = two.tracking_image = true;
  const std::vector<cv::Mat> first = readAll(cut, 100, one);
  EXPECT_GT(first.size(), 55u);
  EXPECT_LT(first.size(), 80u);
  expectSameFrames(readAll(cut, 100, two), first);
}

TEST(VideoReader, MjpgLumaOfAGrayVideoIsItsBrightestChannelWithinJpegRounding) {
  // A gray scene (as the simulator renders it) coded as MJPG: luma and the brightest channel of
  // FFmpeg's colour frames agree to the rounding of the chroma (at most 1 DN).
  test::TempDir dir;
  const fs::path v = dir.path() / "gray.avi";
  {
    cv::VideoWriter w(v.string(), cv::CAP_FFMPEG, cv::VideoWriter::fourcc('M', 'J', 'P', 'G'), 30.0, cv::Size(96, 64),
                      true);
    for (int k = 0; k < 20; ++k) {
      cv::Mat g(64, 96, CV_8UC1, cv::Scalar(20));
      cv::circle(g, cv::Point(20 + 2 * k, 30), 6, cv::Scalar(250), cv::FILLED, cv::LINE_AA);
      cv::Mat bgr;
      cv::cvtColor(g, bgr, cv::COLOR_GRAY2BGR);
      w.write(bgr);
    }
  }
  VideoReaderOptions luma = decoders(2, 0), colour = decoders(2, 0);
  luma.tracking_image = colour.tracking_image = true;
  colour.mjpg_luma = false;
  const std::vector<cv::Mat> a = readAll(v, 20, luma), b = readAll(v, 20, colour);
  ASSERT_EQ(a.size(), 20u);
  ASSERT_EQ(b.size(), 20u);
  double worst = 0, mean = 0;
  for (size_t k = 0; k < a.size(); ++k) {
    worst = std::max(worst, cv::norm(a[k], b[k], cv::NORM_INF));
    mean += cv::norm(a[k], b[k], cv::NORM_L1) / static_cast<double>(a[k].total() * a.size());
  }
  EXPECT_LE(worst, 1.0);  // measured 1 DN
  EXPECT_LE(mean, 0.01);  // measured 0.0019 DN
}

TEST(VideoReader, TruncatedAndLongerFilesAsOneDecoderSeesThem) {
  test::TempDir dir;
  const fs::path v = writeVideo(dir.path() / "video.mkv", "FFV1", 100, false);
  // frames.csv says 50: the last chunk reads on to the end of the file.
  expectSameFrames(readAll(v, 50, decoders(2, 8)), readAll(v, 100, decoders(1, 0)));
  // Cut at 60 % of its bytes: the frames before the cut, as one decoder reads them.
  const fs::path cut = dir.path() / "cut.mkv";
  fs::copy_file(v, cut);
  fs::resize_file(cut, fs::file_size(v) * 6 / 10);
  const std::vector<cv::Mat> one = readAll(cut, 100, decoders(1, 0));
  EXPECT_GT(one.size(), 40u);
  EXPECT_LT(one.size(), 70u);
  for (size_t chunk : {size_t{8}, size_t{30}}) expectSameFrames(readAll(cut, 100, decoders(2, chunk)), one);
  EXPECT_THROW(VideoReader(dir.path() / "missing.mkv", 10), data::InputError);
}

TEST(VideoReader, InterFrameCodecGetsOneDecoder) {
  test::TempDir dir;
  const fs::path v = writeVideo(dir.path() / "mpeg4.avi", "mp4v", 40, true);
  std::string text;
  const std::vector<cv::Mat> frames = readAll(v, 40, decoders(2, 8), &text);
  EXPECT_EQ(frames.size(), 40u);
  EXPECT_NE(text.find("1 decoder (mp4v; not intra-only)"), std::string::npos) << text;
}

}  // namespace
}  // namespace omniloc::vision
