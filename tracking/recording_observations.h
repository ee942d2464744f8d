#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/frame_sync.h"
#include "capture/observation.h"
#include "capture/recording.h"
#include "tracking/blob_detector.h"

namespace yubi {

// A recording's frame sets as 2-D observations, the one reader of them every offline step uses
// (yubi track, calibration, the subject's capture, masks): from blobs.csv, from blob detection on
// the videos, or from the ground truth's projections.
//
// - Cameras are matched by name: observations[c] belongs to rig camera c, whatever the recording's
//   camera order. A rig camera the recording lacks, or of another image size, is refused.
// - A camera's frame counts only where frames.csv says `ok`: a dropped row, or no row at all (a
//   recording cut by a crash), gives nullptr (the camera is absent from that set), as the live
//   replay of the same recording leaves it out. An ok frame without blobs gives an empty list.
// - A frame set's time is its earliest ok camera's (frames.csv timestamps), as the live sync has
//   it.

enum class ObservationSource {
  kAuto,     // blobs.csv if present, else the videos, else the ground truth
  kBlobs,    // the recorded 2-D observations
  kVideo,    // blob detection on the recorded images
  kTruth,    // synthetic recordings: the true markers projected through the recording's own rig
  kRegions,  // blob detection on the recorded marker regions (cam<N>.regions), with the background
             // and noise the live detection measured
};
const char* ObservationSourceName(ObservationSource s);

// What a replay (yubi track, yubi serve --source) reads: the videos, detected again with the
// session's detection, unless asked for the recorded observations (`from_blobs`) or the marker
// regions (`from_regions`), or the videos lack frames (no video, decimated, cut by a crash): then
// the marker regions (detected again) if the recording has them, else the observations. Throws
// InputError naming the recording when it has not what is asked for or needed.
ObservationSource ReplaySource(const RecordingReader& rec, bool from_blobs,
                               bool from_regions = false);

// How the cameras of one frame set are brought to one time.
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
  int64_t time_tolerance_ns = 1000000;    // kTolerance, and kInterpolate's fallback
  double match_px = 30;                   // kInterpolate: farthest a blob moves between frames
  int64_t max_gap_ns = 50000000;          // kInterpolate: no interpolation across a longer gap
  BlobDetectorOptions detector;           // for kVideo and kRegions
  int frame_step = 1;                     // use every n-th frame set
  int64_t max_frames = -1;                // stop after this many used frame sets (−1: all)
  double truth_noise_px = 0;              // kTruth: Gaussian noise added to the projections (px)
  uint64_t seed = 1;                      // for that noise
  int threads = 2;                        // decoding and detection
  std::string progress = "observations";  // what the progress line on a terminal says
};

// The time alignment a session's sync implies: frame_id → none, timestamp → within its tolerance,
// interpolate → interpolate (with its blob matching distance).
void SetTimeAlignmentFromSync(const FrameSyncOptions& sync, RecordingObservationOptions* options);

// Calls fn(frame, timestamp_ns, observations) for every used frame set, in order (see above for
// what observations[c] is). kTruth projects the true markers at each camera's own frame time
// (linearly between the truth's frames). Throws InputError naming the recording when a rig camera
// is not in it or the chosen source is missing. Returns the source used.
using RecordingFrameSetFn = std::function<void(
    int64_t frame, int64_t timestamp_ns, const std::vector<const std::vector<Observation>*>& obs)>;
ObservationSource ForEachRecordingFrameSet(const RecordingReader& rec, const Rig& rig,
                                           const RecordingObservationOptions& options,
                                           const RecordingFrameSetFn& fn);
// The same without the time.
using RecordingFrameFn =
    std::function<void(int64_t frame, const std::vector<const std::vector<Observation>*>& obs)>;
ObservationSource ForEachRecordingFrame(const RecordingReader& rec, const Rig& rig,
                                        const RecordingObservationOptions& options,
                                        const RecordingFrameFn& fn);

// The rig's cameras in the recording's camera order, checked against the recording's sizes.
// Throws InputError naming `rig_source` when a camera is missing or has another size.
Rig RigOfRecordingCameras(const Rig& rig, const SessionInfo& info, const std::string& rig_source);
// The rig of a recording's cameras: from the rig file `rig_path`, or (empty) the recording's own.
// Throws InputError when there is none, or a camera is missing or has another size.
Rig RigForRecording(const RecordingReader& rec, const std::string& rig_path);
// The recording's cameras by name and image size only, uncalibrated: for a reader of its
// observations that needs no geometry (a mask of static reflections).
Rig CamerasOfRecording(const SessionInfo& info);

}  // namespace yubi
