#pragma once

#include <string>
#include <vector>

#include "tracking/markers_csv.h"

namespace yubi {

// Marker files of yubi and of other systems, read into yubi's frames and written from them
// (docs/formats.md, "Marker files of other systems"): yubi's markers CSV (.csv), C3D (.c3d, Vicon,
// Qualisys, OptiTrack, NDI, BTS, …), OpenSim's TRC (.trc) and Qualisys QTM's TSV export (.tsv,
// read only). The format is chosen by the extension, in any case.
//
// In memory frames are numbered from 0 (yubi's recordings): C3D's, TRC's and TSV's first frame
// (1) is frame 0, so a C3D that `yubi track` wrote scores against its recording with `yubi eval`.
// Positions are millimetres whatever the file's unit. A C3D point whose residual is 0 (valid but
// not measured: interpolated or filled by the software that wrote it) reads as filled, source
// predicted — unless every valid point of the file has residual 0: such a writer (Vicon Nexus,
// many exporters) keeps no residuals, and its points read as measured, residual unknown. Written
// back, a recording none of whose points has a known residual gets residual 0 throughout, so that
// pair round-trips. A gap is no point.

// A file's frames with what the format says beside them.
struct MarkerRecording {
  std::vector<MarkerFrame> frames;
  double frame_rate = 0;            // Hz; 0: the file does not say (a markers CSV)
  std::vector<std::string> labels;  // the file's trajectories in order; empty for a markers CSV
  std::vector<std::string> descriptions;  // one per label where the file has them (C3D), or none
  std::string format;                     // "csv", "c3d", "trc" or "tsv"
};

struct MarkerReadOptions {
  bool allow_truncated = false;  // a C3D cut short reads its whole frames (C3dReadOptions)
};

// Reads any of the formats above. Throws InputError naming the file and the place (line, byte
// offset or parameter) on bad input, an unknown extension, or a file with no 3-D points.
MarkerRecording ReadMarkerRecording(const std::string& path, const MarkerReadOptions& options = {});
// The frames alone: what `yubi fit`, `yubi render` and `yubi eval` read.
std::vector<MarkerFrame> ReadMarkersFile(const std::string& path);

struct MarkerWriteReport {
  std::vector<std::string> labels;  // the trajectories written (C3D, TRC); empty for a CSV
  double frame_rate = 0;            // Hz, as written (C3D, TRC)
  int64_t frames = 0;               // rows / frames written
  int64_t points_left_out = 0;      // points without a trajectory (unlabelled, or a label twice)
};

// Writes .csv (yubi's markers CSV), .c3d or .trc by the extension of `path`. C3D and TRC hold one
// trajectory per label: `recording.labels` when given (with `recording.descriptions` in a C3D),
// else every label of the frames (TrajectoryLabels), without "unlabeled" points or a label's
// second point in a frame (counted as left out).
// The frame rate is `recording.frame_rate`, else estimated from the timestamps (snapped to a whole
// Hz when within a millionth of one); a C3D holds every frame number from the first to the last.
// C3D residuals: measured points keep theirs (unknown: the smallest non-zero, "measured", unless no
// point has one: then 0), filled points 0, cameras their 7-bit mask.
// Throws InputError naming the file on an unknown extension, a rate that cannot be found, or a
// label the format cannot hold (a comma in a CSV; spaces become '_' in a C3D).
MarkerWriteReport WriteMarkerRecording(const std::string& path, const MarkerRecording& recording);

// The frame rate the timestamps imply (frames per second from the first to the last), snapped as
// above; 0 when fewer than two frames or non-increasing timestamps make it unknown.
double EstimateFrameRate(const std::vector<MarkerFrame>& frames);

// The labels of trajectories in `frames` in natural order (runs of digits compare as numbers:
// J1…J9, then J10), "unlabeled" and empty labels left out.
std::vector<std::string> TrajectoryLabels(const std::vector<MarkerFrame>& frames);

}  // namespace yubi
