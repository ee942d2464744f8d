#include "capture/camera.h"

#include <time.h>

#include <algorithm>
#include <cctype>

#include "util/check.h"

namespace yubi {

std::string CameraSettings::Check() const {
  return check::First(
      {check::Range("width", width, 0, 65535), check::Range("height", height, 0, 65535),
       check::Range("offset_x", offset_x, 0, 65535), check::Range("offset_y", offset_y, 0, 65535),
       check::Range("fps", fps, 0, 100000), check::Range("exposure_us", exposure_us, 0, 1e8),
       check::That(gain_db < 0 || gain_db <= 100,
                   "gain_db must be at most 100 (or negative: leave as it is)"),
       check::Range("packet_size", packet_size, 0, 65535),
       check::Range("buffer_count", buffer_count, 2, 256),
       check::Range("mono16_shift", mono16_shift, 0, 15)});
}

const char* PixelFormatName(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
      return "Mono8";
    case PixelFormat::kMono16:
      return "Mono16";
    case PixelFormat::kYuyv:
      return "YUYV";
    case PixelFormat::kMjpeg:
      return "MJPEG";
  }
  return "?";
}

bool ParsePixelFormat(const std::string& name, PixelFormat* out) {
  std::string n = name;
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  if (n == "mono8")
    *out = PixelFormat::kMono8;
  else if (n == "mono16")
    *out = PixelFormat::kMono16;
  else if (n == "yuyv")
    *out = PixelFormat::kYuyv;
  else if (n == "mjpeg")
    *out = PixelFormat::kMjpeg;
  else
    return false;
  return true;
}

int64_t MonotonicNs() {
  timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

const char* CameraStateName(CameraState s) {
  switch (s) {
    case CameraState::kClosed:
      return "closed";
    case CameraState::kOpen:
      return "open";
    case CameraState::kConfigured:
      return "configured";
    case CameraState::kStreaming:
      return "streaming";
    case CameraState::kStopped:
      return "stopped";
    case CameraState::kLost:
      return "lost";
  }
  return "?";
}

Status Camera::Require(const char* call, std::initializer_list<CameraState> states) const {
  const CameraState now = state();
  for (CameraState s : states)
    if (s == now) return Status::Ok();
  return Status::Error(name_ + ": " + call + " not allowed while " + CameraStateName(now));
}

Status Camera::Finish(Status s, CameraState success, CameraState failure) {
  if (lost_mark_.exchange(false, std::memory_order_acq_rel)) {
    SetState(CameraState::kLost);
  } else {
    SetState(s ? success : failure);
  }
  return s;
}

Status Camera::Open() {
  if (Status s = Require("Open", {CameraState::kClosed}); !s) return s;
  lost_mark_ = false;
  Status s = DoOpen();
  // A device that vanished while being opened is simply not open.
  lost_mark_ = false;
  SetState(s ? CameraState::kOpen : CameraState::kClosed);
  return s;
}

Status Camera::Configure(const CameraSettings& settings) {
  if (Status s = Require("Configure",
                         {CameraState::kOpen, CameraState::kConfigured, CameraState::kStopped});
      !s) {
    return s;
  }
  if (const std::string p = settings.Check(); !p.empty())
    return Status::Error(name() + ": camera settings: " + p);
  Status s = DoConfigure(settings);
  // A Configure the device's loss cut short is the one Reopen completes.
  if (s || lost_marked()) {
    last_settings_ = settings;
    configured_once_ = true;
  }
  return Finish(std::move(s), CameraState::kConfigured, CameraState::kOpen);
}

Status Camera::Start() {
  const CameraState before = state();
  if (Status s = Require("Start", {CameraState::kConfigured, CameraState::kStopped}); !s) return s;
  return Finish(DoStart(), CameraState::kStreaming, before);
}

GrabStatus Camera::Grab(int timeout_ms, Frame* frame) {
  const CameraState now = state();
  if (now == CameraState::kLost) return GrabStatus::kLost;
  if (now != CameraState::kStreaming) return GrabStatus::kStopped;
  const GrabStatus g = DoGrab(timeout_ms, frame);
  if (lost_mark_.exchange(false, std::memory_order_acq_rel) || g == GrabStatus::kLost) {
    SetState(CameraState::kLost);
    return GrabStatus::kLost;
  }
  return g;
}

Status Camera::Stop() {
  if (Status s = Require("Stop", {CameraState::kStreaming, CameraState::kLost}); !s) return s;
  if (state() == CameraState::kLost) return Status::Ok();
  return Finish(DoStop(), CameraState::kStopped, CameraState::kStopped);
}

void Camera::Close() {
  if (state() == CameraState::kClosed) return;
  DoClose();
  lost_mark_ = false;
  SetState(CameraState::kClosed);
}

Status Camera::Reopen() {
  if (Status s = Require("Reopen", {CameraState::kLost}); !s) return s;
  if (!configured_once_)
    return Status::Error(name_ + ": Reopen before any Configure (no settings to restore)");
  lost_mark_ = false;
  Status s = DoReopen(last_settings_);
  return Finish(std::move(s), CameraState::kConfigured, CameraState::kLost);
}

Status Camera::Trigger() {
  if (Status s = Require("Trigger", {CameraState::kStreaming}); !s) return s;
  // No state change: Grab may be running on the acquisition thread and marking the camera lost.
  return DoTrigger();
}

Status Camera::DoReopen(const CameraSettings&) {
  return Status::Error(name_ + ": cannot be reopened");
}

Status Camera::DoTrigger() { return Status::Error(name_ + ": has no software trigger"); }

}  // namespace yubi
