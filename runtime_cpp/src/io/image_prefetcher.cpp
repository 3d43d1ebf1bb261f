#include "hvio/io/image_prefetcher.h"

#include <exception>

#include "hvio/core/errors.h"
#include "hvio/core/thread_clock.h"

namespace hvio::io {
ImagePrefetcher::ImagePrefetcher(std::vector<ImageJob> jobs, size_t capacity)
    : jobs_(std::move(jobs)), capacity_(capacity > 0 ? capacity : 1) {
  worker_ = std::thread([this] { run(); });
}

ImagePrefetcher::~ImagePrefetcher() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stop_ = true;
  }
  cv_.notify_all();
  if (worker_.joinable()) worker_.join();
}

void ImagePrefetcher::run() {
  for (const ImageJob& job : jobs_) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      cv_.wait(lock, [&] { return stop_ || ready_.size() < capacity_; });
      if (stop_) return;
    }
    DecodedFrame f;
    f.t_ns = job.t_ns;
    const double cpu0 = threadCpuMs();
    try {
      f.left = loadAslImage(job.left);
      if (job.right) f.right = loadAslImage(*job.right);
    } catch (const std::exception& e) {  // a broken file is the pipeline's to report, by name
      f.left.release();
      f.right.release();
      f.error = e.what();
    }
    f.decode_cpu_ms = threadCpuMs() - cpu0;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      ready_.push_back(std::move(f));
    }
    cv_.notify_all();
  }
}

bool ImagePrefetcher::next(DecodedFrame* frame) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (consumed_ >= jobs_.size()) return false;
  cv_.wait(lock, [&] { return !ready_.empty(); });
  *frame = std::move(ready_.front());
  ready_.pop_front();
  ++consumed_;
  lock.unlock();
  cv_.notify_all();
  return true;
}

}  // namespace hvio::io
