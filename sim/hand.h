#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <string>
#include <vector>

#include "util/yaml.h"

namespace yubi {

// The paper's nine markers, in this order: index 0 = J1 … index 8 = J9.
//   J1 index tip, J2 index DIP, J3 index PIP, J4 index MP, J5 thumb CM, J6 wrist, J7 thumb MP,
//   J8 thumb IP, J9 thumb tip.
constexpr int kHandMarkers = 9;
const std::array<std::string, kHandMarkers>& HandMarkerLabels();

// A capsule: the segment a–b thickened by `radius` (mm). Finger segments occlude markers.
struct Capsule {
  Eigen::Vector3d a, b;
  double radius = 0;
};

// One subject's hand (mm). Bone lengths are between joint centres; `skin_*` is the height of the
// skin surface above the joint centre on the back of the finger, where each marker sits (the
// marker's centre is another marker radius above that). Capsule radii are kept below the skin
// heights, so a marker is never inside its own finger.
struct HandParams {
  // Index finger.
  double index_metacarpal = 68.0;  // wrist centre → MP
  double index_proximal = 40.0;    // MP → PIP
  double index_middle = 23.0;      // PIP → DIP
  double index_distal = 19.0;      // DIP → fingertip
  // Thumb.
  Eigen::Vector3d thumb_cm_offset{22.0, -8.0, -20.0};  // CM joint in the hand frame
  double thumb_metacarpal = 45.0;                      // CM → MP
  double thumb_proximal = 31.0;                        // MP → IP
  double thumb_distal = 24.0;                          // IP → thumb tip
  // Skin heights over each joint J1…J9 (marker seat).
  std::array<double, kHandMarkers> skin = {7.0, 7.5, 9.0, 11.0, 12.0, 16.0, 10.0, 8.5, 7.5};
  double finger_thickness_scale = 1.0;  // scales capsule radii (and skin heights)
  double marker_radius = 2.5;           // 5 mm markers

  // Reads a subject (all keys optional, defaults above); names file, line and key of bad values.
  static HandParams FromYaml(const YamlNode& node);
};

// Joint limits in degrees, from adult ranges of motion.
struct JointLimits {
  double index_mp_flex[2] = {-20, 90};
  double index_mp_abd[2] = {-20, 20};
  double index_pip[2] = {0, 100};
  double index_dip[2] = {0, 70};
  double thumb_cm_flex[2] = {-20, 50};
  double thumb_cm_abd[2] = {0, 60};
  double thumb_mp[2] = {0, 60};
  double thumb_ip[2] = {-15, 80};
};
const JointLimits& DefaultJointLimits();

// DIP flexion follows PIP flexion in real fingers (DIP ≈ 2/3 PIP).
constexpr double kDipFromPip = 2.0 / 3.0;

// A hand pose: the wrist as a 6-DoF pose and the finger joint angles (degrees). The hand frame has
// its origin at the wrist joint centre, x toward the fingers, y out of the back of the hand, and
// z = x × y; the thumb is on the −z side. world_from_hand = identity puts the hand palm down,
// fingers along +X, in the world (Y up).
struct HandPose {
  Eigen::Isometry3d world_from_hand = Eigen::Isometry3d::Identity();
  double index_mp_flex = 10;
  double index_mp_abd = 0;
  double index_pip = 15;
  double thumb_cm_flex = 10;
  double thumb_cm_abd = 35;
  double thumb_mp = 15;
  double thumb_ip = 10;

  double index_dip() const { return kDipFromPip * index_pip; }
  // True when every angle is within the limits.
  bool WithinLimits(const JointLimits& limits = DefaultJointLimits()) const;
};

// The pose's finger joint angles (not the wrist), for code that treats them alike.
inline constexpr double HandPose::*kFingerJoints[] = {
    &HandPose::index_mp_flex, &HandPose::index_mp_abd, &HandPose::index_pip,
    &HandPose::thumb_cm_flex, &HandPose::thumb_cm_abd, &HandPose::thumb_mp,
    &HandPose::thumb_ip};

// The hand computed from params and pose, in the world frame.
struct HandState {
  std::array<Eigen::Vector3d, kHandMarkers> joints;   // joint centres (J1, J9: fingertip ends)
  std::array<Eigen::Vector3d, kHandMarkers> markers;  // marker centres on the skin
  std::vector<Capsule> capsules;                      // finger and palm segments
};

HandState ComputeHand(const HandParams& params, const HandPose& pose);

// Distance between segments p0–p1 and q0–q1.
double SegmentSegmentDistance(const Eigen::Vector3d& p0, const Eigen::Vector3d& p1,
                              const Eigen::Vector3d& q0, const Eigen::Vector3d& q1);

// How deep the index finger and the thumb (their phalanges and markers) cut into each other, mm;
// zero or less when they are apart.
double FingerPenetration(const HandState& hand, double marker_radius);
// The hand of `pose` has its thumb and index finger apart (or just touching).
bool FingersApart(const HandParams& params, const HandPose& pose);

// Real fingers stop where they touch. Moves the finger angles in a straight line from `open`
// (fingers apart) toward `target` and returns the pose at the first contact on the way, or `target`
// when there is none. The wrist pose is the target's.
HandPose StopAtContact(const HandParams& params, const HandPose& open, const HandPose& target);

}  // namespace yubi
