#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "tracking/evaluation.h"
#include "tracking/labeler_options.h"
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
// A marker set with workspaces (MarkerSet::Workspace: where one person's fingertips can be, seen
// from the back of the hand) has the searches place a fingertip only inside its workspace and
// Verify take back one outside it (three times its radius for a label that follows its track),
// and the fingertip's lengths to the hand judged by their ranges alone (workspace.h).
//
// The parts, each in its own file: the marker graph with its length and angle constraints
// (marker_graph.h), track prediction and gates (track_prediction.h), the assignment solver
// (assignment.h), segment-length tracking and its noise estimate (segment_lengths.h), the
// branch-and-bound label search (label_search.h) and following unlabelled points
// (loose_points.h). Subject calibration is subject_calibration.h.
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

// One per session, fed the frames in order from one thread (the reconstruction thread); not
// thread-safe. Reuses its buffers, so tracking allocates little once warmed up. Time per frame
// (one core, -O2): ~2 µs for nine markers and a few strays, ~13 µs with 200 points; a first
// labelling ~0.2 ms (11 points) to ~8 ms (200 points, bounded by search.budget).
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
    int64_t exhausted_searches = 0;  // searches stopped by search.budget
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

}  // namespace yubi
