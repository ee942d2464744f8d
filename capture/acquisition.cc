#include "capture/acquisition.h"

#include <chrono>

#include "util/check.h"
#include "util/error.h"

namespace yubi {

std::string AcquisitionOptions::Check() const {
  std::string p = settings.Check();
  if (!p.empty()) return "settings: " + p;
  return check::First({check::Range("grab_timeout_ms", grab_timeout_ms, 1, 60000),
                       check::Range("reopen_interval_ms", reopen_interval_ms, 0, 3600000),
                       check::Range("expected_width", expected_width, 0, 65535),
                       check::Range("expected_height", expected_height, 0, 65535)});
}

AcquisitionThread::AcquisitionThread(std::unique_ptr<Camera> camera, FrameProcessor processor,
                                     ResultQueue* queue, AcquisitionOptions options)
    : camera_(std::move(camera)),
      name_(camera_->name()),
      processor_(std::move(processor)),
      queue_(queue),
      options_(std::move(options)) {
  if (const std::string p = options_.Check(); !p.empty())
    throw InputError(name_ + ": acquisition: " + p);
}

AcquisitionThread::~AcquisitionThread() { Stop(); }

void AcquisitionThread::SetError(const std::string& e) {
  std::lock_guard<std::mutex> lock(error_mu_);
  error_ = e;
}

// Records what failed and leaves the camera closed.
Status AcquisitionThread::Fail(Status s) {
  SetError(s.message);
  camera_->Close();
  state_ = static_cast<int>(camera_->state());
  return s;
}

std::string AcquisitionThread::SizeMismatch(int width, int height) const {
  if (options_.expected_width <= 0 || options_.expected_height <= 0) return "";
  if (width == options_.expected_width && height == options_.expected_height) return "";
  return name_ + ": delivers " + std::to_string(width) + "x" + std::to_string(height) +
         " but the rig calibrates it at " + std::to_string(options_.expected_width) + "x" +
         std::to_string(options_.expected_height) +
         " (set the camera's width and height in the config, or calibrate it at the size it "
         "delivers)";
}

Status AcquisitionThread::Prepare() {
  Status s = camera_->Open();
  if (s) s = camera_->Configure(options_.settings);
  if (s && camera_->actual().width > 0 && camera_->actual().height > 0) {
    const std::string why = SizeMismatch(camera_->actual().width, camera_->actual().height);
    if (!why.empty()) s = Status::Error(why);
  }
  state_ = static_cast<int>(camera_->state());
  return s ? s : Fail(std::move(s));
}

Status AcquisitionThread::Start() {
  if (running_) return Status::Error(name_ + ": already running");
  Status s = camera_->state() == CameraState::kConfigured ? Status::Ok() : Prepare();
  if (!s) return s;
  s = camera_->Start();
  state_ = static_cast<int>(camera_->state());
  if (!s) return Fail(std::move(s));
  stop_ = false;
  running_ = true;
  thread_ = std::thread([this] { Run(); });
  return Status::Ok();
}

void AcquisitionThread::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
  if (camera_->state() == CameraState::kStreaming) {
    if (const Status s = camera_->Stop(); !s) SetError(s.message);  // closed below all the same
  }
  if (camera_->state() != CameraState::kClosed) camera_->Close();
  state_ = static_cast<int>(camera_->state());
  running_ = false;
}

Status AcquisitionThread::Trigger() { return camera_->Trigger(); }

void AcquisitionThread::Run() {
  Frame frame;
  int64_t window_start = MonotonicNs();
  uint64_t window_frames = 0;
  while (!stop_) {
    if (camera_->state() == CameraState::kLost) {
      // Try to get the camera back, without spinning.
      std::this_thread::sleep_for(std::chrono::milliseconds(options_.reopen_interval_ms));
      if (stop_) break;
      Status s = camera_->Reopen();
      if (s) s = camera_->Start();
      if (!s) SetError(s.message);
      state_ = static_cast<int>(camera_->state());
      continue;
    }
    const GrabStatus g = camera_->Grab(options_.grab_timeout_ms, &frame);
    switch (g) {
      case GrabStatus::kFrame: {
        if (const std::string why = SizeMismatch(frame.width, frame.height); !why.empty()) {
          if (wrong_size_++ == 0) SetError(why);
          break;
        }
        if (options_.admit && !options_.admit(frame.frame_id)) {
          ++shed_;
          break;
        }
        CameraResult r;
        r.camera = camera_->index();
        r.frame_id = frame.frame_id;
        r.device_timestamp_ns = frame.device_timestamp_ns;
        r.arrival_ns = frame.arrival_ns;
        const int64_t t0 = MonotonicNs();
        if (processor_) processor_(frame, &r);
        r.camera = camera_->index();
        r.processed_ns = MonotonicNs();
        busy_ns_ += r.processed_ns - t0;
        if (!queue_->Push(std::move(r))) ++dropped_;
        ++frames_;
        ++window_frames;
        break;
      }
      case GrabStatus::kTimeout:
        ++timeouts_;
        break;
      case GrabStatus::kIncomplete:
        ++incomplete_;
        break;
      case GrabStatus::kLost:
        ++lost_;
        SetError(name_ + ": lost");
        break;
      case GrabStatus::kStopped:
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        break;
      case GrabStatus::kEnd:
        ended_ = true;
        stop_ = true;
        break;
    }
    state_ = static_cast<int>(camera_->state());
    const int64_t now = MonotonicNs();
    if (now - window_start >= 1000000000LL) {
      fps_ = window_frames * 1e9 / static_cast<double>(now - window_start);
      window_start = now;
      window_frames = 0;
    }
  }
  running_ = false;
}

CameraStats AcquisitionThread::stats() const {
  CameraStats s;
  s.name = name_;
  s.state = static_cast<CameraState>(state_.load());
  s.frames = frames_;
  s.dropped = dropped_;
  s.incomplete = incomplete_;
  s.timeouts = timeouts_;
  s.lost = lost_;
  s.wrong_size = wrong_size_;
  s.shed = shed_;
  s.fps = fps_;
  s.busy_ns = busy_ns_;
  std::lock_guard<std::mutex> lock(error_mu_);
  s.error = error_;
  return s;
}

}  // namespace yubi
