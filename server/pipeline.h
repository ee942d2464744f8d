#pragma once

#include <atomic>
#include <deque>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "capture/acquisition.h"
#include "capture/frame_sync.h"
#include "capture/recording.h"
#include "capture/result_queue.h"
#include "capture/set_gate.h"
#include "server/camera_images.h"
#include "server/cameras.h"
#include "server/config.h"

namespace yubi {

struct CapturePipelineOptions {
  bool keep_images = false;  // copy frames' images into their CameraResult (video recording)
  // With keep_images: copy only frames whose id is a multiple of this (0: none), as a recorder sets
  // it at run time; unset: every frame.
  std::shared_ptr<std::atomic<int>> image_every;
  // When set and above 0: the margin (px) of the marker regions every frame's detection extracts
  // into its CameraResult, as a recorder sets it at run time (0: none).
  std::shared_ptr<std::atomic<int>> region_margin;
  // When set: a downscaled copy of a camera's grey image at a low rate, while someone asks for that
  // camera's (the viewer); apart from the recorder's images.
  std::shared_ptr<CameraImageTap> camera_images;
  // Results per camera waiting for the consumer (~0.25 s at 240 Hz); a session that drops whole
  // sets (max_lag_ns) makes it hold max_lag_ns of frames and 16 more when that is longer.
  size_t queue_capacity = 64;
  int image_pool = 32;  // image buffers per camera when keep_images
  // Overload: a live session drops whole frame sets rather than fall behind. Poll then hands out
  // one set at a time; a set that has waited longer than this since its last camera frame is
  // dropped whole unless it is the newest (any sync), and a set is turned away before detection
  // while the consumer is this far behind (in frame periods: max_lag_ns × fps, frame-id sync).
  // 0: never (replays, and cameras that are not paced, deliver every set however slow the
  // consumer is; Poll hands out every set that is ready).
  int64_t max_lag_ns = 100000000;
};

// Cameras → detection on each camera's thread → frame-set sync, as docs/architecture.md draws it.
// The consumer (one thread) calls Poll() for frame sets. A camera that fails to start is reported
// and the others run.
class CapturePipeline {
 public:
  CapturePipeline(const Config& config, CameraSources sources, CapturePipelineOptions options);
  // (Start configures every camera first, then sets the synthetic cameras' common frame 0, then
  // starts them all.)
  ~CapturePipeline();

  // Starts every camera; returns the failures (empty: all started). Fails only if none started.
  std::vector<std::string> Start();
  void Stop();
  // Waits up to timeout_ns for results and returns the frame sets that are ready.
  void Poll(int64_t timeout_ns, std::vector<FrameSet>* out);
  // True once every camera of a finite source has ended and everything was handed out.
  bool finished() const;
  std::vector<CameraStats> stats() const;
  // A control request for the camera of that name (CameraRequest in server/frame_source.h, whose
  // fields these are): kStart, kStop or new exposure / gain, carried out on its thread. Returns
  // the camera's state and settings after it in `state`, `exposure_us`, `gain_db`, or why not.
  Status ControlCamera(const std::string& camera, AcquisitionThread::Command command,
                       double exposure_us, double gain_db, CameraState* state,
                       CameraSettings* actual);
  // What each camera's detection saw and turned away, summed since Start.
  struct DetectionTotals {
    int threshold = 0;  // the last frame's threshold, background and noise σ
    float background = 0, noise = 0;
    uint64_t rejected_area = 0, rejected_shape = 0, rejected_contrast = 0, rejected_mask = 0;
    uint64_t dropped_over_max = 0;  // blobs over max_blobs
    uint64_t run_limit_frames = 0;  // frames with more light than detection takes
  };
  std::vector<DetectionTotals> detection() const;
  // Whole frame sets dropped because the consumer was behind (before detection, or waiting too
  // long when polled), since Start.
  uint64_t dropped_sets() const;
  // The most camera results that ever waited for the consumer at once, and the most frame sets that
  // ever waited in the sync (both are bounded under any load).
  size_t peak_queued_results() const { return queue_.peak(); }
  size_t peak_pending_sets() const { return peak_pending_; }
  const FrameSync& sync() const { return sync_; }
  const Rig& rig() const { return rig_; }
  int cameras() const { return static_cast<int>(threads_.size()); }

 private:
  struct ImagePool {
    std::mutex mu;
    std::vector<std::shared_ptr<std::vector<uint8_t>>> buffers;
    // A buffer no one else holds, or nullptr when all are in use (the image is then not kept).
    std::shared_ptr<std::vector<uint8_t>> Take(size_t bytes);
  };

  Config config_;
  CameraSources sources_;
  Rig rig_;
  CapturePipelineOptions options_;
  ResultQueue queue_;
  FrameSync sync_;
  std::vector<std::unique_ptr<AcquisitionThread>> threads_;
  std::vector<bool> started_;
  struct DetectionCounters;  // [camera], updated on the camera threads
  std::vector<std::shared_ptr<DetectionCounters>> detection_;
  std::vector<std::unique_ptr<ImagePool>> pools_;
  std::vector<CameraResult> scratch_;
  bool flushed_ = false;
  // Overload (see CapturePipelineOptions::max_lag_ns).
  std::unique_ptr<SetGate> gate_;  // frame-id sync of live cameras only
  int64_t max_lag_ns_ = 0;         // 0: no dropping
  bool handed_out_ = false;        // the last Poll handed out sets, the newest being last_handed_
  int64_t last_handed_ = 0;
  std::vector<FrameSet> collected_;
  std::deque<FrameSet> ready_;  // sets out of the sync, waiting to be handed out
  std::atomic<uint64_t> stale_dropped_{0};
  size_t peak_pending_ = 0;
  // A finite source (a recording replayed): lanes that block, sets handed out in step.
  bool finite_ = false;
  std::vector<int64_t> last_popped_;  // [camera] the last frame id taken from its lane
  void PollFinite(int64_t timeout_ns, std::vector<FrameSet>* out);
};

// The sync options a config implies: as configured, or by frame id for synthetic and playback
// cameras and by arrival time for live ones.
FrameSyncOptions SyncOptionsFor(const Config& config);

}  // namespace yubi
