#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/acquisition.h"
#include "capture/frame_sync.h"
#include "server/config.h"
#include "server/pipeline.h"

namespace yubi {

// What one camera's blob detection saw and turned away, summed since the source started.
using DetectionTotals = CapturePipeline::DetectionTotals;

// A source's counters (a snapshot; any thread).
struct SourceStatus {
  std::vector<CameraStats> cameras;        // [camera], in the order of rig()
  std::vector<DetectionTotals> detection;  // [camera]
  uint64_t incomplete_sets = 0;            // handed out with a camera missing
  uint64_t late = 0;                       // camera results that came after their set had gone
  uint64_t dropped_sets = 0;               // whole sets dropped because the consumer was behind
};

// Where a session's frame sets come from: its cameras (live, synthetic, or a recording's cameras
// replayed) through detection and frame-set sync today, remote camera nodes later. The service
// drives one source from its frame loop: Start, Poll until finished() or shutdown, Stop. Every
// set's cameras[c] belongs to rig().cameras[c].
class FrameSetSource {
 public:
  virtual ~FrameSetSource() = default;

  // Starts the cameras; returns one message per camera that failed (the others run).
  virtual std::vector<std::string> Start() = 0;
  virtual void Stop() = 0;
  // Waits up to timeout_ns for frame sets and appends those that are ready, in frame order.
  virtual void Poll(int64_t timeout_ns, std::vector<FrameSet>* out) = 0;
  // True once a finite source (a recording) has ended and everything was handed out.
  virtual bool finished() const = 0;
  virtual const Rig& rig() const = 0;
  virtual double fps() const = 0;
  virtual int cameras() const = 0;
  virtual SourceStatus status() const = 0;
};

struct FrameSetSourceOptions {
  // A recording to replay instead of the config's cameras: its cameras, rig and rate replace the
  // config's.
  std::string recording;
  bool paced = true;              // replay at the recording's pace
  bool allow_incomplete = false;  // replay a recording whose writer did not finish
  bool from_blobs = false;        // replay its 2-D observations (also when its video lacks frames)
  bool from_regions = false;      // detect on its marker regions (also when its video lacks frames)
  CapturePipelineOptions pipeline;  // detection and sync of the cameras
};

// The source a session runs on: the config's cameras, or the recording of options.recording
// replayed through the same detection and sync. Throws InputError for what cannot be made (a
// recording without a rig, a camera the config cannot make).
std::unique_ptr<FrameSetSource> OpenFrameSetSource(const Config& config,
                                                   const FrameSetSourceOptions& options);

}  // namespace yubi
