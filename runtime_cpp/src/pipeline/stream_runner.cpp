#include "hvio/pipeline/stream_runner.h"

#include <fstream>
#include <iterator>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "hvio/core/errors.h"
#include "hvio/core/thread_clock.h"

namespace hvio::pipeline {

namespace {
constexpr size_t kDecodedCapacity = 8;  // decoded frames waiting: a few, each ~0.3-1 MB
}

TimeNs stampOf(const Message& m) {
  return std::visit([](const auto& x) { return x.t_ns; }, m);
}

cv::Mat decodeGrey(const ImageData& image) {
  cv::Mat out;
  if (!image.pixels.empty()) {
    if (image.pixels.depth() != CV_8U) throw InputError(image.source + ": image is not 8-bit");
    if (image.pixels.channels() == 1) return image.pixels;
    if (image.pixels.channels() != 3) throw InputError(image.source + ": image has " +
                                                       std::to_string(image.pixels.channels()) + " channels, expected 1 or 3");
    cv::cvtColor(image.pixels, out, cv::COLOR_BGR2GRAY);
    return out;
  }
  std::vector<std::uint8_t> bytes;
  const std::vector<std::uint8_t>* data = &image.encoded;
  if (!image.path.empty()) {
    std::ifstream in(image.path, std::ios::binary);
    if (!in) throw InputError(image.path + ": image cannot be read");
    bytes.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    data = &bytes;
  }
  if (data->empty()) throw InputError(image.source + ": image is empty (0 bytes)");
  out = cv::imdecode(*data, cv::IMREAD_GRAYSCALE);
  if (out.empty()) throw InputError(image.source + ": image cannot be decoded (" + std::to_string(data->size()) + " bytes)");
  return out;
}

StreamRunner::StreamRunner(Pipeline& pipeline, size_t capacity)
    : pipeline_(pipeline), input_(capacity), decoded_(kDecodedCapacity) {
  decoder_ = std::thread([this] { decodeLoop(); });
  runner_ = std::thread([this] { pipelineLoop(); });
}

StreamRunner::~StreamRunner() {
  cancel();
  join();
}

bool StreamRunner::push(Message message) { return !cancelled_ && input_.push(std::move(message)); }

void StreamRunner::decodeLoop() {
  const double cpu0 = threadCpuMs();
  try {
    Message m;
    while (input_.pop(&m)) {
      Decoded d;
      if (const auto* img = std::get_if<ImageMessage>(&m)) {
        try {
          d.image = decodeGrey(img->image);
        } catch (const InputError& e) {  // a broken file is the pipeline's to report, by name
          d.error = e.what();
        }
      }
      d.message = std::move(m);
      if (!decoded_.push(std::move(d))) break;
      decode_cpu_ms_ = threadCpuMs() - cpu0;
    }
    decoded_.close();
  } catch (...) {
    fail(std::current_exception());
  }
  decode_cpu_ms_ = threadCpuMs() - cpu0;
}

void StreamRunner::pipelineLoop() {
  const double cpu0 = threadCpuMs();
  try {
    Decoded d;
    while (decoded_.pop(&d)) {
      if (const auto* s = std::get_if<ImuSample>(&d.message)) {
        pipeline_.feedImu(*s);
      } else if (const auto* p = std::get_if<PressureSample>(&d.message)) {
        pipeline_.feedPressure(*p);
      } else {
        const auto& img = std::get<ImageMessage>(d.message);
        pipeline_.feedImage(img.t_ns, img.cam_id, d.image, d.error);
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
  cancelled_ = true;
  input_.cancel();
  decoded_.cancel();
}

void StreamRunner::cancel() {
  cancelled_ = true;
  input_.cancel();
  decoded_.cancel();
}

bool StreamRunner::waitDone(int timeout_ms) {
  input_.close();
  std::unique_lock<std::mutex> lock(done_mutex_);
  return done_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [&] { return done_; });
}

void StreamRunner::join() {
  if (decoder_.joinable()) decoder_.join();
  if (runner_.joinable()) runner_.join();
}

void StreamRunner::finish() {
  input_.close();
  join();
  std::lock_guard<std::mutex> lock(done_mutex_);
  if (error_) std::rethrow_exception(error_);
}

}  // namespace hvio::pipeline
