#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "calibration/wand.h"
#include "capture/frame_sync.h"
#include "capture/observation.h"
#include "capture/recording.h"
#include "tracking/blob_detector.h"
#include "tracking/reconstruction.h"
#include "tracking/recording_observations.h"

namespace yubi {

// What the calibration steps make of a recording's observations (tracking/recording_observations.h,
// kept out of calibration/, the lowest layer): the wand picked out of them, and reconstructed
// points for the L-frame.

// The wand in one frame set: the cameras (rig indices) whose blobs held it. `stats` (one per rig
// camera) accumulate what the finder saw.
WandSample FindWandInFrame(int64_t frame, const std::vector<const std::vector<Observation>*>& obs,
                           const Rig& rig, const WandGeometry& wand,
                           const WandFinderOptions& finder, std::vector<WandFinderStats>* stats);

struct WandCollection {
  std::vector<WandSample> samples;     // frames where two or more cameras found the wand
  std::vector<WandFinderStats> stats;  // per rig camera
  ObservationSource source = ObservationSource::kAuto;
  int64_t frames = 0;  // frame sets looked at
  // One line per camera that rarely found the wand, with the likely reason (empty: fine).
  std::vector<std::string> Problems(const Rig& rig, const WandGeometry& wand,
                                    const WandFinderOptions& finder) const;
};

// The wand samples of a wand-wave recording. `rig` supplies intrinsics (for undistortion) and the
// camera order of the samples.
WandCollection CollectWandSamples(const RecordingReader& rec, const Rig& rig,
                                  const WandGeometry& wand, const WandFinderOptions& finder,
                                  const RecordingObservationOptions& options);

// Reconstructed points of each used frame set (world of `rig`), for the ground step. The
// reconstruction's volume box is ignored (a wand-calibrated rig's world is camera 0's, not the
// floor's) and the static-reflection filter is off (an L-frame does not move).
std::vector<std::vector<Eigen::Vector3d>> ReconstructRecordingPoints(
    const RecordingReader& rec, const Rig& rig, ReconstructionOptions reconstruction,
    const RecordingObservationOptions& options, ObservationSource* used = nullptr);

}  // namespace yubi
