#include "tracking/frame_tracker.h"

#include "tracking/labeler.h"
#include "tracking/marker_set.h"

namespace yubi {

FrameTracker::FrameTracker(const Rig& rig, FrameTrackerOptions options)
    : reconstructor_(rig, options.reconstruction) {
  if (!options.marker_set_path.empty())
    labeler_ = std::make_unique<MarkerTracker>(MarkerSet::Load(options.marker_set_path),
                                               options.labelling);
}

FrameTracker::~FrameTracker() = default;

void FrameTracker::Process(int64_t frame, int64_t timestamp_ns,
                           const std::vector<const std::vector<Observation>*>& observations,
                           MarkerFrame* out) {
  reconstructor_.Reconstruct(observations, &points_);
  out->frame = frame;
  out->timestamp_ns = timestamp_ns;
  out->points.clear();
  const MarkerSet* set = labeler_ ? &labeler_->marker_set() : nullptr;
  if (labeler_) labeler_->Update(frame, points_, &labelled_);
  for (size_t i = 0; i < points_.size(); ++i) {
    const Point3D& p = points_[i];
    MarkerPoint m;
    const int label = labeler_ ? labelled_.point_labels[i] : kUnlabeled;
    m.label = label >= 0 ? set->markers[label].label : "unlabeled";
    m.position = p.position;
    m.residual_mm = p.residual_mm;
    m.cameras = p.cameras();
    m.camera_mask = p.camera_mask;
    out->points.push_back(m);
  }
  if (labeler_) {
    // Gap-filled markers (only when asked for) come last, flagged.
    for (size_t k = 0; k < labelled_.markers.size(); ++k) {
      const LabelledMarker& lm = labelled_.markers[k];
      if (lm.state != MarkerState::kFilled) continue;
      MarkerPoint m;
      m.label = set->markers[k].label;
      m.position = lm.position;
      m.filled = true;
      m.source = PointSource::kPredicted;
      out->points.push_back(m);
    }
  }
}

}  // namespace yubi
