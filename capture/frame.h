#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace yubi {

struct Observation;

// Pixel formats the backends deliver. Every frame is converted to 8-bit grey (Mono8) before it is
// handed on: Mono16 keeps its high byte (bits above `mono16_shift`), YUYV keeps its Y plane, MJPEG
// is decoded.
enum class PixelFormat { kMono8, kMono16, kYuyv, kMjpeg };
const char* PixelFormatName(PixelFormat f);
// Parses "Mono8", "Mono16", "YUYV", "MJPEG" (case-insensitive); false for anything else.
bool ParsePixelFormat(const std::string& name, PixelFormat* out);

constexpr int64_t kNoTimestamp = -1;

// One camera frame as seen by the processing callback: an 8-bit grey image that stays valid only
// during the callback (its buffer goes back to the camera's pool afterwards).
struct Frame {
  int camera = 0;         // index of the camera in the session
  uint64_t frame_id = 0;  // the device's frame counter (or the backend's sequence)
  int64_t device_timestamp_ns = kNoTimestamp;  // the camera's clock, where the backend has one
  int64_t arrival_ns = 0;                      // host CLOCK_MONOTONIC when the frame arrived
  int width = 0;
  int height = 0;
  int stride = 0;                   // bytes per row
  const uint8_t* pixels = nullptr;  // Mono8
  // A replay of recorded 2-D observations: these instead of pixels (null) and detection.
  const std::vector<Observation>* observations = nullptr;
  // A replay of marker regions: the background level and noise the live detection measured on the
  // whole image (the pixels hold only the regions), to detect with instead of measuring them.
  bool given_background = false;
  float background = 0, noise = 0;
};

// The host's CLOCK_MONOTONIC in nanoseconds.
int64_t MonotonicNs();

}  // namespace yubi
