// Runs a Pipeline behind a source, as a vehicle's drivers would: the source pushes messages
// (the caller's thread: a file reader, or Python), decode workers turn encoded images into
// pixels (PNG decoding of a 20 Hz stereo pair costs more CPU than the pipeline itself, so
// there are two), and the pipeline thread runs front-end and estimator on them in push order,
// so the result equals feeding the Pipeline directly. Memory is bounded: at most `capacity`
// messages wait to be decoded and kDecodedAhead decoded ones wait for the pipeline.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <exception>
#include <map>
#include <mutex>
#include <thread>
#include <vector>

#include "hvio/pipeline/pipeline.h"
#include "hvio/pipeline/stream_messages.h"

namespace hvio::pipeline {

/// A bounded FIFO between two threads; close() ends it, cancel() drops what is left.
template <typename T>
class BoundedQueue {
 public:
  explicit BoundedQueue(size_t capacity) : capacity_(capacity ? capacity : 1) {}
  /// false if the queue was cancelled (the item is dropped).
  bool push(T item) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return cancelled_ || items_.size() < capacity_; });
    if (cancelled_) return false;
    items_.push_back(std::move(item));
    cv_.notify_all();
    return true;
  }
  /// false at the end (closed and empty) or when cancelled.
  bool pop(T* item) {
    std::unique_lock<std::mutex> lock(mutex_);
    cv_.wait(lock, [&] { return cancelled_ || closed_ || !items_.empty(); });
    if (cancelled_ || items_.empty()) return false;
    *item = std::move(items_.front());
    items_.pop_front();
    cv_.notify_all();
    return true;
  }
  void close() {
    std::lock_guard<std::mutex> lock(mutex_);
    closed_ = true;
    cv_.notify_all();
  }
  void cancel() {
    std::lock_guard<std::mutex> lock(mutex_);
    cancelled_ = true;
    items_.clear();
    cv_.notify_all();
  }

 private:
  size_t capacity_;
  std::deque<T> items_;
  bool closed_ = false, cancelled_ = false;
  std::mutex mutex_;
  std::condition_variable cv_;
};

class StreamRunner {
 public:
  explicit StreamRunner(Pipeline& pipeline, size_t capacity = 256, int decode_workers = 2);
  ~StreamRunner();  ///< cancels and joins
  StreamRunner(const StreamRunner&) = delete;
  StreamRunner& operator=(const StreamRunner&) = delete;

  /// Blocks while the queue is full; false once the run stopped (cancelled or failed).
  bool push(Message message);
  /// No more messages: waits for the pipeline to finish, then rethrows what a worker threw.
  void finish();
  /// Waits up to timeout_ms for finish(); true when done (for callers that poll signals).
  bool waitDone(int timeout_ms);
  /// Stops soon (Ctrl-C): queued messages are dropped, finish() returns promptly.
  void cancel();
  bool cancelled() const { return cancelled_; }

  double decodeCpuMs() const { return decode_cpu_ms_; }
  double pipelineCpuMs() const { return pipeline_cpu_ms_; }

 private:
  // After decoding: the image as pixels, or why it could not be decoded.
  struct Decoded {
    Message message;
    cv::Mat image;
    std::string error;
  };
  using Numbered = std::pair<size_t, Message>;

  void decodeLoop();
  void pipelineLoop();
  bool takeNext(Decoded* out);  // the next message in push order, once decoded
  void fail(std::exception_ptr error);
  void join();

  Pipeline& pipeline_;
  BoundedQueue<Numbered> input_;
  size_t n_pushed_ = 0;  // only the source's thread pushes
  // Decoded messages by number, until the pipeline thread takes them in order.
  std::mutex ready_mutex_;
  std::condition_variable ready_cv_;
  std::map<size_t, Decoded> ready_;
  size_t next_ = 0;
  int workers_running_ = 0;
  std::atomic<bool> cancelled_{false};
  std::atomic<double> decode_cpu_ms_{0}, pipeline_cpu_ms_{0};
  std::mutex done_mutex_;
  std::condition_variable done_cv_;
  bool done_ = false;
  std::exception_ptr error_;
  std::vector<std::thread> decoders_;
  std::thread runner_;
};

}  // namespace hvio::pipeline
