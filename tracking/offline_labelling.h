#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tracking/labeler.h"
#include "tracking/marker_set.h"
#include "tracking/markers_csv.h"

namespace yubi {

// Offline labelling of a whole capture (`yubi label`): every frame's measured points, whatever
// labels they carry, go through the labeller the live service runs (MarkerTracker), in frame
// order, and come out with the set's labels or "unlabeled". Filled points of the input (not
// measured) are left out. Where the input's points carry labels of the set, they are the answer
// the result is compared with (a labelled capture relabelled): per marker, how often it got its
// label, another one or none, the longest run of frames it was wrong, and how soon it was named
// again after a gap.
struct OfflineLabellingOptions {
  MarkerTrackerOptions tracker;
  // Label the capture backwards too: a point the forward pass left unlabelled takes the label the
  // backward pass gave it, when the forward pass gave that label to no point of the frame (a
  // marker named late, after a gap or before the first labelling settled, is named from the
  // other side). Where the passes disagree the forward one stands.
  bool both_ways = true;
};

struct OfflineLabellingReport {
  int64_t frames = 0;
  int64_t points = 0;             // measured points labelled or not
  int64_t points_unlabelled = 0;  // of those, left without a label
  int64_t named_backwards = 0;    // labels the backward pass gave that the forward one had not
  int64_t disagreements = 0;      // points the passes gave different labels (forward kept)
  // The input carried labels of the set: the figures below marked (compared) are filled.
  bool compared = false;
  struct Marker {
    std::string label;
    int64_t labelled = 0;  // frames the label was given to a point
    // (compared) frames the input has this marker, and of those: given its label, another label,
    // none. `given_elsewhere`: frames its label went to a point that is not this marker.
    int64_t present = 0, right = 0, wrong = 0, unlabelled = 0, given_elsewhere = 0;
    // (compared) the most frames in a row it was wrong (its point with another label, or its label
    // on another point); its reappearances (the first included), the most frames from one to its
    // right label, and those it was never named in before it went again (counted with the frames
    // it was there).
    int64_t longest_wrong_run = 0, reappearances = 0, recovery_max = 0, unrecovered = 0;
  };
  std::vector<Marker> markers;  // in the set's order
  int64_t others_labelled = 0;  // (compared) points of no marker of the set given a label

  // (compared) right / present over all markers; 1 when nothing was present.
  double accuracy() const;
  int64_t longest_wrong_run() const;
  int64_t recovery_max() const;
  // A table, one row per marker.
  std::string ToText() const;
};

// Labels `frames` (in order; a frame number that jumps is a gap). Throws InputError when the
// marker set or the options are not valid.
std::vector<MarkerFrame> LabelCapture(const std::vector<MarkerFrame>& frames, const MarkerSet& set,
                                      const OfflineLabellingOptions& options = {},
                                      OfflineLabellingReport* report = nullptr);

}  // namespace yubi
