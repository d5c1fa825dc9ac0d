#pragma once
// The frames of a video file in file order, decoded by several threads when the codec is
// intra-only (every frame decodes on its own: FFV1 as `omniloc sim` writes it, MJPG as USB
// cameras deliver it, PNG, HuffYUV, raw). The file is cut into chunks of consecutive frames;
// decoder d seeks (OpenCV, cv::CAP_PROP_POS_FRAMES) to the start of chunks d, d + K, d + 2K, ...
// and decodes each into its own bounded queue, and read() hands the chunks out in order. The
// frames are the ones one decoder reading the file from the start gives (checked after every
// seek: the position must be the chunk's first frame), so whatever consumes them gives the same
// results (tests/vision/test_video_reader.cpp). Other codecs (H.264, ...: inter-frame
// prediction) get one decoder without seeking; describe() says which and why.
// MJPG with VideoReaderOptions::mjpg_luma: see there.
// Cost of a seek: OpenCV's FFmpeg backend decodes up to about 16 frames to land exactly, so
// chunks are long (VideoReaderOptions::chunk_bytes of decoded frames per decoder).

#include <cstddef>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core/mat.hpp>

namespace omniloc::vision {

struct VideoReaderOptions {
  int decoders = 0;                    // 0: one per hardware thread, at most 4; 1: one decoder, no seeking
  size_t chunk_bytes = size_t{64} << 20;  // decoded frames buffered per decoder; sets the chunk length
  size_t chunk_frames = 0;             // chunk length in frames (overrides chunk_bytes; tests)
  bool tracking_image = false;         // hand out the image the tracker sees (below) instead of BGR
  // With tracking_image, MJPG (JPEG frames: full-resolution luma, chroma at half resolution) is
  // tracked on its luma Y, decoded alone by libjpeg (cv::imdecode IMREAD_GRAYSCALE on the
  // stream's packets, frame k by decoder k mod K, no seeking): 2.3 times faster than colour
  // decoding by FFmpeg. false: FFmpeg's colour frames and their brightest channel, as for every
  // other codec (for coloured LEDs: a red one has Y = 0.30 R).
  bool mjpg_luma = true;
};

class VideoReader {
 public:
  // expected_frames: the frames the file should hold (frames.csv); it sets the chunk ranges, and
  // the last chunk reads to the end of the file, so a longer file is seen as longer. Throws
  // data::InputError naming the file when it cannot be opened.
  VideoReader(const std::filesystem::path& video, size_t expected_frames, const VideoReaderOptions& options = {});
  ~VideoReader();  // stops and joins the decoders
  VideoReader(const VideoReader&) = delete;
  VideoReader& operator=(const VideoReader&) = delete;

  // The next frame in file order; false at the end of the file (or where it is truncated).
  // Rethrows a decoder's error (std::runtime_error naming the file: a seek that did not land).
  bool read(cv::Mat& frame);
  int decoders() const;
  size_t chunkFrames() const;      // 0 with one decoder
  std::string describe() const;    // e.g. "2 decoders, chunks of 218 frames (FFV1, intra-only)"
  std::string fourcc() const;
  double decodeSeconds() const;    // time spent decoding and seeking, summed over the decoders

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace omniloc::vision
