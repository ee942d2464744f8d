#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tracking/evaluation.h"
#include "tracking/marker_set.h"
#include "tracking/markers_csv.h"
#include "tracking/reconstruction.h"

namespace yubi {

// Marker labelling and tracking: gives the reconstructed points of each frame the names of a
// marker set (J1…J9 for the two-finger set) and keeps them from frame to frame.
//
// Per frame:
//   1. Match. Labels seen within coast_frames are predicted at constant velocity, labels missing
//      for longer from how their neighbours moved since (the frame of the neighbouring segment);
//      labels and points are matched by an optimal (Hungarian) assignment on the squared distance
//      to the prediction, within gates that follow each track's own prediction error.
//   2. Verify. Segment lengths and angles between labelled points are checked against the
//      lengths tracked so far (and the marker set's ranges). A label whose checks mostly fail (a
//      swap, a reflection taken for a marker) is taken back, with the labels on points close to it.
//   3. Search. Labels still without a point are searched for among the unlabelled points: a
//      branch-and-bound search over assignments of points to those labels that keeps every length
//      and angle to the labelled markers (and among the searched ones) in range, scored by the
//      length fit and the distance to the prediction. A label is placed only next to a placed
//      neighbour or within its own prediction gate.
//      Rivals the lengths cannot tell apart are decided, where they can be, by which of them keeps
//      its distances to the labelled neighbours over the last frames (the disputed points are
//      followed from frame to frame while unlabelled).
//   4. Start. With nothing tracked (the first frame, after losing the hand), the same search over
//      all labels and points, at each overall size in the marker set's scale range.
// Every search keeps its rival assignments within a margin of the best: a label they dispute is
// left missing for that frame rather than guessed. A label found again (step 3 or 4) that is not
// pinned down (by two tight lengths or a point right at its prediction) is reported only when the
// next frame follows it, so a reflection present for a single frame is never named; the first
// labelling stands only if the next frame follows all of it. Positions are reported only where
// measured, unless gap filling is enabled; filled positions are flagged.
//
// Units: mm, in the frame of the input points (world). Frame numbers should increase; a jump is a
// gap of that many frames (all predictions age accordingly); a repeated or lower number is taken
// as the next frame.

inline constexpr int kUnlabeled = -1;

enum class MarkerState : uint8_t {
  kMissing,   // no point this frame
  kMeasured,  // a point of this frame carries the label
  kFilled,    // no point; position predicted by the tracker (only with gap filling enabled)
};

struct LabelledMarker {
  MarkerState state = MarkerState::kMissing;
  int point = -1;  // index into the frame's points when measured, else -1
  Eigen::Vector3d position = Eigen::Vector3d::Zero();  // mm; meaningful when measured or filled
  // Frames since the label was last measured: 0 when measured, -1 when never (since a reset).
  int frames_missing = 0;
};

// The result of one frame.
struct LabelledFrame {
  int64_t frame = 0;
  std::vector<int> point_labels;        // [input point] → marker index, or kUnlabeled
  std::vector<LabelledMarker> markers;  // [marker index of the set]
  bool tracking = false;                // the hand is identified (some label is measured)
  int measured() const;
};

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

  bool IsValid(std::string* error) const;
};

// One per session, fed the frames in order from one thread (the reconstruction thread); not
// thread-safe. Reuses its buffers, so tracking allocates little once warmed up. Time per frame
// (one core, -O2): ~2 µs for nine markers and a few strays, ~13 µs with 200 points; a first
// labelling ~0.2 ms (11 points) to ~8 ms (200 points, bounded by search_budget).
class MarkerTracker {
 public:
  // Throws InputError when the marker set or the options are not valid.
  explicit MarkerTracker(MarkerSet set, MarkerTrackerOptions options = {});
  ~MarkerTracker();
  MarkerTracker(MarkerTracker&&) noexcept;
  MarkerTracker& operator=(MarkerTracker&&) noexcept;

  // Labels one frame's points. `out` is overwritten; out->point_labels has one entry per point.
  // Points with non-finite coordinates are never labelled.
  void Update(int64_t frame, const std::vector<Point3D>& points, LabelledFrame* out);
  void Update(int64_t frame, const std::vector<Eigen::Vector3d>& positions, LabelledFrame* out);

  // Forgets every track: the next frame is labelled from scratch.
  void Reset();

  const MarkerSet& marker_set() const;
  // The hand's overall size relative to the marker set, found when it was first labelled.
  double scale() const;

  struct Stats {
    int64_t frames = 0;
    int64_t initialisations = 0;     // times the whole hand was labelled from scratch
    int64_t repairs = 0;             // labels taken back because their segment lengths did not fit
    int64_t reacquisitions = 0;      // labels found again after being missing
    int64_t exhausted_searches = 0;  // searches stopped by search_budget
    int64_t rigid_decisions = 0;     // searches whose rivals were decided by kept distances
    int64_t length_checks = 0;       // work done by the searches (distance checks)
  };
  const Stats& stats() const;

  // Exchanges the tracks of two labels, as a wrong assignment would: for tests of swap repair.
  void SwapTracksForTesting(int marker_a, int marker_b);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// The frame's points with their labels (names, or "unlabeled"), followed by the filled positions,
// as EvaluateMarkers and the markers CSV take them.
std::vector<TrackedPoint> ToTrackedPoints(const LabelledFrame& frame,
                                          const std::vector<Point3D>& points, const MarkerSet& set);
void ToMarkerPoints(const LabelledFrame& frame, const std::vector<Point3D>& points,
                    const MarkerSet& set, std::vector<MarkerPoint>* out);

// Subject calibration: learns one person's segment lengths from a short range-of-motion capture.
// The capture is labelled with the nominal set (its scale range lets a smaller or larger hand be
// found); a segment's length is sampled in frames where both its markers have been measured for
// `min_run_frames` frames in a row. The result is the nominal set with, per segment: nominal_mm
// the median length; sd_mm the robust spread, but at least sd_floor_fraction of the nominal set's
// sd scaled to this hand (a short capture shows less of the spread than a session will); and
// [min_mm, max_mm] the range seen widened by margin_mm, joined with the nominal range scaled to
// this hand (a short capture may miss the ends of the range of motion). Its scale range is
// narrowed to 1 ± scale_tolerance. Offline; any thread.
struct SubjectCalibrationOptions {
  MarkerTrackerOptions tracker;
  int min_run_frames = 10;
  int min_samples = 30;  // per segment; fewer keeps the scaled nominal values
  double margin_mm = 2.0;
  double sd_floor_fraction = 1.0;
  double scale_tolerance = 0.03;
  std::string subject_name;  // written into the set's subject section
};

struct SubjectCalibrationReport {
  int64_t frames = 0;       // frames in the capture
  int64_t frames_used = 0;  // frames that gave at least one length
  double scale = 1;         // the hand's size relative to the nominal set (least squares)
  struct SegmentFit {
    std::string from, to;
    int64_t samples = 0;
    bool learnt = false;  // enough samples; else the scaled nominal values were kept
    double median_mm = 0, sd_mm = 0, min_seen_mm = 0, max_seen_mm = 0;
    double nominal_before_mm = 0;
  };
  std::vector<SegmentFit> segments;
  std::string ToText() const;
};

// frames[i] are the reconstructed points of frame i of the capture (in order). Throws InputError
// when no segment could be learnt (the hand was never labelled with confidence).
MarkerSet CalibrateSubject(const std::vector<std::vector<Point3D>>& frames,
                           const MarkerSet& nominal, const SubjectCalibrationOptions& options = {},
                           SubjectCalibrationReport* report = nullptr);

}  // namespace yubi
