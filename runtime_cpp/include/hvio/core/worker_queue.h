// A worker thread fed through a queue that never blocks its producer (the census and the loop
// closer beside the pipeline thread). `capacity` bounds the waiting items that count against it:
// push() refuses one more (counted in refused(); the caller decides what a refusal means), while
// pushUncounted() always queues (cheap items that must not be lost: a loop node without its
// images, a loop correction for the census). Items are worked on in order, one at a time.
#pragma once

#include <algorithm>
#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

#include "hvio/core/thread_clock.h"

namespace hvio {

template <class Item>
class WorkerQueue {
 public:
  /// Starts the worker thread, which calls work(item) for each item. Declare a WorkerQueue after
  /// every member its work touches: it is then destroyed (its thread stopped) first.
  WorkerQueue(size_t capacity, std::function<void(Item&)> work)
      : capacity_(capacity), work_(std::move(work)), thread_([this] { run(); }) {}
  ~WorkerQueue() { stop(); }
  WorkerQueue(const WorkerQueue&) = delete;
  WorkerQueue& operator=(const WorkerQueue&) = delete;

  /// Whether push() would queue now (only the worker empties the queue meanwhile).
  bool hasRoom() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return counted_ < capacity_ && !closed_;
  }
  /// Queues the item unless `capacity` counted items wait (then refused, false). Never blocks on the work.
  bool push(Item item) { return enqueue(std::move(item), true); }
  /// Queues the item whatever waits (it does not count against the capacity).
  void pushUncounted(Item item) { enqueue(std::move(item), false); }
  /// Works off what is queued, then ends the thread. Later pushes are refused.
  void close() { end(false); }
  /// Drops what is queued and ends the thread (after the item in hand).
  void stop() { end(true); }

  size_t maxQueued() const { return locked(max_queued_); }
  int refused() const { return locked(refused_); }
  /// The worker thread's CPU seconds, once closed or stopped.
  double threadCpuS() const { return locked(thread_cpu_s_); }

 private:
  struct Entry {
    Item item;
    bool counted = false;
  };

  bool enqueue(Item&& item, bool counted) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      if (closed_ || (counted && counted_ >= capacity_)) {
        ++refused_;
        return false;
      }
      counted_ += counted ? 1 : 0;
      queue_.push_back({std::move(item), counted});
      max_queued_ = std::max(max_queued_, queue_.size());
    }
    cv_.notify_one();
    return true;
  }

  void end(bool drop) {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      closed_ = true;
      if (drop) {
        stop_ = true;
        queue_.clear();
        counted_ = 0;
      }
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  void run() {
    const double cpu0_ms = threadCpuMs();
    for (;;) {
      Entry e;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        cv_.wait(lock, [&] { return stop_ || closed_ || !queue_.empty(); });
        if (stop_ || queue_.empty()) break;
        e = std::move(queue_.front());
        queue_.pop_front();
        counted_ -= e.counted ? 1 : 0;
      }
      work_(e.item);
    }
    std::lock_guard<std::mutex> lock(mutex_);
    thread_cpu_s_ = (threadCpuMs() - cpu0_ms) * 1e-3;
  }

  template <class T>
  T locked(const T& v) const {
    std::lock_guard<std::mutex> lock(mutex_);
    return v;
  }

  const size_t capacity_;
  const std::function<void(Item&)> work_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<Entry> queue_;
  size_t counted_ = 0, max_queued_ = 0;
  int refused_ = 0;
  bool closed_ = false, stop_ = false;
  double thread_cpu_s_ = 0;
  std::thread thread_;  // last: started once everything above exists
};

}  // namespace hvio
