#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "capture/acquisition.h"
#include "capture/frame_sync.h"
#include "capture/recording.h"
#include "capture/result_queue.h"
#include "server/cameras.h"
#include "server/config.h"

namespace yubi {

struct CapturePipelineOptions {
  bool keep_images = false;    // copy frames' images into their CameraResult (video recording)
  // With keep_images: copy only frames whose id is a multiple of this (0: none), as a recorder sets
  // it at run time; unset: every frame.
  std::shared_ptr<std::atomic<int>> image_every;
  size_t queue_capacity = 64;  // results per camera waiting for the consumer (~0.25 s at 240 Hz)
  int image_pool = 32;         // image buffers per camera when keep_images
};

// Cameras → detection on each camera's thread → frame-set sync, as docs/architecture.md draws it. The
// consumer (one thread) calls Poll() for frame sets. A camera that fails to start is reported and
// the others run.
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
  // What each camera's detection saw and turned away, summed since Start.
  struct DetectionTotals {
    int threshold = 0;          // the last frame's threshold, background and noise σ
    float background = 0, noise = 0;
    uint64_t rejected_area = 0, rejected_shape = 0, rejected_contrast = 0, rejected_mask = 0;
    uint64_t dropped_over_max = 0;  // blobs over max_blobs
    uint64_t run_limit_frames = 0;  // frames with more light than detection takes
  };
  std::vector<DetectionTotals> detection() const;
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
};

// The sync options a config implies: as configured, or by frame id for synthetic and playback
// cameras and by arrival time for live ones.
FrameSyncOptions SyncOptionsFor(const Config& config);

}  // namespace yubi
