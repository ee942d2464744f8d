#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "server/config.h"
#include "server/frame_source.h"

namespace yubi {

// Camera nodes (docs/nodes.md): `yubi node` runs a session config's cameras with detection on one
// computer and publishes each of its frame sets' 2-D observations (server/node_wire.h) on a PUB
// socket; a session whose config lists `nodes` reads them with OpenNodeSource and assembles frame
// sets across nodes (and its own cameras) by frame id or by timestamp.

struct CameraNodeOptions {
  std::string name;    // as the node names itself in its messages (default: the config's file stem)
  std::string pub;     // overrides the config's server.pub
  std::string ctl;     // the node's control endpoint (overrides server.ctl; "": the config's, if it
                       // names one; none otherwise)
  int64_t frames = 0;  // stop after this many frame sets (0: until stopped)
  int record_video_every = 0;  // a recording's video keeps every k-th frame (0: from the budget)
  bool quiet = false;          // no status line
};

// A camera node: the config's cameras through detection, published on server.pub (a CURVE server
// with ZAP when the config has keys; refused beyond loopback without them).
class CameraNode {
 public:
  CameraNode(Config config, CameraNodeOptions options);
  ~CameraNode();
  // Throws InputError for a bad setup (the endpoint in use or beyond loopback without CURVE keys,
  // no camera that starts). Returns the exit code.
  int Run();
  void RequestStop() { stop_ = true; }

 private:
  Config config_;
  CameraNodeOptions options_;
  std::atomic<bool> stop_{false};
};

// CLOCK_MONOTONIC time of synthetic frame 0 shared by every process on clocks that agree: the start
// of the current UTC day on CLOCK_REALTIME, so that synthetic cameras on different nodes expose
// frame k together, as triggered cameras do.
int64_t SharedSyntheticEpochNs();
// Those cameras' frame k shows the world's frame k mod this: a minute of motion, again and again
// (the hand's motion is integrated from its start, so it is kept short).
int64_t SharedSyntheticWorldFrames(double fps);

// The frame-set source of a session with `nodes`: its own cameras (if any) and every node's,
// assembled by frame id or timestamp (the config's sync), in the order of rig(): the config's
// cameras first, then the rig's other cameras. Nodes that are silent, slow, lossy, speak another
// schema, send garbage or claim a camera another node has are reported in status().nodes; the
// others go on.
std::unique_ptr<FrameSetSource> OpenNodeSource(const Config& config,
                                               const FrameSetSourceOptions& options);

}  // namespace yubi
