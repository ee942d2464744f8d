#include "sim/hand.h"

#include <gtest/gtest.h>

#include "sim/motion.h"
#include "sim/world.h"

namespace yubi {
namespace {

void ExpectBoneLengths(const HandParams& p, const HandState& s) {
  // Joint order: J1 tip, J2 DIP, J3 PIP, J4 MP, J5 CM, J6 wrist, J7 MP, J8 IP, J9 tip.
  const auto& j = s.joints;
  EXPECT_NEAR((j[3] - j[5]).norm(), p.index_metacarpal, 1e-6);
  EXPECT_NEAR((j[2] - j[3]).norm(), p.index_proximal, 1e-6);
  EXPECT_NEAR((j[1] - j[2]).norm(), p.index_middle, 1e-6);
  EXPECT_NEAR((j[0] - j[1]).norm(), p.index_distal, 1e-6);
  EXPECT_NEAR((j[4] - j[5]).norm(), p.thumb_cm_offset.norm(), 1e-6);
  EXPECT_NEAR((j[6] - j[4]).norm(), p.thumb_metacarpal, 1e-6);
  EXPECT_NEAR((j[7] - j[6]).norm(), p.thumb_proximal, 1e-6);
  EXPECT_NEAR((j[8] - j[7]).norm(), p.thumb_distal, 1e-6);
}

TEST(Hand, EveryMotionKeepsSegmentLengthsAndJointLimits) {
  HandParams small;
  small.index_proximal = 35;
  small.thumb_distal = 21;
  for (const HandParams& params : {HandParams(), small}) {
    for (MotionKind kind :
         {MotionKind::kGrasp, MotionKind::kIndexRotation, MotionKind::kFree, MotionKind::kStatic}) {
      MotionOptions o;
      o.kind = kind;
      o.seed = 42;
      o.hand = params;
      const auto motion = MakeMotion(o);
      for (int f = 0; f < 120 * 60; f += 7) {
        const double t = f / 120.0;
        const HandPose pose = *motion->HandPoseAt(t);
        ASSERT_TRUE(pose.WithinLimits()) << MotionName(kind) << " t=" << t;
        const HandState s = ComputeHand(params, pose);
        ExpectBoneLengths(params, s);
        // A marker sits on the skin: outside every capsule of its own finger.
        for (int m = 0; m < kHandMarkers; ++m) {
          for (const Capsule& c : s.capsules) {
            const double d = SegmentSegmentDistance(s.markers[m], s.markers[m], c.a, c.b);
            if ((c.a - s.joints[m]).norm() < 1e-9 || (c.b - s.joints[m]).norm() < 1e-9) {
              EXPECT_GT(d, c.radius + params.marker_radius - 1e-6) << "J" << m + 1;
            }
          }
        }
        if (::testing::Test::HasFailure()) return;
      }
    }
  }
}

// Thumb and index touch in a pinch but never pass through each other, and they move continuously
// (a pose that stopped at contact catches up with its target without jumping).
TEST(Hand, FingersTouchButNeverPassThrough) {
  for (MotionKind kind : {MotionKind::kGrasp, MotionKind::kFree}) {
    MotionOptions o;
    o.kind = kind;
    o.seed = kind == MotionKind::kGrasp ? 1 : 2;
    const auto motion = MakeMotion(o);
    double closest = 1e9, min_marker_gap = 1e9, max_step = 0;
    std::array<Eigen::Vector3d, kHandMarkers> prev;
    prev.fill(Eigen::Vector3d::Zero());
    for (int f = 0; f < 120 * 60; ++f) {
      const HandState s = ComputeHand(o.hand, *motion->HandPoseAt(f / 120.0));
      const double depth = FingerPenetration(s, o.hand.marker_radius);
      ASSERT_LE(depth, 1e-6) << MotionName(kind) << " frame " << f;
      closest = std::min(closest, -depth);
      for (int a : {0, 1, 2})
        for (int b : {6, 7, 8})
          min_marker_gap = std::min(min_marker_gap, (s.markers[a] - s.markers[b]).norm());
      if (f > 0)
        for (int m = 0; m < kHandMarkers; ++m)
          max_step = std::max(max_step, (s.markers[m] - prev[m]).norm());
      prev = s.markers;
    }
    EXPECT_GE(min_marker_gap, 2 * o.hand.marker_radius) << MotionName(kind);
    EXPECT_LT(max_step, 8.0) << MotionName(kind);  // mm per 1/120 s
    if (kind == MotionKind::kGrasp) {
      EXPECT_LT(closest, 0.5);  // the pinch closes until they touch
    }
  }
  // The pose at a time does not depend on the order of the questions.
  MotionOptions o;
  o.kind = MotionKind::kGrasp;
  const auto walked = MakeMotion(o), jumped = MakeMotion(o);
  for (int f = 0; f <= 120 * 20; ++f) walked->HandPoseAt(f / 120.0);
  const HandPose a = *walked->HandPoseAt(20.0), b = *jumped->HandPoseAt(20.0);
  const HandPose c = *walked->HandPoseAt(3.5), d = *jumped->HandPoseAt(3.5);
  EXPECT_EQ(a.index_pip, b.index_pip);
  EXPECT_EQ(a.thumb_ip, b.thumb_ip);
  EXPECT_EQ(c.index_mp_flex, d.index_mp_flex);
  EXPECT_EQ(c.thumb_cm_abd, d.thumb_cm_abd);
}

TEST(Hand, LongMotionHoldsConstantMemoryAndTheSamePoses) {
  // A live session asks for ever later times: the motion keeps a bounded number of states, and a
  // time older than those it keeps is reached from the start again, to the same pose.
  MotionOptions o;
  o.kind = MotionKind::kFree;
  const auto walked = MakeMotion(o), fresh = MakeMotion(o);
  for (double t = 0; t <= 100.0; t += 0.5) walked->HandPoseAt(t);
  EXPECT_EQ(walked->kept_states(), 64u);  // one a second, the last 64 seconds
  walked->HandPoseAt(150.0);
  EXPECT_EQ(walked->kept_states(), 64u);
  for (const double t : {149.5, 97.25, 5.5}) {  // the last one from the start again
    const HandPose a = *walked->HandPoseAt(t), b = *fresh->HandPoseAt(t);
    EXPECT_EQ(a.index_mp_flex, b.index_mp_flex) << t;
    EXPECT_EQ(a.index_pip, b.index_pip) << t;
    EXPECT_EQ(a.thumb_ip, b.thumb_ip) << t;
    EXPECT_TRUE(a.world_from_hand.isApprox(b.world_from_hand, 0)) << t;
  }
}

TEST(Hand, MotionsMoveAndStaticDoesNot) {
  for (MotionKind kind : {MotionKind::kGrasp, MotionKind::kIndexRotation, MotionKind::kFree}) {
    MotionOptions o;
    o.kind = kind;
    const auto motion = MakeMotion(o);
    const Scene a = motion->At(0.0), b = motion->At(1.0);
    EXPECT_GT((a.markers[0].position - b.markers[0].position).norm(), 5.0) << MotionName(kind);
  }
  MotionOptions o;
  o.kind = MotionKind::kStatic;
  const auto motion = MakeMotion(o);
  EXPECT_EQ((motion->At(0.0).markers[0].position - motion->At(3.0).markers[0].position).norm(), 0);
}

TEST(Hand, GraspMovesFingersNotWrist) {
  MotionOptions o;
  o.kind = MotionKind::kGrasp;
  const auto motion = MakeMotion(o);
  double tip_gap_min = 1e9, tip_gap_max = 0;
  for (int f = 0; f < 600; ++f) {
    const Scene s = motion->At(f / 120.0);
    EXPECT_LT((s.markers[5].position - motion->At(0).markers[5].position).norm(), 1e-9);
    const double gap = (s.markers[0].position - s.markers[8].position).norm();
    tip_gap_min = std::min(tip_gap_min, gap);
    tip_gap_max = std::max(tip_gap_max, gap);
  }
  // The tips close and open.
  EXPECT_GT(tip_gap_max - tip_gap_min, 30.0);
}

TEST(Hand, WandKeepsItsSpacingAndTurnsEverywhere) {
  MotionOptions o;
  o.kind = MotionKind::kWand;
  const auto motion = MakeMotion(o);
  Eigen::Vector3d dir_sum = Eigen::Vector3d::Zero();
  double max_abs[3] = {0, 0, 0};
  for (int f = 0; f < 120 * 30; f += 3) {
    const Scene s = motion->At(f / 120.0);
    ASSERT_EQ(s.markers.size(), 3u);
    EXPECT_NEAR((s.markers[1].position - s.markers[0].position).norm(), 120, 1e-9);
    EXPECT_NEAR((s.markers[2].position - s.markers[1].position).norm(), 180, 1e-9);
    const Eigen::Vector3d d = (s.markers[2].position - s.markers[0].position).normalized();
    for (int k = 0; k < 3; ++k) max_abs[k] = std::max(max_abs[k], std::abs(d[k]));
    dir_sum += d;
  }
  // Over 30 s the wand points along every axis at some time.
  for (int k = 0; k < 3; ++k) EXPECT_GT(max_abs[k], 0.9) << k;
}

}  // namespace
}  // namespace yubi
