#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "tracking/marker_set.h"
#include "tracking/markers_csv.h"

namespace yubi {

// A marker set learnt from a labelled capture of any marker layout (a glove, a finger set, the
// paper's nine markers): what the labeller needs to name the same markers in later captures.
//
// For every pair of the chosen labels the distance is followed over the frames where both were
// measured (a label twice in a frame, or filled, is left out). A pair whose distance keeps nearly
// constant is what tells markers apart: the segments are the tree that joins all markers through
// the most constant distances (a minimum spanning tree on the robust spread), and, beside it, as
// links, every other pair whose spread is at most link_sd_mm (a rigid cluster such as three
// markers on the back of the hand keeps all its distances). The tree gives the chains: rooted at
// its centre, each chain runs from a marker where the tree branches (or the root) out to an end
// (a fingertip), written end first. Per segment: nominal_mm the median, sd_mm the robust spread
// (1.4826 × the median absolute deviation, at least sd_floor_mm), [min_mm, max_mm] the lengths
// between the trim and 1 − trim quantiles, widened by margin_mm. Per pair of segments meeting at a
// marker: the angle's range seen (the same quantiles) widened by angle_margin_deg; an angle whose
// range then covers [0, 180] says nothing and is left out.
struct MarkerSetLearnOptions {
  std::string name;  // the set's name
  double marker_diameter_mm = 5;
  int min_samples = 50;            // frames a pair needs to be learnt
  double link_sd_mm = 2.0;         // links: pairs off the tree this constant
  double sd_floor_mm = 0.3;        // the least spread a segment is given
  double margin_mm = 2.0;          // widening of each length range
  double angle_margin_deg = 10.0;  // widening of each angle range
  double trim = 0.001;             // quantile left out at each end of a range
  double scale_tolerance = 0.03;   // scale_range = 1 ± this (the same hand or glove)

  bool IsValid(std::string* error) const;
};

struct MarkerSetLearnReport {
  int64_t frames = 0;  // frames of the capture
  struct Marker {
    std::string label;
    int64_t frames = 0;  // frames where it was measured
  };
  std::vector<Marker> markers;
  struct Distance {
    std::string from, to;
    int64_t samples = 0;
    double median_mm = 0, sd_mm = 0, min_seen_mm = 0, max_seen_mm = 0;
    enum Kind { kChain, kLink } kind = kChain;
  };
  std::vector<Distance> segments;   // as in the set
  std::string ToText() const;       // a table: markers, segments, chains
  std::vector<std::string> chains;  // "name: a-b-c"
  int angles = 0;
};

// Learns a set for `labels` (in that order) from `frames`. Throws InputError when: fewer than two
// labels are asked for, a label is not usable or given twice, a label has no measured point in the
// capture (the message names it), or the markers cannot be joined (a marker never measured in
// min_samples frames together with another: named).
MarkerSet LearnMarkerSet(const std::vector<MarkerFrame>& frames,
                         const std::vector<std::string>& labels,
                         const MarkerSetLearnOptions& options = {},
                         MarkerSetLearnReport* report = nullptr);

}  // namespace yubi
