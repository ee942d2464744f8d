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

namespace yubi {

// What the calibration steps need from recordings, kept out of calibration/ (the lowest layer):
// per-frame 2-D observations (blobs.csv, blob detection on the videos, or the ground truth's
// projections), the wand picked out of them, and reconstructed points for the L-frame.

enum class ObservationSource {
  kAuto,   // blobs.csv if present, else the videos, else the ground truth
  kBlobs,  // the recorded 2-D observations
  kVideo,  // blob detection on the recorded images
  kTruth,  // synthetic recordings: the true markers projected through the recording's own rig
};
const char* ObservationSourceName(ObservationSource s);

// How the cameras of one frame set are brought to one time. A frame set's time is its earliest
// camera's (frames.csv timestamps), as the live sync has it.
enum class TimeAlignment {
  kNone,         // the cameras of a frame set are taken as simultaneous (triggered rigs)
  kTolerance,    // a camera more than `time_tolerance_ns` after the set's time is left out
  kInterpolate,  // each camera's blobs are moved to the set's time, linearly from its previous
                 // frame (blobs matched by nearest neighbour; blobs without a partner left out);
                 // a camera without a usable previous frame is paired within the tolerance
};

struct RecordingObservationOptions {
  ObservationSource source = ObservationSource::kAuto;
  TimeAlignment time_alignment = TimeAlignment::kNone;
  int64_t time_tolerance_ns = 1000000;  // kTolerance, and kInterpolate's fallback
  double match_px = 30;                 // kInterpolate: farthest a blob moves between frames
  int64_t max_gap_ns = 50000000;        // kInterpolate: no interpolation across a longer gap
  BlobDetectorOptions detector;  // for kVideo
  int frame_step = 1;            // use every n-th frame set
  int64_t max_frames = -1;       // stop after this many used frame sets (−1: all)
  double truth_noise_px = 0;     // kTruth: Gaussian noise added to the projections (px)
  uint64_t seed = 1;             // for that noise
  int threads = 2;               // decoding and detection
};

// The time alignment a session's sync implies: frame_id → none, timestamp → within its tolerance,
// interpolate → interpolate (with its blob matching distance).
void SetTimeAlignmentFromSync(const FrameSyncOptions& sync, RecordingObservationOptions* options);

// Calls fn(frame, observations) for every used frame set, in order. observations[c] belongs to
// rig camera c (matched to the recording's cameras by name), nullptr when that camera dropped the
// frame (or was left out by the time alignment). kTruth projects the true markers at each camera's
// own frame time (linearly between the truth's frames). Throws InputError naming the recording when
// a rig camera is not in it or the chosen source is missing. Returns the source used.
using RecordingFrameFn =
    std::function<void(int64_t frame, const std::vector<const std::vector<Observation>*>& obs)>;
ObservationSource ForEachRecordingFrame(const RecordingReader& rec, const Rig& rig,
                                        const RecordingObservationOptions& options,
                                        const RecordingFrameFn& fn);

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

// The rig's cameras in the recording's camera order, checked against the recording's sizes.
// Throws InputError naming `rig_source` when a camera is missing or has another size.
Rig RigOfRecordingCameras(const Rig& rig, const SessionInfo& info, const std::string& rig_source);

}  // namespace yubi
