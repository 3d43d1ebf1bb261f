// Decodes a run's images ahead of the pipeline in one background thread, as a camera driver
// delivers frames: the front-end and estimator stay on the calling thread (their speed targets
// are single-threaded) and image decoding, an artefact of datasets stored as PNG, is timed apart.
#pragma once

#include <condition_variable>
#include <deque>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include <opencv2/core.hpp>

#include "hvio/io/asl_image_reader.h"

namespace hvio::io {

struct ImageJob {
  TimeNs t_ns = 0;                        ///< camera stamp of the frame
  AslImageEntry left;
  std::optional<AslImageEntry> right;     ///< stereo: the right image of the same stamp
};

struct DecodedFrame {
  TimeNs t_ns = 0;
  cv::Mat left, right;                    ///< 8-bit grey; right empty for mono
  std::string error;                      ///< non-empty: the frame could not be decoded (why)
  double decode_cpu_ms = 0;               ///< CPU time of the decoding thread for this frame
};

class ImagePrefetcher {
 public:
  /// Starts decoding `jobs` in order, keeping at most `capacity` decoded frames waiting
  /// (memory stays bounded however far the pipeline falls behind).
  ImagePrefetcher(std::vector<ImageJob> jobs, size_t capacity);
  ~ImagePrefetcher();  ///< stops the thread (frames not taken yet are dropped)
  ImagePrefetcher(const ImagePrefetcher&) = delete;
  ImagePrefetcher& operator=(const ImagePrefetcher&) = delete;

  /// The next frame in job order; blocks until it is decoded. false after the last one.
  bool next(DecodedFrame* frame);

 private:
  void run();

  std::vector<ImageJob> jobs_;
  size_t capacity_;
  std::deque<DecodedFrame> ready_;
  size_t consumed_ = 0;
  bool stop_ = false;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::thread worker_;
};

}  // namespace hvio::io
