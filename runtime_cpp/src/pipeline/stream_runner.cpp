#include "hvio/pipeline/stream_runner.h"

#include <fstream>
#include <iterator>
#include <memory>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hvio/core/errors.h"
#include "hvio/core/thread_clock.h"
#include "hvio/io/png_grey.h"

namespace hvio::pipeline {

namespace {
// Messages decoded ahead of the pipeline: ~6 frames of IMU + stereo pairs (images ~0.3-1 MB).
constexpr size_t kDecodedAhead = 64;
// The image's encoded bytes: its own, or the file's read into `storage`.
const std::vector<std::uint8_t>* encodedBytes(const ImageData& image, std::vector<std::uint8_t>* storage) {
  if (image.path.empty()) return &image.encoded;
  std::ifstream in(image.path, std::ios::binary);
  if (!in) throw InputError(image.path + ": image cannot be read");
  storage->assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
  return storage;
}

}  // namespace

TimeNs stampOf(const Message& m) {
  return std::visit([](const auto& x) { return x.t_ns; }, m);
}

cv::Mat decodeGrey(const ImageData& image) {
  cv::Mat out;
  if (!image.pixels.empty()) {
    if (image.pixels.depth() != CV_8U) throw InputError(image.source + ": image is not 8-bit");
    if (image.pixels.channels() == 1) return image.pixels;
    if (image.pixels.channels() != 3)
      throw InputError(image.source + ": image has " + std::to_string(image.pixels.channels()) +
                       " channels, expected 1 or 3");
    cv::cvtColor(image.pixels, out, cv::COLOR_BGR2GRAY);
    return out;
  }
  std::vector<std::uint8_t> bytes;
  const std::vector<std::uint8_t>* data = encodedBytes(image, &bytes);
  if (data->empty()) throw InputError(image.source + ": image is empty (0 bytes)");
  if (auto grey = io::decodePngGrey(data->data(), data->size(), image.source)) return *grey;
  out = cv::imdecode(*data, cv::IMREAD_GRAYSCALE);
  if (out.empty())
    throw InputError(image.source + ": image cannot be decoded (" + std::to_string(data->size()) + " bytes)");
  return out;
}

cv::Mat decodeColour(const ImageData& image) {
  if (!image.pixels.empty()) return image.pixels;
  std::vector<std::uint8_t> bytes;
  const std::vector<std::uint8_t>* data = encodedBytes(image, &bytes);
  cv::Mat out = data->empty() ? cv::Mat() : cv::imdecode(*data, cv::IMREAD_COLOR);
  if (out.empty()) throw InputError(image.source + ": image cannot be decoded in colour");
  return out;
}

StreamRunner::StreamRunner(Pipeline& pipeline, size_t capacity, int decode_workers)
    : pipeline_(pipeline), input_(capacity) {
  workers_running_ = std::max(1, decode_workers);
  for (int i = 0; i < workers_running_; ++i) decoders_.emplace_back([this] { decodeLoop(); });
  runner_ = std::thread([this] { pipelineLoop(); });
}

StreamRunner::~StreamRunner() {
  cancel();
  join();
}

bool StreamRunner::push(Message message) { return !cancelled_ && input_.push({n_pushed_++, std::move(message)}); }

void StreamRunner::decodeLoop() {
  const double cpu0 = threadCpuMs();
  try {
    Numbered item;
    while (input_.pop(&item)) {
      Decoded d;
      if (const auto* img = std::get_if<ImageMessage>(&item.second)) {
        try {
          d.image = decodeGrey(img->image);
        } catch (const InputError& e) {  // a broken file is the pipeline's to report, by name
          d.error = e.what();
        }
      }
      d.message = std::move(item.second);
      std::unique_lock<std::mutex> lock(ready_mutex_);
      // Wait while this one is far ahead of what the pipeline takes (bounded memory); the
      // message the pipeline waits for is never held back, so this cannot deadlock.
      ready_cv_.wait(lock, [&] { return cancelled_ || item.first < next_ + kDecodedAhead; });
      if (cancelled_) break;
      ready_.emplace(item.first, std::move(d));
      ready_cv_.notify_all();
    }
  } catch (...) {
    fail(std::current_exception());
  }
  std::lock_guard<std::mutex> lock(ready_mutex_);
  decode_cpu_ms_ = decode_cpu_ms_ + (threadCpuMs() - cpu0);
  --workers_running_;
  ready_cv_.notify_all();
}

bool StreamRunner::takeNext(Decoded* out) {
  std::unique_lock<std::mutex> lock(ready_mutex_);
  ready_cv_.wait(lock, [&] { return cancelled_ || ready_.count(next_) || workers_running_ == 0; });
  auto it = ready_.find(next_);
  if (cancelled_ || it == ready_.end()) return false;  // cancelled, or every message taken
  *out = std::move(it->second);
  ready_.erase(it);
  ++next_;
  ready_cv_.notify_all();
  return true;
}

void StreamRunner::pipelineLoop() {
  const double cpu0 = threadCpuMs();
  try {
    Decoded d;
    while (takeNext(&d)) {
      if (const auto* s = std::get_if<ImuSample>(&d.message)) {
        pipeline_.feedImu(*s);
      } else if (const auto* p = std::get_if<PressureSample>(&d.message)) {
        pipeline_.feedPressure(*p);
      } else {
        auto& img = std::get<ImageMessage>(d.message);
        census::ColourDecoder colour;
        if (img.cam_id == 0 && d.error.empty()) {  // decoded again only for a census keyframe
          auto source = std::make_shared<const ImageData>(std::move(img.image));
          colour = [source] { return decodeColour(*source); };
        }
        pipeline_.feedImage(img.t_ns, img.cam_id, d.image, d.error, std::move(colour));
      }
    }
    if (!cancelled_) pipeline_.finish();
  } catch (...) {
    fail(std::current_exception());
  }
  pipeline_cpu_ms_ = threadCpuMs() - cpu0;
  std::lock_guard<std::mutex> lock(done_mutex_);
  done_ = true;
  done_cv_.notify_all();
}

void StreamRunner::fail(std::exception_ptr error) {
  {
    std::lock_guard<std::mutex> lock(done_mutex_);
    if (!error_) error_ = error;
  }
  cancel();
}

void StreamRunner::cancel() {
  cancelled_ = true;
  input_.cancel();
  std::lock_guard<std::mutex> lock(ready_mutex_);
  ready_cv_.notify_all();
}

bool StreamRunner::waitDone(int timeout_ms) {
  input_.close();
  std::unique_lock<std::mutex> lock(done_mutex_);
  return done_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return done_; });
}

void StreamRunner::join() {
  for (auto& t : decoders_)
    if (t.joinable()) t.join();
  if (runner_.joinable()) runner_.join();
}

void StreamRunner::finish() {
  input_.close();
  join();
  std::lock_guard<std::mutex> lock(done_mutex_);
  if (error_) std::rethrow_exception(error_);
}

}  // namespace hvio::pipeline
