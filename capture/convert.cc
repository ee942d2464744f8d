// ConvertToMono8: every backend's pixels become 8-bit grey here, so detection sees one format.

#include <algorithm>
#include <cstring>
#include <limits>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/camera.h"

namespace yubi {
namespace {

// The bytes a buffer must hold for `height` rows of `row_bytes` each, `stride` apart: the last row
// need not be padded (drivers and files often end the buffer right after it).
size_t NeededBytes(int height, int stride, size_t row_bytes) {
  return static_cast<size_t>(stride) * static_cast<size_t>(height - 1) + row_bytes;
}

bool DecodeMjpeg(const uint8_t* src, size_t src_bytes, int width, int height, uint8_t* dst) {
  if (src_bytes == 0 || src_bytes > static_cast<size_t>(std::numeric_limits<int>::max())) {
    return false;
  }
  const cv::Mat encoded(1, static_cast<int>(src_bytes), CV_8UC1, const_cast<uint8_t*>(src));
  try {
    // Not the imdecode overload that decodes into a given Mat: when decoding fails it hands that
    // Mat back untouched, so a corrupt frame would pass for the previous picture. The decoder
    // allocates per frame anyway; this adds one copy of an 8-bit image.
    const cv::Mat decoded = cv::imdecode(encoded, cv::IMREAD_GRAYSCALE);
    if (decoded.empty() || decoded.type() != CV_8UC1 || decoded.cols != width ||
        decoded.rows != height) {
      return false;
    }
    decoded.copyTo(cv::Mat(height, width, CV_8UC1, dst));
  } catch (const cv::Exception&) {
    return false;  // a corrupt frame is an incomplete frame, not a crash
  }
  return true;
}

}  // namespace

bool ConvertToMono8(PixelFormat format, const uint8_t* src, size_t src_bytes, int width, int height,
                    int src_stride, int mono16_shift, uint8_t* dst) {
  if (src == nullptr || dst == nullptr || width <= 0 || height <= 0) return false;
  const size_t w = static_cast<size_t>(width);
  switch (format) {
    case PixelFormat::kMono8: {
      if (src_stride < width || src_bytes < NeededBytes(height, src_stride, w)) return false;
      if (src_stride == width) {
        std::memcpy(dst, src, w * static_cast<size_t>(height));
        return true;
      }
      for (int y = 0; y < height; ++y) {
        std::memcpy(dst + y * w, src + static_cast<size_t>(y) * src_stride, w);
      }
      return true;
    }
    case PixelFormat::kMono16: {
      if (mono16_shift < 0 || mono16_shift > 15) return false;
      if (src_stride < 2 * width || src_bytes < NeededBytes(height, src_stride, 2 * w)) {
        return false;
      }
      for (int y = 0; y < height; ++y) {
        const uint8_t* row = src + static_cast<size_t>(y) * src_stride;
        uint8_t* out = dst + y * w;
        for (size_t x = 0; x < w; ++x) {
          // Little-endian (V4L2 Y16, GenICam Mono16); assembled bytewise so rows need no alignment.
          const unsigned v =
              static_cast<unsigned>(row[2 * x]) | (static_cast<unsigned>(row[2 * x + 1]) << 8);
          // A shift below 8 keeps more low bits than fit; saturate rather than wrap, so a bright
          // marker stays the brightest thing in the image.
          out[x] = static_cast<uint8_t>(std::min(v >> mono16_shift, 255u));
        }
      }
      return true;
    }
    case PixelFormat::kYuyv: {
      // Y0 U Y1 V: luma is every even byte; the chroma carries nothing for retro-reflective
      // markers.
      if (src_stride < 2 * width || src_bytes < NeededBytes(height, src_stride, 2 * w)) {
        return false;
      }
      for (int y = 0; y < height; ++y) {
        const uint8_t* row = src + static_cast<size_t>(y) * src_stride;
        uint8_t* out = dst + y * w;
        for (size_t x = 0; x < w; ++x) out[x] = row[2 * x];
      }
      return true;
    }
    case PixelFormat::kMjpeg:
      return DecodeMjpeg(src, src_bytes, width, height, dst);
  }
  return false;
}

}  // namespace yubi
