#include "model/features.h"

#include <algorithm>
#include <cmath>

namespace yubi {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;
// Below this a segment or frame axis (mm) is treated as having no direction.
constexpr double kMinLengthMm = 1e-6;

constexpr int kJ1 = 0, kJ2 = 1, kJ4 = 3, kJ5 = 4, kJ6 = 5, kJ8 = 7, kJ9 = 8;

// atan2 in degrees, in (−180, 180]; 0 where the plane has no extent.
double Angle(double y, double x) {
  if (y == 0.0 && x == 0.0) return 0.0;
  // −0 becomes +0, so a direction exactly along −x gives +180 rather than atan2's −180.
  if (y == 0.0) y = 0.0;
  const double deg = std::atan2(y, x) * kDegPerRad;
  // atan2 lies in [−π, π]; only rounding at ±π could leave (−180, 180], and both ends mean 180.
  return (deg > 180.0 || deg <= -180.0) ? 180.0 : deg;
}

const char* MissingMessage(int joint) {
  static constexpr const char* kMissing[kNumJoints] = {
      "J1 (index tip) missing", "J2 (index DIP) missing", "J3 (index PIP) missing",
      "J4 (index MP) missing",  "J5 (thumb CM) missing",  "J6 (wrist) missing",
      "J7 (thumb MP) missing",  "J8 (thumb IP) missing",  "J9 (thumb tip) missing"};
  return kMissing[joint];
}

}  // namespace

const std::array<const char*, kNumInputs> kInputNames = {"x1", "y1", "z1", "txy1", "txz1", "tyz1",
                                                         "x9", "y9", "z9", "txy9", "txz9", "tyz9"};

namespace {
const std::array<const char*, kNumInputs> kUnitVectorInputNames = {
    "x1", "y1", "z1", "dx1", "dy1", "dz1", "x9", "y9", "z9", "dx9", "dy9", "dz9"};
const std::array<const char*, kNumInputs> kPositionInputNames = {"x1", "y1", "z1", "-", "-", "-",
                                                                 "x9", "y9", "z9", "-", "-", "-"};
const std::array<const char*, kNumInputs> kBaseInputNames = {"x1", "y1", "z1", "bx1", "by1", "bz1",
                                                             "x9", "y9", "z9", "bx9", "by9", "bz9"};
}  // namespace

const std::array<const char*, kNumInputs>& InputNames(AngleConvention c) {
  if (c == AngleConvention::kNone) return kPositionInputNames;
  if (c == AngleConvention::kBaseUnitVector) return kBaseInputNames;
  return c == AngleConvention::kUnitVector ? kUnitVectorInputNames : kInputNames;
}

std::bitset<kNumInputs> UsedInputs(AngleConvention c) {
  std::bitset<kNumInputs> b;
  b.set();
  if (c == AngleConvention::kNone)
    for (int i : kAngleInputs) b.reset(i);
  return b;
}

const char* AngleConventionName(AngleConvention c) {
  switch (c) {
    case AngleConvention::kAtan2:
      return "atan2";
    case AngleConvention::kAtan2Swapped:
      return "atan2_swapped";
    case AngleConvention::kUnitVector:
      return "unit_vector";
    case AngleConvention::kNone:
      return "none";
    case AngleConvention::kBaseUnitVector:
      return "base_unit_vector";
  }
  return "?";
}

bool ParseAngleConvention(std::string_view name, AngleConvention* out) {
  if (name == "atan2") {
    *out = AngleConvention::kAtan2;
  } else if (name == "atan2_swapped") {
    *out = AngleConvention::kAtan2Swapped;
  } else if (name == "unit_vector") {
    *out = AngleConvention::kUnitVector;
  } else if (name == "none") {
    *out = AngleConvention::kNone;
  } else if (name == "base_unit_vector") {
    *out = AngleConvention::kBaseUnitVector;
  } else {
    return false;
  }
  return true;
}

const char* AngleConventionNames() {
  return "atan2, atan2_swapped, unit_vector, none, base_unit_vector";
}

bool IsAngular(AngleConvention c) {
  return c == AngleConvention::kAtan2 || c == AngleConvention::kAtan2Swapped;
}

Eigen::Vector3d PlaneAngles(const Eigen::Vector3d& d, AngleConvention c) {
  const double dx = d.x(), dy = d.y(), dz = d.z();
  switch (c) {
    case AngleConvention::kAtan2Swapped:
      return Eigen::Vector3d(Angle(dx, dy), Angle(dx, dz), Angle(dy, dz));
    case AngleConvention::kAtan2:
    case AngleConvention::kUnitVector:
    case AngleConvention::kNone:
    case AngleConvention::kBaseUnitVector:
      break;
  }
  return Eigen::Vector3d(Angle(dy, dx), Angle(dz, dx), Angle(dz, dy));
}

Eigen::Vector3d DirectionInputs(const Eigen::Vector3d& d, AngleConvention c) {
  if (c == AngleConvention::kUnitVector || c == AngleConvention::kBaseUnitVector)
    return d / d.norm();
  if (c == AngleConvention::kNone) return Eigen::Vector3d::Zero();
  return PlaneAngles(d, c);
}

double WrapDegrees(double deg, double center) {
  // Subtracting whole turns (and none when already inside) keeps values inside the window exact.
  const double turns = std::ceil((deg - center - 180.0) / 360.0);
  return turns == 0.0 ? deg : deg - 360.0 * turns;
}

const char* ModelFrameName(ModelFrame f) {
  switch (f) {
    case ModelFrame::kWorld:
      return "world";
    case ModelFrame::kWrist:
      return "wrist";
    case ModelFrame::kHand:
      return "hand";
  }
  return "?";
}

bool ParseModelFrame(std::string_view name, ModelFrame* out) {
  if (name == "world") {
    *out = ModelFrame::kWorld;
  } else if (name == "wrist") {
    *out = ModelFrame::kWrist;
  } else if (name == "hand") {
    *out = ModelFrame::kHand;
  } else {
    return false;
  }
  return true;
}

const char* ModelFrameNames() { return "world, wrist, hand"; }

std::bitset<kNumJoints> FrameMarkers(ModelFrame f) {
  std::bitset<kNumJoints> b;
  if (f == ModelFrame::kWrist || f == ModelFrame::kHand) b.set(kJ6);
  if (f == ModelFrame::kHand) {
    b.set(kJ4);
    b.set(kJ5);
  }
  return b;
}

std::bitset<kNumJoints> InputMarkers(ModelFrame f) {
  return InputMarkers(f, AngleConvention::kAtan2);
}

std::bitset<kNumJoints> InputMarkers(ModelFrame f, AngleConvention c) {
  std::bitset<kNumJoints> b = FrameMarkers(f);
  b.set(kJ1);
  b.set(kJ9);
  if (c == AngleConvention::kBaseUnitVector) {
    b.set(kJ4);
    b.set(kJ5);
  } else if (c != AngleConvention::kNone) {
    b.set(kJ2);
    b.set(kJ8);
  }
  return b;
}

bool ComputeModelFromWorld(ModelFrame f, const LabelledMarkers& m,
                           Eigen::Isometry3d* model_from_world, const char** why) {
  const std::bitset<kNumJoints> need = FrameMarkers(f);
  for (int j = 0; j < kNumJoints; ++j) {
    if (need.test(j) && !m.Has(j)) {
      if (why) *why = MissingMessage(j);
      return false;
    }
  }
  switch (f) {
    case ModelFrame::kWorld:
      model_from_world->setIdentity();
      return true;
    case ModelFrame::kWrist:
      model_from_world->setIdentity();
      model_from_world->translation() = -m.pos[kJ6];
      return true;
    case ModelFrame::kHand:
      break;
  }
  const Eigen::Vector3d origin = m.pos[kJ6];
  const Eigen::Vector3d to_index = m.pos[kJ4] - origin;
  const double len = to_index.norm();
  if (!(len > kMinLengthMm)) {
    if (why) *why = "hand frame undefined: J4 (index MP) coincides with J6 (wrist)";
    return false;
  }
  const Eigen::Vector3d x = to_index / len;
  const Eigen::Vector3d to_thumb = m.pos[kJ5] - origin;
  const Eigen::Vector3d y_raw = to_thumb - to_thumb.dot(x) * x;
  const double y_len = y_raw.norm();
  // Relative test: the thumb direction must leave the x axis by a usable angle (~0.06°).
  if (!(y_len > 1e-3 * std::max(to_thumb.norm(), kMinLengthMm))) {
    if (why) *why = "hand frame undefined: J4, J5 and J6 lie on one line";
    return false;
  }
  const Eigen::Vector3d y = y_raw / y_len;
  Eigen::Matrix3d world_from_model_rot;
  world_from_model_rot.col(0) = x;
  world_from_model_rot.col(1) = y;
  world_from_model_rot.col(2) = x.cross(y);
  // The inverse of a rotation is its transpose: x_model = Rᵀ (x_world − origin).
  model_from_world->setIdentity();
  model_from_world->linear() = world_from_model_rot.transpose();
  model_from_world->translation() = -(world_from_model_rot.transpose() * origin);
  return true;
}

bool ComputeFeatures(const FeatureOptions& options, const LabelledMarkers& m, Features* out,
                     const char** why) {
  const bool directions = options.angles != AngleConvention::kNone;
  // The direction's start: the distal marker (J2, J8), or the finger's base (J4, J5).
  const bool from_base = options.angles == AngleConvention::kBaseUnitVector;
  const int base1 = from_base ? kJ4 : kJ2, base9 = from_base ? kJ5 : kJ8;
  for (int j : {kJ1, base1, base9, kJ9}) {
    if (!directions && (j == base1 || j == base9)) continue;
    if (!m.Has(j)) {
      if (why) *why = MissingMessage(j);
      return false;
    }
  }
  if (!ComputeModelFromWorld(options.frame, m, &out->model_from_world, why)) return false;
  const Eigen::Isometry3d& t = out->model_from_world;
  const Eigen::Vector3d p1 = t * m.pos[kJ1];
  const Eigen::Vector3d p9 = t * m.pos[kJ9];
  if (!directions) {
    out->inputs.setZero();
    out->inputs.segment<3>(0) = p1;
    out->inputs.segment<3>(6) = p9;
    return true;
  }
  // Directions are differences of world points rotated into the model frame; the translation
  // cancels, so they do not pick up rounding from it.
  const Eigen::Vector3d d1 = t.linear() * (m.pos[kJ1] - m.pos[base1]);
  const Eigen::Vector3d d9 = t.linear() * (m.pos[kJ9] - m.pos[base9]);
  if (!(d1.norm() > kMinLengthMm)) {
    if (why)
      *why = from_base ? "J1 (index tip) and J4 (index MP) coincide"
                       : "J1 (index tip) and J2 (index DIP) coincide";
    return false;
  }
  if (!(d9.norm() > kMinLengthMm)) {
    if (why)
      *why = from_base ? "J9 (thumb tip) and J5 (thumb CM) coincide"
                       : "J9 (thumb tip) and J8 (thumb IP) coincide";
    return false;
  }
  out->inputs.segment<3>(0) = p1;
  out->inputs.segment<3>(3) = DirectionInputs(d1, options.angles);
  out->inputs.segment<3>(6) = p9;
  out->inputs.segment<3>(9) = DirectionInputs(d9, options.angles);
  return true;
}

AngleUnwrapper::Angles AngleUnwrapper::Unwrap(const Angles& raw, std::bitset<kNumAngles>* crossed) {
  if (crossed) crossed->reset();
  Angles out;
  if (!started_) {
    started_ = true;
    out = raw;
    turns_.fill(0);
    last_out_ = out;
    return out;
  }
  bool any = false;
  for (int i = 0; i < kNumAngles; ++i) {
    // The whole number of turns that brings raw nearest the previous output.
    const int64_t turns = std::llround((last_out_[i] - raw[i]) / 360.0);
    if (turns != turns_[i]) {
      ++crossings_[i];
      any = true;
      if (crossed) crossed->set(i);
      turns_[i] = turns;
    }
    out[i] = turns == 0 ? raw[i] : raw[i] + 360.0 * static_cast<double>(turns);
  }
  if (any) ++frames_with_crossing_;
  last_out_ = out;
  return out;
}

void AngleUnwrapper::Reset() {
  started_ = false;
  turns_.fill(0);
  crossings_.fill(0);
  frames_with_crossing_ = 0;
}

}  // namespace yubi
