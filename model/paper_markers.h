#pragma once

#include <Eigen/Core>
#include <array>
#include <bitset>
#include <string_view>

#include "tracking/markers_csv.h"

namespace yubi {

// The paper's model is of its two-finger marker set (configs/markersets/two_finger.yaml): its
// features, its outputs and its hand frame are in terms of these nine markers. The labeller and
// the marker files know no marker by name; the model picks its markers out of labelled frames here.
//
// The paper's nine markers, J1..J9 (docs/formats.md): index 0 is J1, index 8 is J9.
inline constexpr int kNumJoints = 9;

// 0..8 for "J1".."J9", -1 for any other label ("unlabeled", other marker-set names).
int JointIndex(std::string_view label);
// "J1".."J9" for 0..8.
const char* JointLabel(int index);
// A readable name for messages: "J1 (index tip)".
const char* JointDescription(int index);

// The labelled markers of one frame in a fixed layout for the real-time path: pos[i] is J(i+1),
// meaningful only where valid[i] is set. World frame, mm.
struct LabelledMarkers {
  std::array<Eigen::Vector3d, kNumJoints> pos;
  std::bitset<kNumJoints> valid;

  LabelledMarkers() { pos.fill(Eigen::Vector3d::Zero()); }
  bool Has(int index) const { return valid.test(index); }
  void Set(int index, const Eigen::Vector3d& p) {
    pos[index] = p;
    valid.set(index);
  }
};

// Picks J1..J9 out of a frame; other labels are ignored. A label that appears twice (which the
// reader rejects, but a caller may build such a frame) keeps its first point.
LabelledMarkers ToLabelled(const MarkerFrame& frame);

}  // namespace yubi
