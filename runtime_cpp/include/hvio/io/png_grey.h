// PNG straight to grey for the frame decoders: PNG decoding was most of `hvio run`'s CPU on
// stereo recordings, and zlib's inflate most of that (docs/numbers.md). libdeflate inflates
// faster; the unfilter is fused with the grey conversion, which is libpng's own rule, so the
// image equals cv::imdecode(IMREAD_GRAYSCALE) bit for bit (test_png_grey.cpp).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include <opencv2/core.hpp>

namespace hvio::io {

/// The grey image of an 8-bit, non-interlaced grey or RGB PNG without colour-management chunks.
/// nullopt for anything else (not a PNG, 16-bit, palette, alpha, interlaced, gAMA/sRGB/iCCP/...):
/// the caller decodes those with OpenCV. A PNG that is broken (truncated, bad CRC, bad data)
/// throws InputError naming `source`.
std::optional<cv::Mat> decodePngGrey(const std::uint8_t* bytes, std::size_t size, const std::string& source);

}  // namespace hvio::io
