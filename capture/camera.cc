#include "capture/camera.h"

#include <time.h>

#include <algorithm>
#include <cctype>

namespace yubi {

const char* PixelFormatName(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8: return "Mono8";
    case PixelFormat::kMono16: return "Mono16";
    case PixelFormat::kYuyv: return "YUYV";
    case PixelFormat::kMjpeg: return "MJPEG";
  }
  return "?";
}

bool ParsePixelFormat(const std::string& name, PixelFormat* out) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (n == "mono8") *out = PixelFormat::kMono8;
  else if (n == "mono16") *out = PixelFormat::kMono16;
  else if (n == "yuyv") *out = PixelFormat::kYuyv;
  else if (n == "mjpeg") *out = PixelFormat::kMjpeg;
  else return false;
  return true;
}

int64_t MonotonicNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

const char* CameraStateName(CameraState s) {
  switch (s) {
    case CameraState::kClosed: return "closed";
    case CameraState::kOpen: return "open";
    case CameraState::kConfigured: return "configured";
    case CameraState::kStreaming: return "streaming";
    case CameraState::kStopped: return "stopped";
    case CameraState::kLost: return "lost";
  }
  return "?";
}

Status Camera::Require(const char* call, std::initializer_list<CameraState> states) const {
  for (CameraState s : states)
    if (s == state_) return Status::Ok();
  return Status::Error(name_ + ": " + call + " not allowed while " + CameraStateName(state_));
}

}  // namespace yubi
