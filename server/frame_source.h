#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <utility>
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
  // Camera nodes (server/node.h): one per configured node; cameras[c].node names c's node.
  struct Node {
    std::string name, endpoint;
    bool live = false;  // heard from within the sync's absent_after
    double silent_s = 0;
    uint64_t messages = 0, bytes = 0, lost_messages = 0, errors = 0, rejoins = 0;
    uint64_t clock_rejected = 0;  // camera results left out for the node's clock
    std::string last_error;
    std::vector<std::string> cameras;
    double fps = 0;              // frame messages a second, lately
    double node_latency_us = 0;  // on the node: last grab to send (median, lately)
    double clock_offset_us = 0;  // receive minus send clock (min over a second): offset + delay
    double clock_drift_ppm = 0;  // how fast that offset changes
    uint64_t clock_jumps = 0;
    bool clock_ok = true;
  };
  std::vector<Node> nodes;
  std::vector<std::string> camera_node;  // [camera]: its node's name, "" for this computer's
};

// A control request for one of a source's cameras (docs/protocol.md: camera-set, camera-start,
// camera-stop), carried out where the camera runs: on this computer's camera thread, or on its
// camera node.
struct CameraRequest {
  enum class Action { kSet, kStart, kStop } action = Action::kSet;
  std::string camera;
  double exposure_us = 0;  // kSet: > 0 to change it
  double gain_db = -1;     // kSet: >= 0 to change it
};

// The control request's name of an action ("camera-set", "camera-start", "camera-stop"), and the
// action of a name (false for any other).
const char* CameraRequestCommand(CameraRequest::Action action);
bool ParseCameraRequestCommand(std::string_view cmd, CameraRequest::Action* action);

// The answer: the camera's state and settings after the request, or why it was not carried out.
struct CameraReply {
  bool ok = false;
  std::string error;
  std::string node;                      // the camera's node, "" for this computer's
  std::string state;                     // closed, open, configured, streaming, stopped, lost
  double exposure_us = 0, gain_db = -1;  // as the device took them (0 / -1: not known)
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
  // Carries out a control request for one camera (any thread; it may wait for the camera's thread
  // or its node). A source whose cameras cannot be controlled (a recording) says so.
  virtual CameraReply ControlCamera(const CameraRequest& request) {
    CameraReply r;
    r.error = "camera '" + request.camera + "': the cameras of a replay cannot be controlled";
    return r;
  }
  // Camera nodes only: sends `make(node)`, a control request (JSON), to every node with a control
  // endpoint and returns each node's name and reply (JSON; an unreachable node's is an error
  // reply), in the config's order.
  virtual std::vector<std::pair<std::string, std::string>> AskNodes(
      const std::function<std::string(const std::string& node)>& make, int timeout_ms) {
    return {};
  }
};

struct FrameSetSourceOptions {
  // A recording to replay instead of the config's cameras: its cameras, rig and rate replace the
  // config's.
  std::string recording;
  bool paced = true;              // replay at the recording's pace
  bool allow_incomplete = false;  // replay a recording whose writer did not finish
  bool from_blobs = false;        // replay its 2-D observations (also when its video lacks frames)
  bool from_regions = false;      // detect on its marker regions (also when its video lacks frames)
  // Threads decoding each camera's images (FFV1 slices); 0: the cores left over when every camera
  // decodes on its own thread.
  int decode_threads = 0;
  CapturePipelineOptions pipeline;  // detection and sync of the cameras
  // Synthetic cameras' frame 0 (CLOCK_MONOTONIC), shared with other processes (camera nodes);
  // <0: a moment after Start.
  int64_t synthetic_epoch_ns = -1;
  int64_t synthetic_world_frames = 0;  // >0: synthetic frame k shows the world's k mod this
};

// The source a session runs on: the config's cameras, or the recording of options.recording
// replayed through the same detection and sync; with `nodes`, the nodes' cameras and the config's
// own (server/node.h). Throws InputError for what cannot be made (a
// recording without a rig, a camera the config cannot make).
std::unique_ptr<FrameSetSource> OpenFrameSetSource(const Config& config,
                                                   const FrameSetSourceOptions& options);

}  // namespace yubi
