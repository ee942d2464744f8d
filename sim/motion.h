#pragma once

#include <Eigen/Core>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "sim/hand.h"

namespace yubi {

// One marker of a scene: a sphere of `radius` mm. Labels: J1…J9 (hand), W1…W3 (wand), L1…L4
// (L-frame), S1… (stray reflective objects, never to be labelled as markers).
struct SceneMarker {
  std::string label;
  Eigen::Vector3d position;  // world, mm
  double radius = 2.5;
};

// What the cameras see at one instant: markers and the segments that may hide them.
struct Scene {
  std::vector<SceneMarker> markers;
  std::vector<Capsule> occluders;
};

enum class MotionKind { kGrasp, kIndexRotation, kFree, kStatic, kWand, kLFrame };
// "grasp", "index-rotation", "free", "static", "wand", "lframe"; throws InputError naming the
// valid ones for anything else.
MotionKind ParseMotion(const std::string& name);
std::string MotionName(MotionKind kind);
bool IsHandMotion(MotionKind kind);

// The capture volume (mm): a box centred above the floor, in which hands and wands move.
struct Volume {
  Eigen::Vector3d centre{0, 150, 0};
  Eigen::Vector3d half_size{250, 150, 250};
};

// The calibration props.
struct WandParams {
  std::vector<double> positions_mm = {0, 120, 300};  // along the wand: unequal spacing
};
struct LFrameParams {
  // Marker centres in the L-frame's own frame, which defines the world: origin, +X arm, +Z arm.
  std::vector<Eigen::Vector3d> markers = {{0, 0, 0}, {150, 0, 0}, {400, 0, 0}, {0, 0, 250}};
};

// A smooth, seeded random signal in [-1, 1]: a sum of sinusoids of random low frequency and phase.
class SmoothSignal {
 public:
  SmoothSignal() = default;
  SmoothSignal(std::mt19937_64& rng, double min_hz, double max_hz, int terms = 4);
  double operator()(double t) const;

 private:
  std::vector<double> amp_, freq_, phase_;
  double norm_ = 1;
};

// A motion: a seeded, repeatable function of time (seconds).
class Motion {
 public:
  virtual ~Motion() = default;
  virtual Scene At(double t) const = 0;
  // The hand's pose at t for hand motions; nothing for props.
  virtual std::optional<HandPose> HandPoseAt(double t) const { return std::nullopt; }
  // The states a motion keeps to answer At() quickly (bounded, whatever t reaches).
  virtual size_t kept_states() const { return 0; }
};

struct MotionOptions {
  MotionKind kind = MotionKind::kFree;
  uint64_t seed = 1;
  HandParams hand;
  Volume volume;
  WandParams wand;
  LFrameParams lframe;
  int moving_strays = 0;  // stray reflective objects moving through the volume (labels S1…)
};

std::unique_ptr<Motion> MakeMotion(const MotionOptions& options);

}  // namespace yubi
