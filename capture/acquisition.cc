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
  if (s) {
    std::lock_guard<std::mutex> lock(actual_mu_);
    actual_ = camera_->actual();
  }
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

CameraSettings AcquisitionThread::actual() const {
  std::lock_guard<std::mutex> lock(actual_mu_);
  return actual_;
}

CameraSettings AcquisitionThread::WithControl(double exposure_us, double gain_db) const {
  std::lock_guard<std::mutex> lock(actual_mu_);
  CameraSettings s = options_.settings;
  if (exposure_us > 0) s.exposure_us = exposure_us;
  if (gain_db >= 0) s.gain_db = gain_db;
  return s;
}

Status AcquisitionThread::Control(Command command, double exposure_us, double gain_db,
                                  int timeout_ms) {
  std::lock_guard<std::mutex> one(control_mu_);
  if (!running_) return Status::Error(name_ + ": the camera's thread is not running");
  if (command == Command::kSettings) {
    if (const std::string why = WithControl(exposure_us, gain_db).Check(); !why.empty())
      return Status::Error(name_ + ": " + why);
  }
  auto p = std::make_shared<Pending>();
  p->command = command;
  p->exposure_us = exposure_us;
  p->gain_db = gain_db;
  std::unique_lock<std::mutex> lock(pending_mu_);
  pending_ = p;
  has_pending_ = true;
  const bool answered = pending_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                                             [&] { return p->done || !running_; });
  if (!p->done) {
    // Not taken yet: it never will be. Taken: the camera's thread may still carry it out.
    const bool taken = pending_ != p;
    pending_.reset();
    has_pending_ = false;
    if (answered) return Status::Error(name_ + ": the camera's thread ended");
    return Status::Error(name_ + ": the camera did not answer within " +
                         std::to_string(timeout_ms) + " ms" +
                         (taken ? " (the change may still be made)" : ""));
  }
  return p->result;
}

void AcquisitionThread::RunControl() {
  std::shared_ptr<Pending> p;
  {
    std::lock_guard<std::mutex> lock(pending_mu_);
    p = std::move(pending_);
    has_pending_ = false;
  }
  if (!p) return;
  Status r;
  // Streams the camera from whatever state a stop, a refused Configure or a reopen left it in.
  const auto stream = [&] {
    Status st;
    if (camera_->state() == CameraState::kOpen) st = camera_->Configure(WithControl(0, -1));
    if (st &&
        (camera_->state() == CameraState::kConfigured || camera_->state() == CameraState::kStopped))
      st = camera_->Start();
    if (st && camera_->state() != CameraState::kStreaming)
      st = Status::Error(name_ + ": cannot stream while " + CameraStateName(camera_->state()));
    return st;
  };
  switch (p->command) {
    case Command::kStop:
      if (camera_->state() == CameraState::kStreaming) r = camera_->Stop();
      if (r) {
        paused_ = true;  // a lost camera, once back, is not started either
        fps_ = 0;        // (the rate window is not updated while stopped)
      }
      break;
    case Command::kStart:
      if (camera_->state() == CameraState::kLost) {
        paused_ = false;  // streams as soon as it is back
        break;
      }
      r = stream();
      if (r) paused_ = false;
      break;
    case Command::kSettings: {
      const CameraSettings s = WithControl(p->exposure_us, p->gain_db);
      const bool streaming = camera_->state() == CameraState::kStreaming;
      if (streaming) r = camera_->Stop();
      if (r) r = camera_->Configure(s);
      if (r) {
        std::lock_guard<std::mutex> lock(actual_mu_);
        options_.settings = s;  // a camera reopened after a loss gets these too
        actual_ = camera_->actual();
      }
      // Streaming again as before, with the old settings if the new ones were refused.
      if (streaming && camera_->state() != CameraState::kStreaming) {
        const Status started = stream();
        if (r && !started) r = started;
      }
      break;
    }
  }
  state_ = static_cast<int>(camera_->state());
  if (!r) SetError(r.message);
  std::lock_guard<std::mutex> lock(pending_mu_);
  p->result = std::move(r);
  p->done = true;
  pending_cv_.notify_all();
}

void AcquisitionThread::Run() {
  Frame frame;
  int64_t window_start = MonotonicNs();
  uint64_t window_frames = 0;
  while (!stop_) {
    if (has_pending_) RunControl();
    // Stopped by a control request: idle until started (a lost camera is still got back).
    if (paused_ && camera_->state() != CameraState::kStreaming &&
        camera_->state() != CameraState::kLost) {
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
      continue;
    }
    if (camera_->state() == CameraState::kLost) {
      // Try to get the camera back, without spinning.
      std::this_thread::sleep_for(std::chrono::milliseconds(options_.reopen_interval_ms));
      if (stop_) break;
      Status s = camera_->Reopen();
      if (s && !paused_) s = camera_->Start();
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
        if (!camera_->end_error().empty()) {
          SetError(camera_->end_error());
          cut_short_ = true;
        }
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
  {
    std::lock_guard<std::mutex> lock(pending_mu_);
    running_ = false;
  }
  pending_cv_.notify_all();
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
  s.cut_short = cut_short_.load();
  return s;
}

}  // namespace yubi
