#include "hvio/io/png_grey.h"

#include <libdeflate.h>

#include <array>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <vector>

#include "hvio/core/errors.h"

namespace hvio::io {
namespace {

constexpr std::array<std::uint8_t, 8> kSignature = {137, 80, 78, 71, 13, 10, 26, 10};
// libpng's rgb_to_gray with OpenCV's (0.299, 0.587): 15-bit coefficients truncated from
// 0.299 * 32768 and 0.587 * 32768, blue the rest; the sum is truncated, grey pixels pass as they are.
constexpr std::uint32_t kRed = 9797, kGreen = 19234, kBlue = 32768 - kRed - kGreen;

std::uint32_t bigEndian32(const std::uint8_t* p) {
  return (std::uint32_t{p[0]} << 24) | (std::uint32_t{p[1]} << 16) | (std::uint32_t{p[2]} << 8) | p[3];
}

struct Header {
  std::uint32_t width = 0, height = 0;
  int channels = 0;  // 1 grey, 3 RGB; 0: a kind this decoder leaves to OpenCV
};

// Chunks that change what libpng makes of the pixels (colour management, palette, transparency).
bool changesPixels(const char* type) {
  for (const char* t : {"PLTE", "tRNS", "gAMA", "sRGB", "iCCP", "cHRM", "sBIT"})
    if (std::memcmp(type, t, 4) == 0) return true;
  return false;
}

Header readHeader(const std::uint8_t* d) {
  Header h;
  h.width = bigEndian32(d);
  h.height = bigEndian32(d + 4);
  const int bit_depth = d[8], colour = d[9], interlace = d[12];
  if (bit_depth == 8 && interlace == 0 && d[10] == 0 && d[11] == 0) h.channels = colour == 0 ? 1 : colour == 2 ? 3 : 0;
  return h;
}

// Walks the chunks, checking each CRC: the header and the concatenated image data, or nullopt
// where OpenCV should decode it.
std::optional<Header> readChunks(const std::uint8_t* bytes, std::size_t size, const std::string& source,
                                 std::vector<std::uint8_t>& idat) {
  Header h;
  bool have_header = false, ended = false;
  idat.clear();
  for (std::size_t pos = kSignature.size(); !ended;) {
    if (pos + 12 > size) throw InputError(source + ": PNG truncated at byte " + std::to_string(pos));
    const std::uint32_t length = bigEndian32(bytes + pos);
    const char* type = reinterpret_cast<const char*>(bytes + pos + 4);
    if (length > size - pos - 12)
      throw InputError(source + ": PNG chunk of " + std::to_string(length) + " bytes runs past the end of the file");
    const std::uint8_t* data = bytes + pos + 8;
    if (libdeflate_crc32(0, bytes + pos + 4, length + 4) != bigEndian32(data + length))
      throw InputError(source + ": PNG chunk '" + std::string(type, 4) + "' at byte " + std::to_string(pos) +
                       " fails its CRC");
    if (std::memcmp(type, "IHDR", 4) == 0 && length == 13) {
      h = readHeader(data);
      have_header = true;
      if (h.channels == 0) return std::nullopt;
    } else if (std::memcmp(type, "IDAT", 4) == 0) {
      idat.insert(idat.end(), data, data + length);
    } else if (std::memcmp(type, "IEND", 4) == 0) {
      ended = true;
    } else if (changesPixels(type)) {
      return std::nullopt;
    }
    pos += 12 + length;
  }
  if (!have_header || idat.empty()) throw InputError(source + ": PNG without IHDR or IDAT");
  return h;
}

std::uint8_t paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  return static_cast<std::uint8_t>(pa <= pb && pa <= pc ? a : pb <= pc ? b : c);
}

// Undoes the row's filter in place (PNG filter types 0-4, bpp bytes per pixel).
void unfilterRow(int filter, std::uint8_t* row, const std::uint8_t* prev, std::size_t n, int bpp) {
  switch (filter) {
    case 0:
      return;
    case 1:
      for (std::size_t i = bpp; i < n; ++i) row[i] = static_cast<std::uint8_t>(row[i] + row[i - bpp]);
      return;
    case 2:
      for (std::size_t i = 0; i < n; ++i) row[i] = static_cast<std::uint8_t>(row[i] + prev[i]);
      return;
    case 3:
      for (int i = 0; i < bpp; ++i) row[i] = static_cast<std::uint8_t>(row[i] + (prev[i] >> 1));
      for (std::size_t i = bpp; i < n; ++i)
        row[i] = static_cast<std::uint8_t>(row[i] + ((row[i - bpp] + prev[i]) >> 1));
      return;
    case 4:
      for (int i = 0; i < bpp; ++i) row[i] = static_cast<std::uint8_t>(row[i] + prev[i]);
      for (std::size_t i = bpp; i < n; ++i)
        row[i] = static_cast<std::uint8_t>(row[i] + paeth(row[i - bpp], prev[i], prev[i - bpp]));
      return;
  }
}

void rgbRowToGrey(const std::uint8_t* rgb, std::uint8_t* grey, std::size_t width) {
  for (std::size_t x = 0; x < width; ++x, rgb += 3) {
    const std::uint32_t r = rgb[0], g = rgb[1], b = rgb[2];
    grey[x] = r == g && r == b ? static_cast<std::uint8_t>(r)
                               : static_cast<std::uint8_t>((kRed * r + kGreen * g + kBlue * b) >> 15);
  }
}

struct DecompressorDeleter {
  void operator()(libdeflate_decompressor* d) const { libdeflate_free_decompressor(d); }
};

}  // namespace

std::optional<cv::Mat> decodePngGrey(const std::uint8_t* bytes, std::size_t size, const std::string& source) {
  if (size < kSignature.size() || std::memcmp(bytes, kSignature.data(), kSignature.size()) != 0) return std::nullopt;
  thread_local std::vector<std::uint8_t> idat, raw;
  thread_local std::unique_ptr<libdeflate_decompressor, DecompressorDeleter> inflater(libdeflate_alloc_decompressor());
  const auto h = readChunks(bytes, size, source, idat);
  if (!h) return std::nullopt;
  if (h->width == 0 || h->height == 0 || h->width > (1u << 16) || h->height > (1u << 16))
    throw InputError(source + ": PNG of " + std::to_string(h->width) + "x" + std::to_string(h->height) + " pixels");
  const std::size_t stride = std::size_t{h->width} * h->channels;
  raw.resize((stride + 1) * h->height);
  std::size_t got = 0;
  const auto rc = libdeflate_zlib_decompress(inflater.get(), idat.data(), idat.size(), raw.data(), raw.size(), &got);
  if (rc == LIBDEFLATE_INSUFFICIENT_SPACE) return std::nullopt;  // trailing data: libpng's call
  if (rc != LIBDEFLATE_SUCCESS || got != raw.size())
    throw InputError(source + ": PNG image data does not inflate to " + std::to_string(raw.size()) + " bytes");
  cv::Mat grey(static_cast<int>(h->height), static_cast<int>(h->width), CV_8U);
  thread_local std::vector<std::uint8_t> zero_row;  // the row above the first one
  zero_row.assign(stride, 0);
  const std::uint8_t* prev = zero_row.data();
  for (std::uint32_t y = 0; y < h->height; ++y) {
    std::uint8_t* row = raw.data() + y * (stride + 1);
    if (row[0] > 4)
      throw InputError(source + ": PNG row " + std::to_string(y) + " has filter type " + std::to_string(row[0]));
    unfilterRow(row[0], row + 1, prev, stride, h->channels);
    if (h->channels == 3)
      rgbRowToGrey(row + 1, grey.ptr<std::uint8_t>(static_cast<int>(y)), h->width);
    else
      std::memcpy(grey.ptr<std::uint8_t>(static_cast<int>(y)), row + 1, stride);
    prev = row + 1;
  }
  return grey;
}

}  // namespace hvio::io
