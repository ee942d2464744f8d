#pragma once

#include <memory>

#include "capture/camera.h"
#include "capture/recording.h"
#include "server/config.h"
#include "sim/world.h"

namespace yubi {

// What the cameras of a session draw on besides their config.
struct CameraSources {
  std::shared_ptr<const SyntheticWorld> world;       // for synthetic cameras
  std::shared_ptr<const RecordingReader> recording;  // for playback cameras
  bool playback_paced = true;
  bool playback_loop = false;
  bool playback_from_blobs = false;    // replay the recorded 2-D observations, not the video
  bool playback_from_regions = false;  // detect on the recorded marker regions, not the video
  int playback_decode_threads = 1;     // threads decoding each playback camera's images
  // Frame 0 of every synthetic camera (see SyntheticCameraOptions), set once all are configured.
  std::shared_ptr<std::atomic<int64_t>> synthetic_epoch =
      std::make_shared<std::atomic<int64_t>>(-1);
  // A fixed CLOCK_MONOTONIC time of frame 0 (camera nodes: from the shared wall clock); <0: a
  // moment after Start.
  int64_t synthetic_epoch_ns = -1;
  int64_t synthetic_world_frames = 0;  // >0: the world's frames cycle (SyntheticCameraOptions)
  bool synthetic_paced = true;
  int synthetic_prerender = 0;
};

// Makes the camera a config names. Throws InputError for what cannot be made (a playback camera
// without a recording, a name the recording lacks).
std::unique_ptr<Camera> MakeCamera(const CameraConfig& config, const CameraSources& sources);

}  // namespace yubi
