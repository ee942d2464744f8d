#pragma once

#include <atomic>
#include <condition_variable>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "capture/camera.h"
#include "capture/result_queue.h"

namespace yubi {

// Runs on the camera's thread for every good frame: turns pixels into a small result (detection
// plugs in here). It must not keep `frame` (its buffer is recycled) and must not block.
using FrameProcessor = std::function<void(const Frame& frame, CameraResult* result)>;

struct AcquisitionOptions {
  CameraSettings settings;
  int grab_timeout_ms = 200;     // a wait longer than this is a timeout (and a chance to stop)
  int reopen_interval_ms = 500;  // how often a lost camera is tried again
  // The image size the rig calibrates this camera at (0: any). A camera that delivers another size
  // is refused at Prepare, and any frame of another size is discarded (counted as wrong_size): the
  // calibration, the detection's mask and the recording all assume this size.
  int expected_width = 0;
  int expected_height = 0;
  // Whether to process a frame at all (whole-set admission under overload, SetGate): called with
  // the frame's id before the processor; a frame it turns away is not processed nor handed on, and
  // is counted as `shed`. Unset: every frame is processed.
  std::function<bool(uint64_t frame_id)> admit;

  std::string Check() const;  // names the first bad field, or "" (util/check.h)
};

// Counters of one camera thread (a snapshot).
struct CameraStats {
  std::string name;
  CameraState state = CameraState::kClosed;
  uint64_t frames = 0;      // good frames processed
  uint64_t dropped = 0;     // results dropped because the consumer was behind
  uint64_t incomplete = 0;  // damaged frames the camera delivered and we discarded
  uint64_t timeouts = 0;
  uint64_t lost = 0;        // times the camera was lost
  uint64_t wrong_size = 0;  // frames of another size than the calibrated one, discarded
  uint64_t shed = 0;        // frames not processed because their frame set was dropped (overload)
  double fps = 0;           // over the last second or so
  int64_t busy_ns = 0;      // time spent in the processor (total)
  std::string error;        // last error
  // A finite source (a replay) that ended before its end (a damaged recording): `error` says why.
  bool cut_short = false;
};

// One thread per camera: grab → process → hand on, never waiting for the consumer. A lost camera
// is reopened every reopen_interval_ms until it returns.
class AcquisitionThread {
 public:
  AcquisitionThread(std::unique_ptr<Camera> camera, FrameProcessor processor, ResultQueue* queue,
                    AcquisitionOptions options);
  ~AcquisitionThread();
  AcquisitionThread(const AcquisitionThread&) = delete;
  AcquisitionThread& operator=(const AcquisitionThread&) = delete;

  // Opens, configures and starts the camera, then the thread. A camera that fails to open is
  // reported (Status and stats().error) and no thread is started.
  Status Start();
  // Opens and configures the camera (Start does it when not done before), so that several cameras
  // can be made ready first and then started together.
  Status Prepare();
  // Stops the thread and the camera (joins).
  void Stop();
  // Software trigger, forwarded to the camera.
  Status Trigger();
  // Changes a running camera from another thread (the control requests): the camera's own thread
  // carries it out between two grabs, since a camera is driven from one thread only. kStop stops
  // the camera and the thread idles (the camera's state shows `stopped`) until kStart; kSettings
  // applies new exposure and gain (the other settings are the rig's and stay), stopping and
  // starting a streaming camera around Configure. Waits up to timeout_ms for the camera's thread.
  // Returns the camera's answer, or an error naming the camera when the thread does not run or
  // does not answer in time.
  enum class Command { kStart, kStop, kSettings };
  Status Control(Command command, double exposure_us = 0, double gain_db = -1,
                 int timeout_ms = 2000);
  // The settings in force (as the device took them after the last Configure).
  CameraSettings actual() const;
  // True while the thread runs (false after Stop, or after a finite source ended).
  bool running() const { return running_.load(); }
  bool ended() const { return ended_.load(); }
  CameraStats stats() const;
  const std::string& name() const { return name_; }

 private:
  void Run();
  void SetError(const std::string& e);
  Status Fail(Status s);
  // "" when (width, height) is what the rig calibrates, else why the frame cannot be used.
  std::string SizeMismatch(int width, int height) const;

  std::unique_ptr<Camera> camera_;
  std::string name_;
  FrameProcessor processor_;
  ResultQueue* queue_;
  AcquisitionOptions options_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> running_{false};
  std::atomic<bool> ended_{false};
  std::atomic<bool> cut_short_{false};

  std::atomic<int> state_{static_cast<int>(CameraState::kClosed)};
  std::atomic<uint64_t> frames_{0}, dropped_{0}, incomplete_{0}, timeouts_{0}, lost_{0},
      wrong_size_{0}, shed_{0};
  std::atomic<int64_t> busy_ns_{0};
  std::atomic<double> fps_{0};
  mutable std::mutex error_mu_;
  std::string error_;

  // A Control() request waiting for the camera's thread, and its answer.
  void RunControl();
  // The settings with a control request's exposure and gain (options_.settings, under actual_mu_).
  CameraSettings WithControl(double exposure_us, double gain_db) const;
  struct Pending {
    Command command = Command::kStart;
    double exposure_us = 0, gain_db = -1;
    bool done = false;
    Status result;
  };
  std::mutex control_mu_;  // one request at a time
  std::mutex pending_mu_;
  std::condition_variable pending_cv_;
  std::shared_ptr<Pending> pending_;  // under pending_mu_
  std::atomic<bool> has_pending_{false};
  bool paused_ = false;           // stopped by kStop (camera's thread only)
  mutable std::mutex actual_mu_;  // actual_, and options_.settings once the thread runs
  CameraSettings actual_;         // a copy of camera_->actual() after each Configure
};

}  // namespace yubi
