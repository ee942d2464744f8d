#pragma once

#include <memory>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "capture/observation.h"
#include "tracking/labeler.h"
#include "tracking/markers_csv.h"
#include "tracking/reconstruction.h"

namespace yubi {

struct FrameTrackerOptions {
  ReconstructionOptions reconstruction;
  std::string marker_set_path;  // empty: points stay unlabelled
  MarkerTrackerOptions labelling;
};

// The part of the pipeline after detection, shared by the live service and `yubi track`:
// a frame set's 2-D observations → 3-D points → labelled markers. Keeps state from frame to frame
// (tracking), so frames must come in order. One per session; not thread-safe.
class FrameTracker {
 public:
  FrameTracker(const Rig& rig, FrameTrackerOptions options);
  ~FrameTracker();

  // observations[c]: camera c's blobs, nullptr when the camera is missing from the set.
  void Process(int64_t frame, int64_t timestamp_ns,
               const std::vector<const std::vector<Observation>*>& observations, MarkerFrame* out);
  const std::vector<Point3D>& points() const { return points_; }
  bool labelling() const { return labeler_ != nullptr; }

 private:
  Reconstructor reconstructor_;
  std::vector<Point3D> points_;
  std::unique_ptr<MarkerTracker> labeler_;
  LabelledFrame labelled_;
};

}  // namespace yubi
