#include "model/joints.h"

#include <gtest/gtest.h>

#include <cmath>

namespace yubi {
namespace {

constexpr double kRad = M_PI / 180.0;

// A finger bent by known angles in a plane: each segment turns by the next angle.
Eigen::Vector3d Step(const Eigen::Vector3d& from, double heading_deg, double length) {
  return from +
         length * Eigen::Vector3d(std::cos(heading_deg * kRad), -std::sin(heading_deg * kRad), 0);
}

MarkerFrame KnownHand() {
  // Index: J6 → J4 straight along x, then MP 30°, PIP 50°, DIP 20°. Thumb out of plane, CM 40°,
  // MP 10°, IP 25°, bending about the y axis.
  std::array<Eigen::Vector3d, kNumJoints> p;
  p[5] = Eigen::Vector3d(0, 0, 0);
  p[3] = Eigen::Vector3d(70, 0, 0);
  p[2] = Step(p[3], 30, 45);
  p[1] = Step(p[2], 80, 28);
  p[0] = Step(p[1], 100, 21);
  auto thumb = [](const Eigen::Vector3d& from, double heading_deg, double length) {
    return Eigen::Vector3d(from + length * Eigen::Vector3d(std::cos(heading_deg * kRad), 0,
                                                           -std::sin(heading_deg * kRad)));
  };
  p[4] = Eigen::Vector3d(20, 0, -20);  // J6 → J5 along (1, 0, -1): heading 45°
  p[6] = thumb(p[4], 45 - 40, 45);
  p[7] = thumb(p[6], 5 - 10, 31);
  p[8] = thumb(p[7], -5 - 25, 24);
  MarkerFrame f;
  for (int j = 0; j < kNumJoints; ++j) {
    MarkerPoint m;
    m.label = JointLabel(j);
    m.position = p[static_cast<size_t>(j)];
    f.points.push_back(m);
  }
  return f;
}

TEST(Flexion, KnownAnglesOfAKnownHand) {
  HandJoints h;
  MarkerFrame f = KnownHand();
  EstimateHandJoints(nullptr, &f, &h);
  const double want[kNumFlexions] = {30, 50, 20, 40, 10, 25};
  for (int i = 0; i < kNumFlexions; ++i)
    EXPECT_NEAR(h.flexion_deg[static_cast<size_t>(i)], want[i], 1e-9) << FlexionName(i);
  for (PointSource s : h.source) EXPECT_EQ(s, PointSource::kMeasured);
  EXPECT_EQ(h.filled, 0);
  EXPECT_FALSE(h.estimate.ok);
}

TEST(Flexion, AMissingJointLeavesItsAnglesUndefined) {
  HandJoints h;
  MarkerFrame f = KnownHand();
  f.points.erase(f.points.begin() + 2);  // J3
  EstimateHandJoints(nullptr, &f, &h);
  EXPECT_TRUE(std::isnan(h.flexion_deg[0]));  // index MP: J6-J4-J3
  EXPECT_TRUE(std::isnan(h.flexion_deg[1]));  // index PIP: J4-J3-J2
  EXPECT_TRUE(std::isnan(h.flexion_deg[2]));  // index DIP: J3-J2-J1
  EXPECT_NEAR(h.flexion_deg[3], 40, 1e-9);
}

// A model that puts J3 exactly 10 mm above the wrist frame's origin, i.e. J6 + (0, 10, 0).
RegressionModel J3AboveWrist() {
  RegressionModel m;
  m.frame = ModelFrame::kWrist;
  m.angle_convention = AngleConvention::kNone;
  m.at('y', 3, kNumCoefficients) = 10;
  return m;
}

TEST(EstimateHandJoints, AHiddenJointIsFilledByTheModelAndSaysSo) {
  const RegressionModel model = J3AboveWrist();
  MarkerFrame f = KnownHand();
  f.points.erase(f.points.begin() + 2);  // J3 hidden
  HandJoints h;
  EstimateHandJoints(&model, &f, &h);
  ASSERT_TRUE(h.estimate.ok) << h.estimate.reason;
  EXPECT_EQ(h.filled, 1);
  EXPECT_EQ(h.source[2], PointSource::kModel);
  EXPECT_EQ(h.source[1], PointSource::kMeasured);
  EXPECT_TRUE(h.markers.Has(2));
  EXPECT_NEAR((h.markers.pos[2] - Eigen::Vector3d(0, 10, 0)).norm(), 0, 1e-12);
  // The frame gains the filled point, flagged.
  const MarkerPoint& back = f.points.back();
  EXPECT_EQ(back.label, "J3");
  EXPECT_TRUE(back.filled);
  EXPECT_EQ(back.source, PointSource::kModel);
  // Measured joints are compared with the model: J2 is measured, the model says (0, 0, 0) for it.
  const Eigen::Vector3d j2 = KnownHand().points[1].position;
  EXPECT_NEAR(h.error_mm[0], j2.norm(), 1e-9);
  EXPECT_TRUE(std::isnan(h.error_mm[1]));  // J3: not measured
}

TEST(EstimateHandJoints, TheModelIsGivenOnlyMeasuredMarkers) {
  const RegressionModel model = J3AboveWrist();
  MarkerFrame f = KnownHand();
  // The wrist is only a tracker prediction this frame: the wrist-frame model cannot be applied.
  f.points[5].filled = true;
  f.points[5].source = PointSource::kPredicted;
  HandJoints h;
  EstimateHandJoints(&model, &f, &h);
  EXPECT_FALSE(h.estimate.ok);
  EXPECT_EQ(h.source[5], PointSource::kPredicted);
  EXPECT_EQ(h.filled, 0);
}

TEST(PaperMarkers, ToLabelledMapsJ1ToIndexZero) {
  MarkerFrame f;
  f.points.push_back({"unlabeled", {9, 9, 9}});
  f.points.push_back({"J9", {9, 0, 0}});
  f.points.push_back({"J1", {1, 0, 0}});
  f.points.push_back({"J10", {10, 0, 0}});
  f.points.push_back({"wand_a", {5, 5, 5}});
  const LabelledMarkers m = ToLabelled(f);
  EXPECT_EQ(m.valid.count(), 2u);
  EXPECT_TRUE(m.Has(0));
  EXPECT_TRUE(m.Has(8));
  EXPECT_EQ(m.pos[0], Eigen::Vector3d(1, 0, 0));
  EXPECT_EQ(m.pos[8], Eigen::Vector3d(9, 0, 0));
}

TEST(PaperMarkers, JointNames) {
  EXPECT_EQ(JointIndex("J1"), 0);
  EXPECT_EQ(JointIndex("J9"), 8);
  EXPECT_EQ(JointIndex("J0"), -1);
  EXPECT_EQ(JointIndex("unlabeled"), -1);
  EXPECT_STREQ(JointLabel(5), "J6");
  EXPECT_STREQ(JointDescription(0), "J1 (index tip)");
}

}  // namespace
}  // namespace yubi
