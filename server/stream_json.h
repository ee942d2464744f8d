#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <string>

#include "capture/frame_sync.h"
#include "model/features.h"
#include "model/joints.h"
#include "server/frame_source.h"
#include "server/recorder.h"
#include "tracking/markers_csv.h"

namespace yubi {

// The stream's messages (docs/protocol.md): `frame` (yubi.frame/2) and `status` (yubi.status/1).

struct FrameJsonOptions {
  AngleConvention angles = AngleConvention::kAtan2;  // of the fingertips' angles (the model's)
  bool model = false;  // the session has a model: `model` and `joints_missing` are given
};

// One tracked frame set as a `frame` message. Real-time path: written without a JSON library.
std::string FrameJson(const FrameSet& set, const MarkerFrame& markers, const HandJoints& hand,
                      int64_t latency_us, const FrameJsonOptions& options);

// A recording in progress, as the status shows it.
struct RecordingStatus {
  std::string dir;
  RecordingSummary summary;
  std::string error;  // why it stopped by itself ("" while it runs)
};

struct ServiceStatus {
  SourceStatus source;
  int64_t frames = 0;                   // frame sets published
  std::array<int64_t, 3> latency_us{};  // p50, p99, max over the last sets
  double fps = 0;                       // frame sets a second, lately
  std::string pub, ctl;                 // the endpoints
  std::optional<RecordingStatus> recording;
};

// The `status` message. Text from outside (camera names, errors) that is not UTF-8 is replaced.
std::string StatusJson(const ServiceStatus& status);

// The control reply to record-stop: the finished recording, counted from its files.
std::string RecordStopJson(const RecordingStatus& recording);

}  // namespace yubi
