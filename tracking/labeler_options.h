#pragma once

#include <string>

namespace yubi {

// The labeller's options (tracking/labeler.h, docs/formats.md), grouped by the part of the
// labeller that uses them. Each group checks its own fields; MarkerTrackerOptions::Check() names
// the group of the first bad field ("gate.min_mm must be …").

// Tracking gate (mm) around a label's constant-velocity prediction (track_prediction.h):
// sigmas times the RMS of the track's recent prediction errors, clamped to [min_mm, max_mm], plus
// growth_mm per frame the label has been missing.
struct TrackGateOptions {
  double min_mm = 2.0;
  double max_mm = 8.0;
  double sigmas = 6.0;
  double growth_mm = 1.5;
  std::string Check() const;
};

// How a missing label is predicted (track_prediction.h): up to coast_frames missing frames at
// constant velocity, then from its labelled neighbours, and after neighbour_frames not at all
// (lengths alone). With nothing measured for longer than coast_frames, the hand is found from
// scratch.
struct PredictionOptions {
  int coast_frames = 4;
  int neighbour_frames = 240;
  std::string Check() const;
};

// Finding a label again after a gap (track_prediction.h, labeler.cc step 3). The search gate
// around the position predicted from the label's neighbours is gate_mm + growth_mm per missing
// frame, up to max_mm; beyond it a label next to a measured neighbour may still be found by its
// lengths alone. A label missing for longer than coast_frames is first looked for within
// accept_radius_mm + accept_growth_mm per missing frame (at most accept_max_mm) of its
// prediction. Found there within immediate_mm, or pinned by two segment lengths that match their
// tracked lengths, it is named at once; otherwise it is named only when the next frame follows it
// (a reflection rarely lasts two frames), and until then the point stays unlabelled.
struct ReacquireOptions {
  double gate_mm = 8.0;
  double growth_mm = 0.25;
  double max_mm = 30.0;
  double accept_radius_mm = 3.0;
  double accept_growth_mm = 0.02;
  double accept_max_mm = 6.0;
  double immediate_mm = 1.5;
  std::string Check() const;
};

// The marker graph's constraints (marker_graph.h, segment_lengths.h): slack on the marker set's
// length ranges [min_mm, max_mm] (times the scale) and on its angle ranges.
struct GraphOptions {
  double range_margin_mm = 1.0;
  double angle_margin_deg = 3.0;
  std::string Check() const;
};

// Segment-length tracking (segment_lengths.h). A segment may differ from its tracked length
// (followed with its rate of change) by sigmas times the RMS of its recent differences, clamped
// to [tolerance_min_mm, tolerance_mm], plus growth_mm per frame since it was last measured
// (within the marker set's range). A label whose lengths mostly fail this is taken back and
// searched again, together with the labels on points within swap_radius_mm of its point (a swap
// happens between markers that pass close to each other). For probation_frames frames after a
// label is found again, its segments keep the lengths tracked before its gap (it is checked
// against them, they do not follow it). While a labelled point is within close_mm of another
// labelled point, the tracked lengths of its segments are not updated (the two may have swapped
// unnoticed).
struct SegmentLengthOptions {
  double tolerance_min_mm = 0.8;
  double tolerance_mm = 2.0;
  double sigmas = 5.0;
  double growth_mm = 0.1;
  int probation_frames = 12;
  double swap_radius_mm = 15.0;
  double close_mm = 8.0;
  std::string Check() const;
};

// The branch-and-bound label search's costs (label_search.h): a length off by one sd (or half its
// tolerance) costs 1, a point at the edge of a prediction gate 9. missing_cost: leaving a label
// out in the first labelling (at most init_max_missing of them); ambiguity_margin: how much worse
// a rival assignment may be and still dispute a label; budget: the most distance checks per
// search (bounds the time with many points; a search that runs out decides nothing).
// reacquire_missing_cost: leaving a label out while tracking. High, so that any assignment that
// fits (gates, lengths, angles) and names more labels wins. Otherwise a hidden fingertip's label
// could take its neighbour's point and leave the neighbour out more cheaply than naming both; a
// reflection that fits is kept out by the confirmation. The first labelling names only the labels
// no rival assignment disputes, and only when there are at least init_min_labels; the rest are
// then found while tracking.
struct LabelSearchOptions {
  double missing_cost = 12.0;
  double ambiguity_margin = 4.0;
  double reacquire_missing_cost = 50.0;
  int init_max_missing = 2;
  int init_min_labels = 5;
  int budget = 2000000;
  std::string Check() const;
};

// Following unlabelled points (loose_points.h) and judging rivals by rigidity. Where the lengths
// leave a search's rivals too close to choose, the distances of the disputed points to their
// labelled neighbours decide, over the frames each point has been followed unlabelled (nearest to
// where it was heading, within follow_radius_mm, both ways): a marker keeps its distances to its
// segment neighbours nearly constant as the hand moves, where a marker of the other finger or a
// reflection does not. An assignment wins when its own distances trend by less than z standard
// errors (from the noise of the tracked lengths) and every rival's by at least z and by at least
// ratio times as much, with at least `samples` earlier frames behind each. And a point whose
// distance to a label's neighbour trends by z standard errors and by at least drift_mm per frame
// is not given that label (12 mm/s at 120 Hz: far more than a segment between two markers of one
// finger changes).
struct RigidityOptions {
  double follow_radius_mm = 3.0;
  double drift_mm = 0.1;
  double z = 5.0;
  double ratio = 3.0;
  int samples = 2;
  std::string Check() const;
};

// Gap filling: when enabled, missing labels are reported at their predicted position (flagged
// filled) for up to max_frames frames.
struct GapFillOptions {
  bool enabled = false;
  int max_frames = 12;
  std::string Check() const;
};

struct MarkerTrackerOptions {
  TrackGateOptions gate;
  PredictionOptions predict;
  ReacquireOptions reacquire;
  GraphOptions graph;
  SegmentLengthOptions lengths;
  LabelSearchOptions search;
  RigidityOptions rigidity;
  GapFillOptions fill;

  std::string Check() const;  // names the first bad field with its group ("gate.min_mm …"), or ""
};

}  // namespace yubi
