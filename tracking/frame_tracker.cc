#include "tracking/frame_tracker.h"

namespace yubi {

// Labelling joins here once the marker tracker is part of the library.
class MarkerTracker {};

FrameTracker::FrameTracker(const Rig& rig, FrameTrackerOptions options)
    : reconstructor_(rig, options.reconstruction) {}

FrameTracker::~FrameTracker() = default;

void FrameTracker::Process(int64_t frame, int64_t timestamp_ns,
                           const std::vector<const std::vector<Observation>*>& observations,
                           MarkerFrame* out) {
  reconstructor_.Reconstruct(observations, &points_);
  out->frame = frame;
  out->timestamp_ns = timestamp_ns;
  out->points.clear();
  for (const Point3D& p : points_) {
    MarkerPoint m;
    m.label = "unlabeled";
    m.position = p.position;
    m.residual_mm = p.residual_mm;
    m.cameras = p.cameras();
    out->points.push_back(m);
  }
}

}  // namespace yubi
