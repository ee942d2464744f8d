#pragma once

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <bitset>
#include <cstdint>
#include <string_view>

#include "model/paper_markers.h"
#include "tracking/markers_csv.h"

namespace yubi {

// The fingertip features of the paper (section 4, figure 4): for the index tip J1 and the thumb tip
// J9, the position (mm) and the direction of the distal segment (index J2→J1, thumb J8→J9). The
// paper gives the direction as three angles (degrees) seen in the XY, XZ and YZ planes. Figure 4 is
// not in the text, so how the angles are measured is an interpretation, kept as a named,
// configurable convention (and stored in every model file). Besides the paper's angles there is a
// convention that is not angles at all: the unit direction's three components.

// How a distal direction d = (dx, dy, dz) becomes the three direction inputs of a fingertip
// (inputs 4..6 and 10..12 of the model, coefficients k4..k6 and k10..k12).
enum class AngleConvention {
  // θxy = atan2(dy, dx), θxz = atan2(dz, dx), θyz = atan2(dz, dy), degrees in (−180, 180]: each
  // angle measured from the plane's first axis toward its second (the usual polar angle). The
  // default, and the reading of the paper's table 1 (configs/models/noda-table1.yaml).
  kAtan2,
  // θxy = atan2(dx, dy), θxz = atan2(dx, dz), θyz = atan2(dy, dz): measured from the plane's second
  // axis, for readings of figure 4 where the angle is taken from the vertical / depth axis.
  kAtan2Swapped,
  // Not angles: d / |d| = (dx, dy, dz), dimensionless in [−1, 1], in place of the three angles. A
  // plane angle is a non-linear function of the direction, and undefined where the direction is
  // along the plane's normal (there it jumps by up to 180° for a tiny motion); in free motion the
  // index tip direction can sweep up to ~180° in the model frame, so every plane angle meets that
  // singularity or the ±180° cut. The unit vector is smooth everywhere and enters a linear model
  // linearly. The inputs are then named dx1, dy1, dz1 and dx9, dy9, dz9; nothing is wrapped.
  kUnitVector,
  // No direction inputs: the fingertip positions alone (x1, y1, z1, x9, y9, z9). For a marker set
  // without the distal markers J2 and J8 (J1, J9 and the hand frame's J4, J5, J6), and as the
  // fallback of a full model while J2 or J8 is hidden. The direction places of the table hold 0.
  kNone,
  // The unit direction from the finger's base marker on the back of the hand to its tip (index
  // J4→J1, thumb J5→J9) in place of the three angles: the fingertip's direction as seen from the
  // hand, for a marker set without the distal markers J2 and J8 (the reduced set J1, J9, J4, J5,
  // J6) and as the fallback of a full model while J2 or J8 is hidden. With the tip's position it
  // places a finger far better than the position alone: the finger's flexion turns that
  // direction, and a linear model cannot make a turn of a position. Inputs bx1, by1, bz1 and bx9,
  // by9, bz9.
  kBaseUnitVector,
};

// "atan2" | "atan2_swapped" | "unit_vector" | "none" | "base_unit_vector".
const char* AngleConventionName(AngleConvention c);
// False for an unknown name.
bool ParseAngleConvention(std::string_view name, AngleConvention* out);
// The accepted names, for messages: "atan2, atan2_swapped, unit_vector, none, base_unit_vector".
const char* AngleConventionNames();
// True for the plane-angle conventions (atan2, atan2_swapped), whose direction inputs are angles in
// degrees that wrap at ±180°; false for unit_vector and none.
bool IsAngular(AngleConvention c);

// The plane angles (θxy, θxz, θyz) of direction d, degrees in (−180, 180]. A plane in which d has
// no extent (both components exactly zero) gives angle 0 there, not atan2's sign-of-zero dependent
// ±180. kUnitVector is not an angle convention: it gives the atan2 angles (for display).
Eigen::Vector3d PlaneAngles(const Eigen::Vector3d& d, AngleConvention c);

// The three direction inputs of direction d (non-zero) under convention c: PlaneAngles for the
// angular conventions, d / |d| for kUnitVector and kBaseUnitVector, zeros for kNone.
Eigen::Vector3d DirectionInputs(const Eigen::Vector3d& d, AngleConvention c);

// Wraps an angle (degrees) into (center − 180, center + 180]. A value already inside is returned
// unchanged, bit for bit.
double WrapDegrees(double deg, double center);

// The frame the model's inputs and outputs are expressed in. Joint estimates are always transformed
// back to the world frame.
enum class ModelFrame {
  // The capture's world frame (the paper's set-up: the wrist held still).
  kWorld,
  // Origin at the wrist marker J6, world axes: removes wrist translation.
  kWrist,
  // Origin at J6, axes from the back of the hand, removes wrist translation and rotation:
  //   x = (J4 − J6) / |J4 − J6|                       toward the index MP joint
  //   y = the part of (J5 − J6) orthogonal to x, normalised   toward the thumb CM joint
  //   z = x × y                                       right-handed, normal to the J4-J5-J6 plane
  // Note that J4 and J5, which the model also estimates, then partly define the frame: in it J4's y
  // and z and J5's z are zero by construction (FrameDefinedOutputs in model/model.h).
  kHand,
};

// "world" | "wrist" | "hand".
const char* ModelFrameName(ModelFrame f);
bool ParseModelFrame(std::string_view name, ModelFrame* out);
const char* ModelFrameNames();  // "world, wrist, hand"

// The markers that define a frame (none, J6, or J4 J5 J6); bit i is J(i+1).
std::bitset<kNumJoints> FrameMarkers(ModelFrame f);
// The markers the model's inputs need: J1, J2, J8, J9 plus the frame's markers (J1, J9 and the
// frame's markers for kNone, which has no distal direction; J1, J4, J5, J9 and the frame's for
// kBaseUnitVector).
std::bitset<kNumJoints> InputMarkers(ModelFrame f);
std::bitset<kNumJoints> InputMarkers(ModelFrame f, AngleConvention c);

// model_from_world for this frame and these markers: x_model = T · x_world. False (and *why set to
// a static message) when a frame marker is missing or the hand's markers are degenerate (J4 on J6,
// or J4, J5, J6 on one line).
bool ComputeModelFromWorld(ModelFrame f, const LabelledMarkers& m,
                           Eigen::Isometry3d* model_from_world, const char** why);

// The 12 model inputs in the paper's order x1, y1, z1, θxy1, θxz1, θyz1, x9, y9, z9, θxy9, θxz9,
// θyz9 (mm and degrees, model frame); with kUnitVector the angles' places hold the unit direction
// components: x1, y1, z1, dx1, dy1, dz1, x9, y9, z9, dx9, dy9, dz9 (bx1 … bz9 for
// kBaseUnitVector).
inline constexpr int kNumInputs = 12;
using InputVector = Eigen::Matrix<double, kNumInputs, 1>;
// The inputs a convention uses: all 12, or the six positions for kNone.
std::bitset<kNumInputs> UsedInputs(AngleConvention c);
// The paper's names: "x1", "y1", "z1", "txy1", "txz1", "tyz1", "x9", ..., "tyz9".
extern const std::array<const char*, kNumInputs> kInputNames;
// The input names of a convention: kInputNames for atan2 and atan2_swapped; "x1", "y1", "z1",
// "dx1", "dy1", "dz1", "x9", ..., "dz9" for unit_vector; "x1", "y1", "z1", "bx1", ... for
// base_unit_vector; "x1", "y1", "z1", "-", "-", "-", "x9", ... for none (a "-" place is unused, its
// coefficients 0).
const std::array<const char*, kNumInputs>& InputNames(AngleConvention c);
// The direction inputs (angles or unit-vector components), in input order: 4th..6th and 10th..12th.
inline constexpr int kNumAngles = 6;
inline constexpr std::array<int, kNumAngles> kAngleInputs = {3, 4, 5, 9, 10, 11};

struct FeatureOptions {
  ModelFrame frame = ModelFrame::kWorld;
  AngleConvention angles = AngleConvention::kAtan2;
};

struct Features {
  Eigen::Isometry3d model_from_world = Eigen::Isometry3d::Identity();
  InputVector inputs = InputVector::Zero();  // angles raw, in (−180, 180]; or unit components
};

// Computes the features of one frame. False (with *why a static message naming the marker) when an
// input marker is missing (J2 and J8 are not inputs with kNone), a distal segment has zero length,
// or the frame cannot be built. Does not allocate.
bool ComputeFeatures(const FeatureOptions& options, const LabelledMarkers& m, Features* out,
                     const char** why);

// Keeps angles continuous over a session: each output differs from the previous output by at most
// 180°, adding ±360 where the raw value jumps across the ±180° cut. It also counts those crossings
// so callers can warn (a linear model fed a 360° jump produces nonsense). Frames without the angles
// are simply not passed in; the next frame continues from the last one given.
class AngleUnwrapper {
 public:
  using Angles = std::array<double, kNumAngles>;

  // Returns the continuous angles. The first call after construction or Reset() passes raw through.
  // `crossed` (optional) gets bit i set when angle i crossed the cut at this frame.
  Angles Unwrap(const Angles& raw, std::bitset<kNumAngles>* crossed = nullptr);
  // Starts over: forgets the previous frame and the counts.
  void Reset();

  // Crossings of angle i so far, and frames at which any angle crossed.
  int64_t crossings(int i) const { return crossings_[i]; }
  int64_t frames_with_crossing() const { return frames_with_crossing_; }

 private:
  bool started_ = false;
  Angles last_out_{};
  std::array<int64_t, kNumAngles> turns_{};  // output = raw + 360 · turns
  std::array<int64_t, kNumAngles> crossings_{};
  int64_t frames_with_crossing_ = 0;
};

}  // namespace yubi
