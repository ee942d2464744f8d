#include "model/features.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>

namespace yubi {
namespace {

constexpr int kJ1 = 0, kJ2 = 1, kJ3 = 2, kJ4 = 3, kJ5 = 4, kJ6 = 5, kJ7 = 6, kJ8 = 7, kJ9 = 8;

// A plausible right hand, world frame (mm, Y up), back of the hand facing +Z.
LabelledMarkers SampleHand() {
  LabelledMarkers m;
  m.Set(kJ6, {0, 0, 0});
  m.Set(kJ4, {10, 85, 5});
  m.Set(kJ3, {12, 125, 15});
  m.Set(kJ2, {13, 150, 25});
  m.Set(kJ1, {14, 170, 35});
  m.Set(kJ5, {-15, 20, 10});
  m.Set(kJ7, {-40, 50, 20});
  m.Set(kJ8, {-50, 80, 30});
  m.Set(kJ9, {-55, 100, 40});
  return m;
}

void ExpectVecNear(const Eigen::Vector3d& a, const Eigen::Vector3d& b, double tol) {
  EXPECT_NEAR((a - b).cwiseAbs().maxCoeff(), 0.0, tol) << a.transpose() << " vs " << b.transpose();
}

TEST(PlaneAngles, ConstructedDirections) {
  const auto c = AngleConvention::kAtan2;
  ExpectVecNear(PlaneAngles({1, 1, 0}, c), {45, 0, 0}, 1e-12);
  ExpectVecNear(PlaneAngles({1, 0, 1}, c), {0, 45, 90}, 1e-12);
  ExpectVecNear(PlaneAngles({0, 1, 1}, c), {90, 90, 45}, 1e-12);
  ExpectVecNear(PlaneAngles({1, -1, 0}, c), {-45, 0, 180}, 1e-12);
  ExpectVecNear(PlaneAngles({1, std::sqrt(3.0), 0}, c), {60, 0, 0}, 1e-12);
  // The scale of the direction does not matter.
  ExpectVecNear(PlaneAngles({25, 25, 0}, c), {45, 0, 0}, 1e-12);
}

TEST(PlaneAngles, RangeIsMinus180Exclusive) {
  const auto c = AngleConvention::kAtan2;
  // Exactly along −x: +180 in both planes containing x, whatever the sign of the zeros.
  ExpectVecNear(PlaneAngles({-1, 0, 0}, c), {180, 180, 0}, 1e-12);
  ExpectVecNear(PlaneAngles({-1, -0.0, -0.0}, c), {180, 180, 0}, 1e-12);
  EXPECT_GT(PlaneAngles({-1, -1e-12, 0}, c).x(), -180.0);
  EXPECT_LT(PlaneAngles({-1, -1e-9, 0}, c).x(), -179.0);
}

TEST(PlaneAngles, SwappedConvention) {
  const auto c = AngleConvention::kAtan2Swapped;
  ExpectVecNear(PlaneAngles({0, 1, 0}, c), {0, 0, 90}, 1e-12);
  ExpectVecNear(PlaneAngles({1, 0, 0}, c), {90, 90, 0}, 1e-12);
  ExpectVecNear(PlaneAngles({1, 1, 0}, c), {45, 90, 90}, 1e-12);
}

TEST(PlaneAngles, NamesParseAndUnknownRejected) {
  AngleConvention c = AngleConvention::kAtan2;
  EXPECT_TRUE(ParseAngleConvention("atan2_swapped", &c));
  EXPECT_EQ(c, AngleConvention::kAtan2Swapped);
  EXPECT_STREQ(AngleConventionName(c), "atan2_swapped");
  EXPECT_FALSE(ParseAngleConvention("degrees", &c));
  ModelFrame f = ModelFrame::kWorld;
  EXPECT_TRUE(ParseModelFrame("hand", &f));
  EXPECT_EQ(f, ModelFrame::kHand);
  EXPECT_STREQ(ModelFrameName(ModelFrame::kWrist), "wrist");
  EXPECT_FALSE(ParseModelFrame("palm", &f));
}

TEST(UnitVector, ConstructedDirections) {
  const auto c = AngleConvention::kUnitVector;
  ExpectVecNear(DirectionInputs({3, 4, 0}, c), {0.6, 0.8, 0}, 1e-15);
  ExpectVecNear(DirectionInputs({0, 0, -7}, c), {0, 0, -1}, 1e-15);
  ExpectVecNear(DirectionInputs({1, 1, 1}, c), Eigen::Vector3d::Constant(1 / std::sqrt(3.0)),
                1e-15);
  // Along a plane's normal (z for the xy plane), where the plane angle θxy is undefined, the unit
  // vector is as well defined as anywhere.
  ExpectVecNear(DirectionInputs({1e-9, -1e-9, 5}, c), {2e-10, -2e-10, 1}, 1e-15);
  // The angular conventions give their plane angles, and PlaneAngles with kUnitVector the atan2
  // angles (for display).
  ExpectVecNear(DirectionInputs({1, 1, 0}, AngleConvention::kAtan2), {45, 0, 0}, 1e-12);
  ExpectVecNear(PlaneAngles({1, 1, 0}, c), {45, 0, 0}, 1e-12);
}

TEST(UnitVector, NamesAndParsing) {
  AngleConvention c = AngleConvention::kAtan2;
  EXPECT_TRUE(ParseAngleConvention("unit_vector", &c));
  EXPECT_EQ(c, AngleConvention::kUnitVector);
  EXPECT_STREQ(AngleConventionName(c), "unit_vector");
  EXPECT_NE(std::string(AngleConventionNames()).find("unit_vector"), std::string::npos);
  EXPECT_FALSE(IsAngular(c));
  EXPECT_TRUE(IsAngular(AngleConvention::kAtan2));
  EXPECT_TRUE(IsAngular(AngleConvention::kAtan2Swapped));
  const auto& names = InputNames(c);
  const char* want[kNumInputs] = {"x1", "y1", "z1", "dx1", "dy1", "dz1",
                                  "x9", "y9", "z9", "dx9", "dy9", "dz9"};
  for (int i = 0; i < kNumInputs; ++i) EXPECT_STREQ(names[i], want[i]);
  // The angle conventions keep the paper's names.
  EXPECT_EQ(&InputNames(AngleConvention::kAtan2), &kInputNames);
  EXPECT_EQ(&InputNames(AngleConvention::kAtan2Swapped), &kInputNames);
}

TEST(UnitVector, FeaturesInPaperOrder) {
  LabelledMarkers m;
  m.Set(kJ2, {20, 50, 10});
  m.Set(kJ1, {30, 60, 10});  // J2→J1 = (10, 10, 0)
  m.Set(kJ8, {0, 40, 10});
  m.Set(kJ9, {-10, 40, 20});  // J8→J9 = (−10, 0, 10)
  Features f;
  const char* why = "";
  ASSERT_TRUE(ComputeFeatures({ModelFrame::kWorld, AngleConvention::kUnitVector}, m, &f, &why))
      << why;
  const double h = std::sqrt(0.5);
  InputVector want;
  want << 30, 60, 10, h, h, 0, -10, 40, 20, -h, 0, h;
  EXPECT_NEAR((f.inputs - want).cwiseAbs().maxCoeff(), 0.0, 1e-15) << f.inputs.transpose();
}

// The reduced set's directions: from the finger's base on the hand to its tip, J4→J1 and J5→J9,
// needing neither J2 nor J8.
TEST(BaseUnitVector, DirectionsFromTheFingerBases) {
  AngleConvention c = AngleConvention::kAtan2;
  ASSERT_TRUE(ParseAngleConvention("base_unit_vector", &c));
  EXPECT_EQ(c, AngleConvention::kBaseUnitVector);
  EXPECT_STREQ(AngleConventionName(c), "base_unit_vector");
  EXPECT_FALSE(IsAngular(c));
  EXPECT_STREQ(InputNames(c)[3], "bx1");
  EXPECT_STREQ(InputNames(c)[11], "bz9");
  EXPECT_EQ(InputMarkers(ModelFrame::kHand, c).to_string(), "100111001");  // J1 J4 J5 J6 J9
  LabelledMarkers m;
  m.Set(kJ4, {0, 0, 0});
  m.Set(kJ1, {30, 40, 0});  // J4→J1 = (30, 40, 0), length 50
  m.Set(kJ5, {10, 0, 0});
  m.Set(kJ9, {10, 0, -20});  // J5→J9 = (0, 0, −20)
  Features f;
  const char* why = "";
  ASSERT_TRUE(ComputeFeatures({ModelFrame::kWorld, c}, m, &f, &why)) << why;
  InputVector want;
  want << 30, 40, 0, 0.6, 0.8, 0, 10, 0, -20, 0, 0, -1;
  EXPECT_NEAR((f.inputs - want).cwiseAbs().maxCoeff(), 0.0, 1e-15) << f.inputs.transpose();
  // Without J5 the thumb's direction is not there.
  m.valid.reset(kJ5);
  EXPECT_FALSE(ComputeFeatures({ModelFrame::kWorld, c}, m, &f, &why));
  EXPECT_STREQ(why, "J5 (thumb CM) missing");
}

TEST(UnitVector, ContinuousWhereThePlaneAnglesJump) {
  // The index direction sweeps 179° from the x axis through the z axis, wobbling slightly in y:
  // past the z axis (the xy plane's normal) θxy flips between about +180° and −180°, a jump of
  // almost 360°; the unit vector moves by little more than the 1° step.
  double max_angle_jump = 0, max_unit_jump = 0;
  Eigen::Vector3d last_angles = Eigen::Vector3d::Zero(), last_unit = Eigen::Vector3d::Zero();
  for (int i = 0; i <= 179; ++i) {
    const double t = i * M_PI / 180;
    const Eigen::Vector3d d(std::cos(t), 0.02 * std::sin(7 * t), std::sin(t));
    const Eigen::Vector3d angles = DirectionInputs(d, AngleConvention::kAtan2);
    const Eigen::Vector3d unit = DirectionInputs(d, AngleConvention::kUnitVector);
    if (i > 0) {
      max_angle_jump = std::max(max_angle_jump, (angles - last_angles).cwiseAbs().maxCoeff());
      max_unit_jump = std::max(max_unit_jump, (unit - last_unit).norm());
    }
    last_angles = angles;
    last_unit = unit;
  }
  EXPECT_GT(max_angle_jump, 180);
  EXPECT_LT(max_unit_jump, 0.03);  // a 1° step is 0.0175 rad; the wobble adds a little
}

TEST(WrapDegrees, IntoHalfOpenWindow) {
  EXPECT_EQ(WrapDegrees(10.25, 0), 10.25);  // unchanged bit for bit
  EXPECT_EQ(WrapDegrees(180, 0), 180);
  EXPECT_EQ(WrapDegrees(-180, 0), 180);
  EXPECT_DOUBLE_EQ(WrapDegrees(190, 0), -170);
  EXPECT_DOUBLE_EQ(WrapDegrees(725, 0), 5);
  EXPECT_DOUBLE_EQ(WrapDegrees(-170, 180), 190);
  EXPECT_DOUBLE_EQ(WrapDegrees(170, 180), 170);
  EXPECT_DOUBLE_EQ(WrapDegrees(0, 180), 360);
}

TEST(Features, WorldFrameInputsInPaperOrder) {
  LabelledMarkers m;
  m.Set(kJ2, {20, 50, 10});
  m.Set(kJ1, {30, 60, 10});  // J2→J1 = (10, 10, 0)
  m.Set(kJ8, {0, 40, 10});
  m.Set(kJ9, {-10, 40, 20});  // J8→J9 = (−10, 0, 10)
  Features f;
  const char* why = "";
  ASSERT_TRUE(ComputeFeatures({}, m, &f, &why)) << why;
  InputVector want;
  want << 30, 60, 10, 45, 0, 0, -10, 40, 20, 180, 135, 90;
  EXPECT_NEAR((f.inputs - want).cwiseAbs().maxCoeff(), 0.0, 1e-12) << f.inputs.transpose();
  EXPECT_STREQ(kInputNames[3], "txy1");
  EXPECT_STREQ(kInputNames[11], "tyz9");
}

TEST(Features, MissingInputMarkerNamed) {
  for (int j : {kJ1, kJ2, kJ8, kJ9}) {
    LabelledMarkers m = SampleHand();
    m.valid.reset(j);
    Features f;
    const char* why = "";
    EXPECT_FALSE(ComputeFeatures({}, m, &f, &why));
    EXPECT_NE(std::string(why).find(JointLabel(j)), std::string::npos) << why;
  }
  // The world frame does not need the wrist or the palm markers; the others do.
  LabelledMarkers m = SampleHand();
  m.valid.reset(kJ6);
  m.valid.reset(kJ3);
  m.valid.reset(kJ7);
  Features f;
  const char* why = "";
  EXPECT_TRUE(ComputeFeatures({ModelFrame::kWorld}, m, &f, &why));
  EXPECT_FALSE(ComputeFeatures({ModelFrame::kWrist}, m, &f, &why));
  EXPECT_NE(std::string(why).find("J6"), std::string::npos) << why;
  for (int j : {kJ4, kJ5, kJ6}) {
    LabelledMarkers h = SampleHand();
    h.valid.reset(j);
    EXPECT_FALSE(ComputeFeatures({ModelFrame::kHand}, h, &f, &why));
    EXPECT_NE(std::string(why).find(JointLabel(j)), std::string::npos) << why;
  }
}

TEST(Features, ZeroLengthSegmentRejected) {
  LabelledMarkers m = SampleHand();
  m.pos[kJ2] = m.pos[kJ1];
  Features f;
  const char* why = "";
  EXPECT_FALSE(ComputeFeatures({}, m, &f, &why));
  EXPECT_NE(std::string(why).find("coincide"), std::string::npos) << why;
}

Eigen::Isometry3d RandomPose(std::mt19937& rng) {
  std::uniform_real_distribution<double> u(-1, 1);
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
  t.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 500;
  return t;
}

TEST(ModelFrames, TransformsInvertExactly) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-300, 300);
  for (ModelFrame frame : {ModelFrame::kWorld, ModelFrame::kWrist, ModelFrame::kHand}) {
    for (int trial = 0; trial < 50; ++trial) {
      LabelledMarkers m = SampleHand();
      const Eigen::Isometry3d pose = RandomPose(rng);
      for (auto& p : m.pos) p = pose * p;
      Eigen::Isometry3d model_from_world;
      const char* why = "";
      ASSERT_TRUE(ComputeModelFromWorld(frame, m, &model_from_world, &why)) << why;
      const Eigen::Isometry3d world_from_model = model_from_world.inverse(Eigen::Isometry);
      for (int k = 0; k < 10; ++k) {
        const Eigen::Vector3d x(u(rng), u(rng), u(rng));
        ExpectVecNear(world_from_model * (model_from_world * x), x, 1e-12);
        ExpectVecNear(model_from_world * (world_from_model * x), x, 1e-12);
      }
    }
  }
}

TEST(ModelFrames, WristFrameIsATranslation) {
  const LabelledMarkers m = SampleHand();
  LabelledMarkers moved = m;
  const Eigen::Vector3d shift(100, -20, 300);
  for (auto& p : moved.pos) p += shift;
  Features a, b;
  const char* why = "";
  ASSERT_TRUE(ComputeFeatures({ModelFrame::kWrist}, moved, &a, &why)) << why;
  ASSERT_TRUE(ComputeFeatures({ModelFrame::kWorld}, m, &b, &why)) << why;
  // SampleHand's wrist is at the origin, so wrist-frame features of the moved hand equal the
  // world-frame features of the original.
  EXPECT_NEAR((a.inputs - b.inputs).cwiseAbs().maxCoeff(), 0.0, 1e-12);
  EXPECT_EQ(a.model_from_world.linear(), Eigen::Matrix3d::Identity());
}

TEST(ModelFrames, HandFrameAxes) {
  const LabelledMarkers m = SampleHand();
  Eigen::Isometry3d t;
  const char* why = "";
  ASSERT_TRUE(ComputeModelFromWorld(ModelFrame::kHand, m, &t, &why)) << why;
  const Eigen::Matrix3d r = t.linear();
  EXPECT_NEAR((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);  // right-handed
  ExpectVecNear(t * m.pos[kJ6], Eigen::Vector3d::Zero(), 1e-12);
  const Eigen::Vector3d j4 = t * m.pos[kJ4];
  ExpectVecNear(j4, {(m.pos[kJ4] - m.pos[kJ6]).norm(), 0, 0}, 1e-12);
  const Eigen::Vector3d j5 = t * m.pos[kJ5];
  EXPECT_GT(j5.y(), 0.0);
  EXPECT_NEAR(j5.z(), 0.0, 1e-12);
}

TEST(ModelFrames, HandFeaturesFollowTheHand) {
  // Moving the whole hand rigidly leaves hand-frame features unchanged.
  std::mt19937 rng(11);
  const LabelledMarkers m = SampleHand();
  Features ref;
  const char* why = "";
  ASSERT_TRUE(ComputeFeatures({ModelFrame::kHand}, m, &ref, &why)) << why;
  for (int trial = 0; trial < 20; ++trial) {
    LabelledMarkers moved = m;
    const Eigen::Isometry3d pose = RandomPose(rng);
    for (auto& p : moved.pos) p = pose * p;
    Features f;
    ASSERT_TRUE(ComputeFeatures({ModelFrame::kHand}, moved, &f, &why)) << why;
    EXPECT_NEAR((f.inputs - ref.inputs).cwiseAbs().maxCoeff(), 0.0, 1e-9);
  }
}

TEST(ModelFrames, DegenerateHandRejected) {
  LabelledMarkers m = SampleHand();
  m.pos[kJ4] = m.pos[kJ6];
  Eigen::Isometry3d t;
  const char* why = "";
  EXPECT_FALSE(ComputeModelFromWorld(ModelFrame::kHand, m, &t, &why));
  EXPECT_NE(std::string(why).find("J4"), std::string::npos) << why;
  m = SampleHand();
  m.pos[kJ5] = m.pos[kJ6] + 0.5 * (m.pos[kJ4] - m.pos[kJ6]);  // on the J6-J4 line
  EXPECT_FALSE(ComputeModelFromWorld(ModelFrame::kHand, m, &t, &why));
  EXPECT_NE(std::string(why).find("one line"), std::string::npos) << why;
}

TEST(UnitVector, HandFrameDirectionsAndRigidMotion) {
  // In the hand frame a distal segment parallel to J6→J4 is (1, 0, 0), one along the palm normal
  // (0, 0, 1), whatever the hand's pose.
  std::mt19937 rng(13);
  const FeatureOptions options{ModelFrame::kHand, AngleConvention::kUnitVector};
  for (int trial = 0; trial < 20; ++trial) {
    LabelledMarkers m = SampleHand();
    const Eigen::Vector3d x = (m.pos[kJ4] - m.pos[kJ6]).normalized();
    const Eigen::Vector3d to_thumb = m.pos[kJ5] - m.pos[kJ6];
    const Eigen::Vector3d z = x.cross(to_thumb - to_thumb.dot(x) * x).normalized();
    m.pos[kJ2] = m.pos[kJ1] - 25 * x;
    m.pos[kJ8] = m.pos[kJ9] - 20 * z;
    const Eigen::Isometry3d pose = RandomPose(rng);
    for (auto& p : m.pos) p = pose * p;
    Features f;
    const char* why = "";
    ASSERT_TRUE(ComputeFeatures(options, m, &f, &why)) << why;
    ExpectVecNear(f.inputs.segment<3>(3), {1, 0, 0}, 1e-12);
    ExpectVecNear(f.inputs.segment<3>(9), {0, 0, 1}, 1e-12);
  }
}

TEST(AngleUnwrapper, ContinuousAcrossTheCut) {
  AngleUnwrapper u;
  auto frame = [&](double a0, double a3, std::bitset<kNumAngles>* crossed) {
    return u.Unwrap({a0, 10, -10, a3, 0, 0}, crossed);
  };
  std::bitset<kNumAngles> crossed;
  EXPECT_EQ(frame(170, -170, &crossed)[0], 170);
  EXPECT_EQ(crossed.count(), 0u);
  EXPECT_EQ(frame(179, -179, &crossed)[0], 179);
  auto out = frame(-179, 179, &crossed);  // both cross: 181 and −181
  EXPECT_DOUBLE_EQ(out[0], 181);
  EXPECT_DOUBLE_EQ(out[3], -181);
  EXPECT_TRUE(crossed.test(0));
  EXPECT_TRUE(crossed.test(3));
  EXPECT_FALSE(crossed.test(1));
  EXPECT_DOUBLE_EQ(frame(-170, 170, &crossed)[0], 190);
  EXPECT_EQ(crossed.count(), 0u);
  // Going on round the circle (raw −60, 60, 150) stays continuous without crossing the cut again.
  EXPECT_DOUBLE_EQ(frame(-60, 170, &crossed)[0], 300);
  EXPECT_DOUBLE_EQ(frame(60, 170, &crossed)[0], 420);
  EXPECT_DOUBLE_EQ(frame(150, 170, &crossed)[0], 510);
  // And back across the cut.
  out = frame(170, -175, &crossed);
  EXPECT_DOUBLE_EQ(out[0], 530);
  EXPECT_DOUBLE_EQ(out[3], 185 - 360);
  EXPECT_EQ(u.crossings(0), 1);  // only at 179 → −179; 190..530 is continuous wrapping
  EXPECT_EQ(u.crossings(3), 2);
  EXPECT_EQ(u.frames_with_crossing(), 2);
  u.Reset();
  EXPECT_EQ(u.Unwrap({-179, 0, 0, 0, 0, 0})[0], -179);
  EXPECT_EQ(u.frames_with_crossing(), 0);
}

}  // namespace
}  // namespace yubi
