#include <omniloc/vision/video_reader.h>

#include <omniloc/data/error.h>
#include <omniloc/vision/detector.h>

#include <algorithm>
#include <atomic>
#include <cctype>
#include <chrono>
#include <condition_variable>
#include <deque>
#include <exception>
#include <limits>
#include <mutex>
#include <thread>
#include <vector>

#include <fmt/format.h>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

namespace omniloc::vision {
namespace {

// Motion JPEG (FourCC as OpenCV reports it).
bool isMjpeg(const std::string& fourcc) {
  for (const char* c : {"MJPG", "mjpg", "MJPA", "AVRn"})
    if (fourcc == c) return true;
  return false;
}

// Codecs whose every frame is a key frame.
bool intraOnly(const std::string& fourcc) {
  if (isMjpeg(fourcc)) return true;
  for (const char* c : {"FFV1", "png ", "MPNG", "HFYU", "FFVH", "Y800", "GREY", "I420", "IYUV", "YUY2", "raw ", "\0\0\0\0"})
    if (fourcc == std::string(c, 4)) return true;
  return false;
}

struct Item {
  enum Kind { kFrame, kEnd, kError } kind;
  cv::Mat frame;
};

// Bounded single-producer single-consumer queue; close() makes push() a no-op (consumer gone).
class Queue {
 public:
  explicit Queue(size_t capacity) : capacity_(capacity) {}
  void push(Item item) {
    std::unique_lock lock(mutex_);
    not_full_.wait(lock, [&] { return q_.size() < capacity_ || closed_; });
    if (closed_) return;
    q_.push_back(std::move(item));
    not_empty_.notify_one();
  }
  Item pop() {
    std::unique_lock lock(mutex_);
    not_empty_.wait(lock, [&] { return !q_.empty(); });
    Item item = std::move(q_.front());
    q_.pop_front();
    not_full_.notify_one();
    return item;
  }
  void close() {
    std::lock_guard lock(mutex_);
    closed_ = true;
    q_.clear();
    not_full_.notify_all();
  }

 private:
  size_t capacity_;
  std::deque<Item> q_;
  bool closed_ = false;
  std::mutex mutex_;
  std::condition_variable not_full_, not_empty_;
};

std::unique_ptr<cv::VideoCapture> openCapture(const std::filesystem::path& video) {
  auto c = std::make_unique<cv::VideoCapture>(video.string(), cv::CAP_FFMPEG);
  if (!c->isOpened()) c->open(video.string());
  return c;
}

}  // namespace

struct VideoReader::Impl {
  std::filesystem::path video;
  std::string fourcc, why_one;
  bool tracking_image = false, packets = false;
  int K = 1;
  size_t C = 0, chunks = 1;  // chunk length (0: the whole file), number of chunks
  std::vector<std::unique_ptr<Queue>> queues;
  std::vector<std::exception_ptr> errors;
  std::unique_ptr<std::atomic<double>[]> busy_s;
  std::atomic<size_t> reopened{0};
  std::atomic<bool> stop{false};
  std::vector<std::thread> threads;
  size_t chunk = 0, in_chunk = 0;
  bool ended = false;

  void decode(int d, std::unique_ptr<cv::VideoCapture> cap) {
    using clock = std::chrono::steady_clock;
    try {
      size_t position = 0;  // next frame the capture gives
      for (size_t c = static_cast<size_t>(d); c < chunks && !stop; c += static_cast<size_t>(K)) {
        const size_t start = c * C;
        const auto t0 = clock::now();
        if (position != start) position = seek(cap, start);
        busy_s[d] = busy_s[d] + std::chrono::duration<double>(clock::now() - t0).count();
        const size_t limit = c + 1 == chunks ? std::numeric_limits<size_t>::max() : C;
        size_t n = 0;
        if (position == start) {
          for (; n < limit && !stop; ++n) {
            cv::Mat frame;  // a new buffer per frame: the queue holds the previous ones
            const auto t1 = clock::now();
            const bool ok = cap->read(frame);
            if (ok && tracking_image && frame.channels() == 3) frame = brightestChannel(frame);
            busy_s[d] = busy_s[d] + std::chrono::duration<double>(clock::now() - t1).count();
            if (!ok) break;
            ++position;
            queues[static_cast<size_t>(d)]->push({Item::kFrame, std::move(frame)});
          }
        }
        queues[static_cast<size_t>(d)]->push({Item::kEnd, {}});
        if (n < limit) break;  // end of the file: later chunks are empty
      }
    } catch (...) {
      errors[static_cast<size_t>(d)] = std::current_exception();
      queues[static_cast<size_t>(d)]->push({Item::kError, {}});
    }
  }

  // JPEG luma: every decoder demuxes the whole stream (packets only, about 6 us each) and
  // decodes frames d, d + K, d + 2K, ... into its own queue.
  void decodePackets(int d, std::unique_ptr<cv::VideoCapture> cap) {
    using clock = std::chrono::steady_clock;
    try {
      cv::Mat packet;
      for (size_t k = 0; !stop && cap->read(packet); ++k) {
        if (k % static_cast<size_t>(K) != static_cast<size_t>(d)) continue;
        const auto t1 = clock::now();
        cv::Mat frame = cv::imdecode(packet, cv::IMREAD_GRAYSCALE);
        busy_s[d] = busy_s[d] + std::chrono::duration<double>(clock::now() - t1).count();
        if (frame.empty())
          throw std::runtime_error(fmt::format("{}: frame {} ({} bytes) is no JPEG that libjpeg decodes (run with "
                                               "--mjpg-colour to decode it with FFmpeg)",
                                               video.string(), k, packet.total()));
        queues[static_cast<size_t>(d)]->push({Item::kFrame, std::move(frame)});
      }
      queues[static_cast<size_t>(d)]->push({Item::kEnd, {}});
    } catch (...) {
      errors[static_cast<size_t>(d)] = std::current_exception();
      queues[static_cast<size_t>(d)]->push({Item::kError, {}});
    }
  }

  // Positions cap at frame `start`; returns the position reached (start, or past the end of the
  // file). A seek that lands elsewhere inside the file is redone by reading from the start.
  size_t seek(std::unique_ptr<cv::VideoCapture>& cap, size_t start) {
    cap->set(cv::CAP_PROP_POS_FRAMES, static_cast<double>(start));
    const double pos = cap->get(cv::CAP_PROP_POS_FRAMES);
    if (pos == static_cast<double>(start)) return start;
    const double count = cap->get(cv::CAP_PROP_FRAME_COUNT);
    if (count > 0 && static_cast<double>(start) >= count) return std::numeric_limits<size_t>::max();
    ++reopened;
    cap = openCapture(video);
    if (!cap->isOpened()) throw std::runtime_error(fmt::format("{}: cannot reopen video", video.string()));
    for (size_t k = 0; k < start; ++k)
      if (!cap->grab()) return std::numeric_limits<size_t>::max();
    return start;
  }
};

VideoReader::VideoReader(const std::filesystem::path& video, size_t expected_frames, const VideoReaderOptions& o)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.video = video;
  m.tracking_image = o.tracking_image;
  // Not handed to OpenCV's other backends: they probe USB cameras for a name that is no file.
  if (!std::filesystem::is_regular_file(video)) throw data::InputError(video.string(), 0, "", "no such video file");
  std::unique_ptr<cv::VideoCapture> first = openCapture(video);
  if (!first->isOpened()) throw data::InputError(video.string(), 0, "", "cannot open video");
  const int code = static_cast<int>(first->get(cv::CAP_PROP_FOURCC));
  for (int i = 0; i < 4; ++i) m.fourcc += static_cast<char>((code >> (8 * i)) & 0xff);
  const int hw = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  int K = o.decoders > 0 ? o.decoders : std::min(hw, 4);
  const double w = first->get(cv::CAP_PROP_FRAME_WIDTH), h = first->get(cv::CAP_PROP_FRAME_HEIGHT);
  const double frame_bytes = (w > 0 && h > 0 ? w * h : 640.0 * 480.0) * (o.tracking_image ? 1 : 3);
  size_t C = o.chunk_frames ? o.chunk_frames
                            : std::max<size_t>(32, static_cast<size_t>(static_cast<double>(o.chunk_bytes) / frame_bytes));
  // MJPG tracked on its luma: the packets as the file stores them (OpenCV's raw stream mode).
  m.packets = o.tracking_image && o.mjpg_luma && isMjpeg(m.fourcc) && first->getBackendName() == "FFMPEG" &&
              first->set(cv::CAP_PROP_FORMAT, -1);
  if (!m.packets) {
    if (K > 1 && first->getBackendName() != "FFMPEG") m.why_one = first->getBackendName() + " backend", K = 1;
    if (K > 1 && !intraOnly(m.fourcc)) m.why_one = "not intra-only", K = 1;
    if (K > 1 && expected_frames <= C) m.why_one = "one chunk", K = 1;
  }
  if (K == 1 && m.why_one.empty()) m.why_one = o.decoders == 1 ? "asked for" : "one hardware thread";
  m.K = K;
  const bool chunked = K > 1 && !m.packets;
  m.C = chunked ? C : 0;
  m.chunks = chunked ? (expected_frames + C - 1) / C : 1;
  m.errors.resize(static_cast<size_t>(K));
  m.busy_s = std::make_unique<std::atomic<double>[]>(static_cast<size_t>(K));
  for (int d = 0; d < K; ++d) {
    m.busy_s[d] = 0.0;
    m.queues.push_back(std::make_unique<Queue>(chunked ? C + 1 : 8));
  }
  for (int d = 0; d < K; ++d) {
    std::unique_ptr<cv::VideoCapture> cap = d == 0 ? std::move(first) : openCapture(video);
    if (!cap->isOpened()) throw data::InputError(video.string(), 0, "", "cannot open video a second time");
    if (d > 0 && m.packets && !cap->set(cv::CAP_PROP_FORMAT, -1))
      throw data::InputError(video.string(), 0, "", "the second reader gives no raw stream");
    m.threads.emplace_back([&m, d, c = std::move(cap)]() mutable {
      if (m.packets) m.decodePackets(d, std::move(c));
      else m.decode(d, std::move(c));
    });
  }
}

VideoReader::~VideoReader() {
  impl_->stop = true;
  for (auto& q : impl_->queues) q->close();
  for (std::thread& t : impl_->threads) t.join();
}

bool VideoReader::read(cv::Mat& frame) {
  Impl& m = *impl_;
  // The next item of decoder d: true with a frame, false at its end; rethrows its error.
  const auto take = [&](size_t d) {
    Item item = m.queues[d]->pop();
    if (item.kind == Item::kError) {
      m.ended = true;
      std::rethrow_exception(m.errors[d]);
    }
    if (item.kind != Item::kFrame) return false;
    frame = std::move(item.frame);
    return true;
  };
  if (m.packets && !m.ended) {  // frame k from decoder k mod K; the first end in that order ends the stream
    if (take(m.in_chunk++ % static_cast<size_t>(m.K))) return true;
  }
  while (!m.ended && !m.packets) {
    if (take(m.chunk % static_cast<size_t>(m.K))) {
      ++m.in_chunk;
      return true;
    }
    if (m.chunk + 1 >= m.chunks || m.in_chunk < m.C) break;  // the file ends in this chunk
    ++m.chunk;
    m.in_chunk = 0;
  }
  m.ended = true;
  return false;
}

int VideoReader::decoders() const { return impl_->K; }
size_t VideoReader::chunkFrames() const { return impl_->C; }
std::string VideoReader::fourcc() const { return impl_->fourcc; }

std::string VideoReader::describe() const {
  const Impl& m = *impl_;
  std::string code;
  for (char c : m.fourcc) code += std::isprint(static_cast<unsigned char>(c)) ? c : '?';
  if (m.packets)
    return fmt::format("{} JPEG luma decoder{} ({}; libjpeg on the stream's packets{})", m.K, m.K > 1 ? "s" : "", code,
                       m.K > 1 ? ", frame-parallel" : "; " + m.why_one);
  if (m.K == 1) return fmt::format("1 decoder ({}; {})", code, m.why_one);
  return fmt::format("{} decoders, chunks of {} frames ({}, intra-only){}", m.K, m.C, code,
                     m.reopened ? fmt::format("; {} seeks redone from the start", m.reopened.load()) : "");
}

double VideoReader::decodeSeconds() const {
  double s = 0;
  for (int d = 0; d < impl_->K; ++d) s += impl_->busy_s[d];
  return s;
}

}  // namespace omniloc::vision
