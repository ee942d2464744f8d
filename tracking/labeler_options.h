#pragma once

#include <string>

namespace yubi {

// The labeller's options (tracking/labeler.h, docs/formats.md).
struct MarkerTrackerOptions {
  // Tracking gate (mm) around a label's constant-velocity prediction: gate_sigmas times the RMS
  // of the track's recent prediction errors, clamped to [gate_min_mm, gate_max_mm], plus
  // gate_growth_mm per frame the label has been missing.
  double gate_min_mm = 2.0;
  double gate_max_mm = 8.0;
  double gate_sigmas = 6.0;
  double gate_growth_mm = 1.5;
  // Up to this many missing frames a label is still predicted at constant velocity; after that
  // from its neighbours. With nothing measured for longer, the hand is found from scratch.
  int coast_frames = 4;
  // Search gate (step 3, mm) around the position predicted from the label's neighbours: base +
  // growth per missing frame, up to max. Beyond it a label next to a measured neighbour may still
  // be found by its lengths alone.
  double reacquire_gate_mm = 8.0;
  double reacquire_growth_mm = 0.25;
  double reacquire_max_mm = 30.0;
  // A label missing for longer than coast_frames is first looked for within accept_radius_mm +
  // accept_growth_mm per missing frame (at most accept_max_mm) of its prediction. Found there
  // within immediate_mm, or pinned by two segment lengths that match their tracked lengths, it is
  // named at once; otherwise it is named only when the next frame follows it (a reflection rarely
  // lasts two frames), and until then the point stays unlabelled.
  double accept_radius_mm = 3.0;
  double accept_growth_mm = 0.02;
  double accept_max_mm = 6.0;
  double immediate_mm = 1.5;
  // After this many missing frames the neighbours no longer predict a label: lengths alone.
  int predict_frames = 240;
  // A segment may differ from its tracked length (followed with its rate of change) by
  // length_sigmas times the RMS of its recent differences, clamped to [length_tolerance_min_mm,
  // length_tolerance_mm], plus length_growth_mm per frame since it was last measured (within the
  // marker set's range). A label whose lengths mostly fail this is taken back and searched again.
  double length_tolerance_min_mm = 0.8;
  double length_tolerance_mm = 2.0;
  double length_sigmas = 5.0;
  double length_growth_mm = 0.1;
  double range_margin_mm = 1.0;  // slack on the marker set's [min_mm, max_mm] (times the scale)
  // For this many frames after a label is found again, its segments keep the lengths tracked
  // before its gap (it is checked against them, they do not follow it).
  int probation_frames = 12;
  // A label taken back for its lengths is searched again together with the labels on points this
  // close to its point (a swap happens between markers that pass close to each other).
  double swap_radius_mm = 15.0;
  // While a labelled point is this close to another labelled point, the tracked lengths of its
  // segments are not updated (the two may have swapped unnoticed).
  double close_mm = 8.0;
  double angle_margin_deg = 3.0;  // slack on the marker set's angle ranges
  // Search costs: a length off by one sd (or half its tolerance) costs 1, a point at the edge of a
  // prediction gate 9. missing_cost: leaving a label out in the first labelling (at most
  // init_max_missing of them); ambiguity_margin: how much worse a rival assignment may be and
  // still dispute a label; search_budget: the most distance checks per search (bounds the time
  // with many points; a search that runs out decides nothing).
  double missing_cost = 12.0;
  double ambiguity_margin = 4.0;
  // Leaving a label out while tracking: high, so that any assignment that fits (gates, lengths,
  // angles) and names more labels wins. Otherwise a hidden fingertip's label could take its
  // neighbour's point and leave the neighbour out more cheaply than naming both; a reflection
  // that fits is kept out by the confirmation.
  double reacquire_missing_cost = 50.0;
  int init_max_missing = 2;
  // The first labelling names only the labels no rival assignment disputes, and only when there
  // are at least this many; the rest are then found while tracking.
  int init_min_labels = 5;
  int search_budget = 2000000;
  // Where the lengths leave a search's rivals too close to choose, the distances of the disputed
  // points to their labelled neighbours decide, over the frames each point has been followed
  // unlabelled (nearest to where it was heading, within follow_radius_mm, both ways): a marker
  // keeps its distances to its segment neighbours nearly constant as the hand moves, where a marker
  // of the other finger or a reflection does not. An assignment wins when its own distances trend
  // by less than rigid_z standard errors (from the noise of the tracked lengths) and every rival's
  // by at least rigid_z and by at least rigid_ratio times as much, with at least rigid_samples
  // earlier frames behind each.
  // And a point whose distance to a label's neighbour trends by rigid_z standard errors and by at
  // least drift_mm per frame is not given that label (12 mm/s at 120 Hz: far more than a segment
  // between two markers of one finger changes).
  double follow_radius_mm = 3.0;
  double drift_mm = 0.1;
  double rigid_z = 5.0;
  double rigid_ratio = 3.0;
  int rigid_samples = 2;
  // Gap filling: report missing labels at their predicted position (flagged filled) for up to
  // fill_max_frames frames.
  bool fill_gaps = false;
  int fill_max_frames = 12;

  std::string Check() const;  // names the first bad field, or ""
};

}  // namespace yubi
