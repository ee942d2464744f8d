#include "capture/testing/scripted_camera.h"

#include <algorithm>
#include <chrono>

namespace yubi {

ScriptedStep ScriptedStep::FrameAt(uint64_t id, int64_t arrival_ns, int64_t device_ns,
                                   uint8_t fill) {
  ScriptedStep s;
  s.frame_id = id;
  s.arrival_ns = arrival_ns;
  s.device_timestamp_ns = device_ns;
  s.fill = fill;
  return s;
}

ScriptedStep ScriptedStep::Sized(uint64_t id, int64_t arrival_ns, int width, int height) {
  ScriptedStep s = FrameAt(id, arrival_ns);
  s.width = width;
  s.height = height;
  return s;
}

ScriptedStep ScriptedStep::Lost(int reopen_failures) {
  ScriptedStep s;
  s.kind = Kind::kLost;
  s.reopen_failures = reopen_failures;
  return s;
}

ScriptedCamera::ScriptedCamera(std::string name, std::vector<ScriptedStep> steps, int width,
                               int height)
    : Camera(std::move(name)),
      steps_(std::move(steps)),
      default_width_(width),
      default_height_(height) {}

ScriptedCamera::~ScriptedCamera() { Close(); }

void ScriptedCamera::Release(size_t n) {
  std::lock_guard<std::mutex> lock(mu_);
  released_ += n;
  cv_.notify_all();
}

void ScriptedCamera::ReleaseAll() {
  std::lock_guard<std::mutex> lock(mu_);
  released_ = steps_.size();
  cv_.notify_all();
}

bool ScriptedCamera::WaitHandled(size_t n, int guard_ms) {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, std::chrono::milliseconds(guard_ms),
                      [&] { return next_ >= n && waiting_; });
}

bool ScriptedCamera::WaitReopenAttempts(int n, int guard_ms) {
  std::unique_lock<std::mutex> lock(mu_);
  return cv_.wait_for(lock, std::chrono::milliseconds(guard_ms),
                      [&] { return reopen_attempts_ >= n; });
}

void ScriptedCamera::Unplug() {
  std::lock_guard<std::mutex> lock(mu_);
  unplugged_ = true;
  cv_.notify_all();
}

void ScriptedCamera::Replug() {
  std::lock_guard<std::mutex> lock(mu_);
  unplugged_ = false;
  away_ = 0;
}

size_t ScriptedCamera::delivered() const {
  std::lock_guard<std::mutex> lock(mu_);
  return next_;
}

int ScriptedCamera::reopen_attempts() const {
  std::lock_guard<std::mutex> lock(mu_);
  return reopen_attempts_;
}

int ScriptedCamera::triggers() const {
  std::lock_guard<std::mutex> lock(mu_);
  return triggers_;
}

uint64_t ScriptedCamera::idle_timeouts() const {
  std::lock_guard<std::mutex> lock(mu_);
  return idle_timeouts_;
}

Status ScriptedCamera::DoOpen() {
  std::lock_guard<std::mutex> lock(mu_);
  if (unplugged_) return Status::Error(name_ + ": not there (unplugged)");
  return Status::Ok();
}

Status ScriptedCamera::DoConfigure(const CameraSettings& settings) {
  if (settings.width < 0 || settings.height < 0)
    return Status::Error(name_ + ": width and height must be >= 0");
  if (settings.format != PixelFormat::kMono8)
    return Status::Error(name_ + ": delivers Mono8 only, not " +
                         std::string(PixelFormatName(settings.format)));
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (unplugged_) {
      MarkLost();
      return Status::Error(name_ + ": gone while configuring");
    }
  }
  actual_ = settings;
  actual_.width = settings.width > 0 ? settings.width : default_width_;
  actual_.height = settings.height > 0 ? settings.height : default_height_;
  return Status::Ok();
}

Status ScriptedCamera::DoStart() {
  std::lock_guard<std::mutex> lock(mu_);
  if (unplugged_) {
    MarkLost();
    return Status::Error(name_ + ": gone");
  }
  return Status::Ok();
}

GrabStatus ScriptedCamera::DoGrab(int timeout_ms, Frame* frame) {
  std::unique_lock<std::mutex> lock(mu_);
  if (unplugged_) return GrabStatus::kLost;
  waiting_ = true;
  cv_.notify_all();  // WaitHandled: the previous step has been handled by now
  const auto ready = [&] { return unplugged_ || (next_ < released_ && next_ < steps_.size()); };
  if (timeout_ms < 0) {
    cv_.wait(lock, ready);
  } else if (!cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), ready)) {
    waiting_ = false;
    ++idle_timeouts_;
    return GrabStatus::kTimeout;
  }
  waiting_ = false;
  if (unplugged_) return GrabStatus::kLost;
  const ScriptedStep& s = steps_[next_++];
  switch (s.kind) {
    case ScriptedStep::Kind::kTimeout:
      return GrabStatus::kTimeout;
    case ScriptedStep::Kind::kIncomplete:
      return GrabStatus::kIncomplete;
    case ScriptedStep::Kind::kEnd:
      return GrabStatus::kEnd;
    case ScriptedStep::Kind::kLost:
      away_ = s.reopen_failures;
      return GrabStatus::kLost;
    case ScriptedStep::Kind::kFrame:
      break;
  }
  const int w = s.width > 0 ? s.width : actual_.width;
  const int h = s.height > 0 ? s.height : actual_.height;
  pixels_.assign(static_cast<size_t>(w) * h, s.fill);
  frame->camera = index_;
  frame->frame_id = s.frame_id;
  frame->device_timestamp_ns = s.device_timestamp_ns;
  frame->arrival_ns = s.arrival_ns;
  frame->width = w;
  frame->height = h;
  frame->stride = w;
  frame->pixels = pixels_.data();
  frame->observations = nullptr;
  return GrabStatus::kFrame;
}

Status ScriptedCamera::DoStop() { return Status::Ok(); }

void ScriptedCamera::DoClose() { pixels_.clear(); }

Status ScriptedCamera::DoReopen(const CameraSettings& settings) {
  std::lock_guard<std::mutex> lock(mu_);
  ++reopen_attempts_;
  cv_.notify_all();
  if (unplugged_ || away_ > 0) {
    if (away_ > 0) --away_;
    return Status::Error(name_ + ": not there (unplugged)");
  }
  return Status::Ok();
}

Status ScriptedCamera::DoTrigger() {
  std::lock_guard<std::mutex> lock(mu_);
  ++triggers_;
  return Status::Ok();
}

}  // namespace yubi
