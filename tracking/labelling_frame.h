#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

namespace yubi {

// The labeller's state of the frame being labelled (tracking/labeler.h), which its parts (track
// prediction, following unlabelled points, the length checks) read: the frame's points and the
// labels given to them so far. Rebuilt every frame.
struct LabellingFrame {
  int64_t now = 0;                   // the frame number (increasing)
  std::vector<Eigen::Vector3d> pts;  // [point] mm
  std::vector<char> valid;           // [point] finite coordinates: may be labelled
  std::vector<int> point_label;      // [point] → label, or -1
  std::vector<int> label_point;      // [label] → point, or -1
  // [label] its point is held back: found again but not yet confirmed by the next frame (it does
  // not count as measured for the others).
  std::vector<char> held;

  // Points and labels without any label given.
  void Clear(int labels) {
    point_label.assign(pts.size(), -1);
    label_point.assign(labels, -1);
  }
  void Assign(int l, int p) {
    label_point[l] = p;
    point_label[p] = l;
  }
  void Unassign(int l) {
    if (label_point[l] >= 0) point_label[label_point[l]] = -1;
    label_point[l] = -1;
    held[l] = 0;
  }
  // Label l has a point that is not held back.
  bool Measured(int l) const { return label_point[l] >= 0 && !held[l]; }
};

}  // namespace yubi
