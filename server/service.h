#pragma once

#include <atomic>
#include <memory>
#include <string>

#include "server/config.h"

namespace yubi {

// What a service has done so far (thread-safe snapshot).
struct ServiceStats {
  int64_t published = 0;         // frame sets published
  uint64_t incomplete_sets = 0;  // published with a camera missing
  uint64_t late = 0;             // camera results that came after their set had gone
  int64_t latency_p50_us = 0, latency_p99_us = 0, latency_max_us = 0;  // over the last 4096 sets
  uint64_t dropped_results = 0;  // camera results dropped because the pipeline was behind
  uint64_t camera_frames = 0;
  uint64_t dropped_sets = 0;  // whole frame sets dropped because the service was behind
};

struct ServiceOptions {
  std::string source;                    // a recording to replay instead of the config's cameras
  bool source_paced = true;              // replay at the recording's pace
  bool source_allow_incomplete = false;  // replay a recording whose writer did not finish
  bool source_from_blobs = false;  // replay its 2-D observations (also when its video lacks frames)
  // Detect on its marker regions (also when its video lacks frames and it has regions).
  bool source_from_regions = false;
  int64_t frames = 0;       // stop after this many frame sets (0: run until shutdown)
  std::string pub, ctl;     // override the config's endpoints
  bool status_line = true;  // a live status line on a terminal
  std::string record_dir;   // start recording at once into this folder
  bool record_video = false;
  bool record_raw = false;     // raw video instead of FFV1
  int record_video_every = 0;  // keep every k-th frame in the video (0: from the encode budget)
  // Overload: how long a frame set may wait before it is dropped whole (CapturePipelineOptions);
  // <0: the pipeline's default, 0: never drop.
  int64_t max_lag_ns = -1;
  // The viewer (docs/viewer.md): HOST:PORT to serve it on ("": none); http_default: the address
  // is the command's default, so that one in use is warned about, not an error.
  std::string http;
  bool http_default = false;
  std::string http_root;   // the page's files
  std::string http_token;  // the access token ("": one is made when the address is not loopback)
  bool paused = false;     // a replay starts paused (control requests `step`, `resume`)
};

// The live service: a frame-set source (the cameras through detection and sync, or a recording
// replayed: server/frame_source.h) → reconstruction and labelling → model → the sinks (the ZeroMQ
// stream, the live recording: server/sinks.h).
// Topics `frame` and `status` on the PUB endpoint, control requests on the REP endpoint
// (docs/protocol.md). Run() blocks until `shutdown`, SIGINT/SIGTERM, the frame limit, or the end
// of a replayed recording; it finalises any recording in progress.
class Service {
 public:
  Service(Config config, ServiceOptions options);
  ~Service();

  // Throws InputError for a bad setup (an endpoint in use, a non-loopback bind without CURVE keys,
  // no camera that starts). Returns the process exit code.
  int Run();
  // Asks a running service to stop (thread- and signal-safe).
  void RequestStop();
  ServiceStats stats() const;
  // The reply the control socket sends to one single-frame request of any bytes (docs/protocol.md),
  // with the request's effects (record-start makes the recording it names).
  std::string AnswerControl(const std::string& request);

  struct Impl;

 private:
  std::unique_ptr<Impl> impl_;
};

// Installs SIGINT/SIGTERM handlers that stop the service.
void StopServiceOnSignals(Service* service);

}  // namespace yubi
