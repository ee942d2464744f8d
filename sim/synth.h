#pragma once

#include <string>

#include "capture/recording.h"
#include "sim/world.h"

namespace yubi {

struct SynthOptions {
  double seconds = 10;
  bool video = true;
  VideoCodec codec = VideoCodec::kFfv1;
  bool overwrite = false;
  int threads = 2;
  std::string marker_set = "two_finger";
};

struct SynthSummary {
  int64_t frames = 0;
  int64_t dropped = 0;       // camera frames dropped
  int64_t marker_views = 0;  // visible (marker, camera) pairs
};

// Writes a recording of the world (docs/formats.md, with ground_truth.csv) into `dir`. The
// session stays marked incomplete unless every frame was written. Throws InputError for an
// unusable output folder.
SynthSummary WriteSyntheticRecording(const SyntheticWorld& world, const std::string& dir,
                                     const SynthOptions& options);

}  // namespace yubi
