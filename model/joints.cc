#include "model/joints.h"

#include <algorithm>
#include <cmath>

namespace yubi {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;
constexpr const char* kFlexionNames[kNumFlexions] = {"index_mp", "index_pip", "index_dip",
                                                     "thumb_cm", "thumb_mp",  "thumb_ip"};
constexpr std::array<std::array<int, 3>, kNumFlexions> kFlexionMarkers = {{
    {5, 3, 2},  // J6-J4-J3
    {3, 2, 1},  // J4-J3-J2
    {2, 1, 0},  // J3-J2-J1
    {5, 4, 6},  // J6-J5-J7
    {4, 6, 7},  // J5-J7-J8
    {6, 7, 8},  // J7-J8-J9
}};

}  // namespace

const char* FlexionName(int i) { return i >= 0 && i < kNumFlexions ? kFlexionNames[i] : "?"; }

std::array<int, 3> FlexionMarkers(int i) { return kFlexionMarkers[static_cast<size_t>(i)]; }

double FlexionDeg(const LabelledMarkers& m, int i) {
  const auto& [a, b, c] = kFlexionMarkers[static_cast<size_t>(i)];
  if (!m.Has(a) || !m.Has(b) || !m.Has(c)) return std::numeric_limits<double>::quiet_NaN();
  const Eigen::Vector3d u = m.pos[b] - m.pos[a];
  const Eigen::Vector3d v = m.pos[c] - m.pos[b];
  if (!(u.norm() > 1e-9) || !(v.norm() > 1e-9)) return std::numeric_limits<double>::quiet_NaN();
  // atan2 of sine and cosine stays exact near 0 and 180, where acos of the cosine loses digits.
  return std::atan2(u.cross(v).norm(), u.dot(v)) * kDegPerRad;
}

void EstimateHandJoints(const RegressionModel* model, MarkerFrame* frame, HandJoints* out) {
  out->markers = LabelledMarkers();
  out->source.fill(PointSource::kMeasured);
  out->error_mm.fill(std::numeric_limits<double>::quiet_NaN());
  out->rms_error_mm = std::numeric_limits<double>::quiet_NaN();
  out->filled = 0;
  // The model sees only what the cameras measured this frame.
  LabelledMarkers measured;
  for (const MarkerPoint& p : frame->points) {
    const int j = JointIndex(p.label);
    if (j < 0 || p.filled || p.source != PointSource::kMeasured || measured.Has(j)) continue;
    measured.Set(j, p.position);
  }
  out->markers = measured;
  // The tracker's predictions count until the model has something better.
  for (const MarkerPoint& p : frame->points) {
    const int j = JointIndex(p.label);
    if (j < 0 || out->markers.Has(j) || !(p.filled || p.source != PointSource::kMeasured)) continue;
    out->markers.Set(j, p.position);
    out->source[static_cast<size_t>(j)] = PointSource::kPredicted;
  }
  if (model) {
    model->Apply(measured, &out->estimate);
  } else {
    out->estimate = JointEstimate();
    out->estimate.reason = "no model";
  }
  if (out->estimate.ok) {
    const std::bitset<kNumOutputJoints> frame_markers = FrameMarkerOutputs(model->frame);
    double sq = 0;
    int n = 0;
    for (int s = 0; s < kNumOutputJoints; ++s) {
      const int j = kOutputJoints[s] - 1;
      const Eigen::Vector3d& est = out->estimate.joints[static_cast<size_t>(s)];
      if (measured.Has(j)) {
        const double e = (est - measured.pos[j]).norm();
        out->error_mm[static_cast<size_t>(s)] = e;
        if (!frame_markers.test(s)) {
          sq += e * e;
          ++n;
        }
        continue;
      }
      // Hidden this frame: the model's estimate, replacing any prediction of the tracker.
      out->markers.Set(j, est);
      out->source[static_cast<size_t>(j)] = PointSource::kModel;
      ++out->filled;
      const std::string label = JointLabel(j);
      auto it = std::find_if(frame->points.begin(), frame->points.end(),
                             [&](const MarkerPoint& p) { return p.label == label; });
      if (it == frame->points.end()) it = frame->points.insert(frame->points.end(), MarkerPoint());
      it->label = label;
      it->position = est;
      it->residual_mm = std::numeric_limits<double>::quiet_NaN();
      it->cameras = 0;
      it->camera_mask = 0;
      it->filled = true;
      it->source = PointSource::kModel;
    }
    if (n > 0) out->rms_error_mm = std::sqrt(sq / n);
  }
  for (int i = 0; i < kNumFlexions; ++i)
    out->flexion_deg[static_cast<size_t>(i)] = FlexionDeg(out->markers, i);
}

}  // namespace yubi
