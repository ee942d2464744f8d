#include "model/paper_markers.h"

namespace yubi {
namespace {

constexpr const char* kLabels[kNumJoints] = {"J1", "J2", "J3", "J4", "J5", "J6", "J7", "J8", "J9"};
constexpr const char* kDescriptions[kNumJoints] = {
    "J1 (index tip)", "J2 (index DIP)", "J3 (index PIP)", "J4 (index MP)", "J5 (thumb CM)",
    "J6 (wrist)",     "J7 (thumb MP)",  "J8 (thumb IP)",  "J9 (thumb tip)"};

}  // namespace

int JointIndex(std::string_view label) {
  if (label.size() != 2 || label[0] != 'J' || label[1] < '1' || label[1] > '9') return -1;
  return label[1] - '1';
}

const char* JointLabel(int index) {
  return index >= 0 && index < kNumJoints ? kLabels[index] : "?";
}

const char* JointDescription(int index) {
  return index >= 0 && index < kNumJoints ? kDescriptions[index] : "?";
}

LabelledMarkers ToLabelled(const MarkerFrame& frame) {
  LabelledMarkers out;
  for (const MarkerPoint& p : frame.points) {
    const int j = JointIndex(p.label);
    if (j < 0 || out.Has(j)) continue;
    out.Set(j, p.position);
  }
  return out;
}

}  // namespace yubi
