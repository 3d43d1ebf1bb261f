// The messages a source hands to the pipeline (docs/architecture.md "Streaming pipeline").
// Readers of any format produce these: the C++ ASL source for `hvio-run`, the Python readers
// (ASL, MCAP, ROS 1 bags, AQUALOC raw) through the extension for `hvio run`.
#pragma once

#include <cstdint>
#include <string>
#include <variant>
#include <vector>

#include <opencv2/core.hpp>

#include "hvio/core/messages.h"

namespace hvio::pipeline {

/// An image as its source stores it. Exactly one of `path`, `encoded`, `pixels` is set:
/// a file to read and decode (ASL), PNG/JPEG bytes (bags, MCAP), or decoded pixels (raw
/// image messages). Decoding happens in the pipeline's decode stage, one function for all.
struct ImageData {
  std::string source;                 ///< file or "<bag>:<topic>", named in errors
  std::string path;                   ///< file to read
  std::vector<std::uint8_t> encoded;  ///< PNG / JPEG bytes
  cv::Mat pixels;                     ///< 8-bit grey or BGR
};

/// One camera's image at t_ns (IMU clock: the source applied the camera-IMU time offset).
struct ImageMessage {
  TimeNs t_ns = 0;
  int cam_id = 0;
  ImageData image;
};

using Message = std::variant<ImuSample, PressureSample, ImageMessage>;

/// Decodes to 8-bit grey (IMREAD_GRAYSCALE for files and bytes, so a PNG gives the same pixels
/// whichever way it arrived). Throws InputError naming the source when it cannot.
cv::Mat decodeGrey(const ImageData& image);
/// The same image in colour (BGR; a grey image stays grey), for the census's detector.
cv::Mat decodeColour(const ImageData& image);

/// Stamp of any message.
TimeNs stampOf(const Message& m);

}  // namespace hvio::pipeline
