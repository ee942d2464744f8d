#pragma once

#include <Eigen/Core>
#include <map>
#include <string>
#include <vector>

#include "capture/recording.h"

namespace yubi {

// One tracked point of one frame, as a markers CSV holds it.
struct TrackedPoint {
  std::string label;  // a marker set's label, or "unlabeled"
  Eigen::Vector3d position = Eigen::Vector3d::Zero();
  int cameras = 0;
  bool filled = false;  // gap-filled, not measured
};

struct EvaluationOptions {
  double match_mm = 5;  // a point within this of a true marker is that marker
  // The true points that are markers: these labels (a marker set's); empty: every true point but
  // the stray objects (S…), the wand's (W1…) and the L-frame's (L1…), as ground truth names them.
  // A true point named S… that is not listed is a stray object either way.
  std::vector<std::string> markers;
};

// Scores tracked points against ground truth, frame by frame.
struct MarkerEvaluation {
  int64_t frames = 0;
  // 3-D error of points matched to true markers, mm.
  double rms_mm = 0, p95_mm = 0, max_mm = 0;
  int64_t matched = 0;
  // The same for markers reconstructed from every camera that sees them.
  double rms_all_views_mm = 0;
  int64_t matched_all_views = 0;
  // Markers seen by at least two cameras, and how many of those were reconstructed.
  int64_t visible2 = 0, reconstructed2 = 0;
  // Points matching no true marker nor stray object; frames with at least one.
  int64_t ghosts = 0, frames_with_ghost = 0;
  // Stray objects (S1…) reconstructed, and given a label (must be 0).
  int64_t strays_reconstructed = 0, strays_labelled = 0;
  // Labels (when the points have them): marker-frames with a measured point carrying the right /
  // a wrong / no label. A labelled point is matched to the marker of its own label first when that
  // one is within match_mm (two merged markers: the point is right for either).
  int64_t labelled_right = 0, labelled_wrong = 0, unlabelled = 0;
  int64_t longest_wrong_run = 0;  // frames in a row a marker carried a wrong label
  int64_t swaps = 0;              // times a marker's label changed to a wrong one
  // Frames from a marker reappearing (measured again) to carrying its right label again. A marker
  // that vanishes again (or the data ends) before that counts with the frames it was visible, and
  // in `unrecovered`.
  std::vector<int64_t> recovery_frames;
  int64_t unrecovered = 0;
  double recovery_max = 0;
  bool has_labels = false;

  double reconstructed_fraction() const {
    return visible2 ? double(reconstructed2) / visible2 : 1.0;
  }
  double ghost_free_fraction() const {
    return frames ? 1.0 - double(frames_with_ghost) / frames : 1.0;
  }
  double label_accuracy() const {
    const int64_t n = labelled_right + labelled_wrong + unlabelled;
    return n ? double(labelled_right) / n : 1.0;
  }
  std::string ToJson() const;
  std::string ToText() const;
};

// points[f] are frame f's tracked points, truth[f] its true markers (RecordingReader::ReadTruth).
MarkerEvaluation EvaluateMarkers(const std::vector<std::vector<TrackedPoint>>& points,
                                 const std::vector<std::vector<TruthRow>>& truth,
                                 const EvaluationOptions& options = {});

}  // namespace yubi
