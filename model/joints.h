#pragma once

#include <Eigen/Core>
#include <array>
#include <bitset>
#include <limits>

#include "model/model.h"
#include "tracking/markers_csv.h"

namespace yubi {

// The finger joints' flexion (degrees), from the joint positions J1…J9: at a marker b between its
// chain neighbours a (toward the wrist) and c (toward the tip), the angle between the segment
// directions a→b and b→c, 0 when the two segments are in line and growing as the finger bends:
//   flexion = atan2(|u × v|, u · v),  u = b − a, v = c − b,  in [0, 180].
// Unsigned: a joint bent backwards (hyperextended) reads as a positive angle too. The markers sit
// on the back of the finger, so this is the angle of the marker chain, which follows the bones' to
// within a few degrees.
enum class Flexion { kIndexMp, kIndexPip, kIndexDip, kThumbCm, kThumbMp, kThumbIp };
inline constexpr int kNumFlexions = 6;
// "index_mp", "index_pip", "index_dip", "thumb_cm", "thumb_mp", "thumb_ip".
const char* FlexionName(int i);
// The markers (0-based: J1 is 0) a, b, c of flexion i: index MP J6-J4-J3, PIP J4-J3-J2, DIP
// J3-J2-J1; thumb CM J6-J5-J7, MP J5-J7-J8, IP J7-J8-J9.
std::array<int, 3> FlexionMarkers(int i);
// Flexion angle i of the markers; NaN when one of its three is missing or two coincide.
double FlexionDeg(const LabelledMarkers& m, int i);

// A frame's hand as streamed: every marker J1…J9 measured or, for a hidden joint marker, filled
// by the model; the finger flexion angles; and how far the model is from the joints it can be
// compared with.
struct HandJoints {
  LabelledMarkers markers;  // measured, or filled (source) — what the stream calls joints
  std::array<PointSource, kNumJoints> source{};
  JointEstimate estimate;  // the model's (estimate.ok false without a model or its inputs)
  // Per output joint (slot order J2, J3, J4, J5, J7, J8): |estimate − measured| (mm), NaN where
  // the joint is not measured or there is no estimate.
  std::array<double, kNumOutputJoints> error_mm;
  // RMS of error_mm over the joints that test the model: measured, and not defining the model's
  // frame (hand frame: J2, J3, J7, J8); NaN when none.
  double rms_error_mm = std::numeric_limits<double>::quiet_NaN();
  std::array<double, kNumFlexions> flexion_deg;  // NaN where a joint is missing
  int filled = 0;                                // markers filled by the model this frame

  HandJoints() {
    error_mm.fill(std::numeric_limits<double>::quiet_NaN());
    flexion_deg.fill(std::numeric_limits<double>::quiet_NaN());
  }
};

// Fills `out` for one frame. The model (nullptr: none) is applied to the frame's measured markers
// only; a joint marker (J2, J3, J4, J5, J7, J8) that is not measured this frame takes the
// model's estimate and is appended to frame->points as a filled point (source kModel), replacing
// the tracker's prediction of it if there is one. Real-time path.
void EstimateHandJoints(const RegressionModel* model, MarkerFrame* frame, HandJoints* out);

}  // namespace yubi
