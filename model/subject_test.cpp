#include "model/subject.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <random>

#include "sim/hand.h"
#include "sim/motion.h"
#include "util/error.h"

namespace yubi {
namespace {

// A simulated range of motion: the simulator's free motion (every finger joint wandering within
// its limits while the hand moves and turns) at 120 Hz, the markers as the hand carries them (no
// noise, none hidden). `still`: the first pose held.
std::vector<MarkerFrame> RangeOfMotion(int frames, uint64_t seed, bool still = false) {
  MotionOptions o;
  o.kind = MotionKind::kFree;
  o.seed = seed;
  const std::unique_ptr<Motion> motion = MakeMotion(o);
  std::vector<MarkerFrame> out;
  for (int f = 0; f < frames; ++f) {
    const HandPose pose = *motion->HandPoseAt(still ? 0.0 : f / 120.0);
    const HandState hand = ComputeHand(o.hand, pose);
    MarkerFrame mf;
    mf.frame = f;
    mf.timestamp_ns = static_cast<int64_t>(f) * 1000000000LL / 120;
    for (int j = 0; j < kNumJoints; ++j) {
      MarkerPoint p;
      p.label = JointLabel(j);
      p.position = hand.markers[static_cast<size_t>(j)];
      mf.points.push_back(p);
    }
    out.push_back(std::move(mf));
  }
  return out;
}

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(SubjectModel, ASimulatedSubjectsJointsFollowOnHeldOutFrames) {
  const SubjectModelResult r = FitSubjectModel(RangeOfMotion(2400, 1));
  EXPECT_EQ(r.fit.model.frame, ModelFrame::kHand);
  EXPECT_EQ(r.fit.model.angle_convention, AngleConvention::kUnitVector);
  for (const SubjectCoordinate& c : r.coords) {
    if (c.defines_frame) continue;
    // J5 (thumb CM) sits on the palm: it hardly moves in the hand frame, and is told so; the
    // finger joints move tens of mm.
    if (c.joint == 5) {
      EXPECT_FALSE(c.exercised) << "J5" << c.coord << " sd " << c.sd_mm;
    } else if (c.joint != 4) {
      EXPECT_GT(c.sd_mm, 5.0) << "J" << c.joint << c.coord;
    }
    EXPECT_LT(c.held_out.rmse_mm, 3.5) << "J" << c.joint << c.coord;
  }
  // On a capture it never saw, with J2 hidden the fallback (fingertip positions and directions
  // from the hand) fills the joints.
  ASSERT_TRUE(r.fit.model.fallback);
  const std::vector<MarkerFrame> test = RangeOfMotion(1200, 2);
  double sq = 0, sq_fb = 0;
  int n = 0;
  for (const MarkerFrame& f : test) {
    LabelledMarkers m = ToLabelled(f);
    const JointEstimate full = r.fit.model.Apply(m);
    ASSERT_TRUE(full.ok);
    EXPECT_FALSE(full.fallback);
    m.valid.reset(1);  // J2 hidden
    const JointEstimate fb = r.fit.model.Apply(m);
    ASSERT_TRUE(fb.ok) << fb.reason;
    EXPECT_TRUE(fb.fallback);
    for (int joint : {2, 3, 7, 8}) {
      sq += (full.joint(joint) - f.points[static_cast<size_t>(joint - 1)].position).squaredNorm();
      sq_fb += (fb.joint(joint) - f.points[static_cast<size_t>(joint - 1)].position).squaredNorm();
      ++n;
    }
  }
  EXPECT_LT(std::sqrt(sq / n), 3.0);
  EXPECT_LT(std::sqrt(sq_fb / n), 8.0);
  std::printf("unseen capture, J2 J3 J7 J8: 3-D RMSE %.2f mm, J2 hidden (fallback) %.2f mm\n",
              std::sqrt(sq / n), std::sqrt(sq_fb / n));

  // The model and its fallback survive the file.
  const RegressionModel back =
      RegressionModel::FromYaml(YamlNode::LoadString(r.fit.model.ToYamlString(), "model.yaml"));
  ASSERT_TRUE(back.fallback);
  EXPECT_EQ(back.fallback->angle_convention, AngleConvention::kBaseUnitVector);
  EXPECT_EQ(back.coefficients, r.fit.model.coefficients);
  EXPECT_EQ(back.fallback->coefficients, r.fit.model.fallback->coefficients);
  EXPECT_EQ(back.fallback->degree, r.fit.model.fallback->degree);
  EXPECT_EQ(back.fallback->polynomial, r.fit.model.fallback->polynomial);
  // Its degree was the one of 1 to 3 that did best on the held-out frames.
  ASSERT_EQ(r.fallback_degree_rmse_mm.size(), 3u);
  const auto best =
      std::min_element(r.fallback_degree_rmse_mm.begin(), r.fallback_degree_rmse_mm.end());
  EXPECT_EQ(r.fit.model.fallback->degree, 1 + (best - r.fallback_degree_rmse_mm.begin()));
  std::printf("fallback held-out RMS by degree: %.2f %.2f %.2f mm, degree %d chosen\n",
              r.fallback_degree_rmse_mm[0], r.fallback_degree_rmse_mm[1],
              r.fallback_degree_rmse_mm[2], r.fit.model.fallback->degree);
}

// The fallback's degree 3 follows the index's curve from its tip: on a capture it never saw, its
// index flexion (J2, J3 from the fallback alone, as the reduced set streams) is closer to the truth
// than a linear fallback's; and the held-out flexion figures say what a session would see.
TEST(SubjectModel, ADegreeThreeFallbackFollowsTheIndexFlexionBetter) {
  const std::vector<MarkerFrame> rom = RangeOfMotion(7200, 1);
  SubjectModelOptions linear_options, cubic_options;
  linear_options.fallback_degree = 1;
  cubic_options.fallback_degree = 3;
  const SubjectModelResult cubic = FitSubjectModel(rom, cubic_options);
  const SubjectModelResult linear = FitSubjectModel(rom, linear_options);
  ASSERT_TRUE(cubic.fit.model.fallback && linear.fit.model.fallback);
  EXPECT_EQ(cubic.fit.model.fallback->degree, 3);
  EXPECT_EQ(linear.fit.model.fallback->degree, 1);
  auto index_flexion_rmse = [](const RegressionModel& model, const std::vector<MarkerFrame>& fs) {
    double sq = 0;
    int n = 0;
    for (const MarkerFrame& f : fs) {
      const LabelledMarkers truth = ToLabelled(f);
      LabelledMarkers reduced = truth;
      for (int j : {1, 2, 6, 7}) reduced.valid.reset(static_cast<size_t>(j));  // J2 J3 J7 J8
      const JointEstimate e = model.Apply(reduced);
      if (!e.ok) continue;
      LabelledMarkers est = truth;
      for (int joint : {2, 3, 7, 8}) est.Set(joint - 1, e.joint(joint));
      for (int i : {0, 1, 2}) {  // index MP, PIP, DIP
        const double d = FlexionDeg(est, i) - FlexionDeg(truth, i);
        sq += d * d;
        ++n;
      }
    }
    return n > 0 ? std::sqrt(sq / n) : 1e9;
  };
  const std::vector<MarkerFrame> unseen = RangeOfMotion(1200, 2);
  const double c = index_flexion_rmse(cubic.fit.model, unseen);
  const double l = index_flexion_rmse(linear.fit.model, unseen);
  std::printf("unseen capture, index flexion from the fallback: degree 3 %.2f deg, linear %.2f\n",
              c, l);
  EXPECT_LT(c, 0.9 * l);
  for (int i = 0; i < kNumFlexions; ++i) {
    EXPECT_TRUE(std::isfinite(cubic.flexion_rmse_deg[static_cast<size_t>(i)])) << i;
    EXPECT_TRUE(std::isfinite(cubic.fallback_flexion_rmse_deg[static_cast<size_t>(i)])) << i;
  }
  // The main model has the distal directions: its index PIP is closer than the fallback's.
  EXPECT_LT(cubic.flexion_rmse_deg[1], cubic.fallback_flexion_rmse_deg[1]);
  EXPECT_LT(cubic.fallback_flexion_rmse_deg[1], linear.fallback_flexion_rmse_deg[1]);
}

// A short capture (3.3 s at 30 Hz: 70 frames fitted) supports a linear fallback but not the 75 and
// 135 frames of degrees 2 and 3: those are skipped, not fatal. Without held-out frames the
// fallback is linear.
TEST(SubjectModel, AFallbackDegreeTheCaptureCannotSupportIsSkipped) {
  const std::vector<MarkerFrame> every = RangeOfMotion(400, 4);
  std::vector<MarkerFrame> sparse;
  for (size_t i = 0; i < every.size(); i += 4) sparse.push_back(every[i]);
  const SubjectModelResult r = FitSubjectModel(sparse);
  ASSERT_TRUE(r.fit.model.fallback);
  EXPECT_EQ(r.fit.model.fallback->degree, 1);
  ASSERT_EQ(r.fallback_degree_rmse_mm.size(), 3u);
  EXPECT_TRUE(std::isfinite(r.fallback_degree_rmse_mm[0]));
  EXPECT_TRUE(std::isnan(r.fallback_degree_rmse_mm[1]));
  EXPECT_TRUE(std::isnan(r.fallback_degree_rmse_mm[2]));
  EXPECT_EQ(r.fit.model.fallback->coefficients, r.fallback_fit.model.coefficients);

  SubjectModelOptions none_held;
  none_held.holdout = 0.001;  // rounds to no frame held out
  const SubjectModelResult n = FitSubjectModel(sparse, none_held);
  EXPECT_EQ(n.fit.held_out.frames, 0);
  ASSERT_TRUE(n.fit.model.fallback);
  EXPECT_EQ(n.fit.model.fallback->degree, 1);
  EXPECT_EQ(n.fallback_degree_rmse_mm.size(), 1u);
  EXPECT_GT(n.fit.model.fallback->coefficients.cwiseAbs().maxCoeff(), 0.0);  // a fitted model
}

TEST(SubjectModel, ACaptureTooShortOrTooStillIsRefused) {
  EXPECT_NE(ErrorOf([] { FitSubjectModel(RangeOfMotion(240, 3)); }).find("too short"),
            std::string::npos);
  EXPECT_NE(ErrorOf([] { FitSubjectModel(RangeOfMotion(600, 3, true)); }).find("too still"),
            std::string::npos);
}

TEST(SubjectModel, OptionsAreCheckedAndTheBadFieldNamed) {
  EXPECT_EQ(SubjectModelOptions().Check(), "");
  SubjectModelOptions o;
  o.good_r = 1.2;
  EXPECT_EQ(ErrorOf([&] { FitSubjectModel(RangeOfMotion(600, 3), o); }),
            "subject model: good_r must be in [0, 1] (is 1.2)");
}

TEST(SubjectModel, ACaptureOfAnotherMarkerSetNamesTheMissingMarkers) {
  std::vector<MarkerFrame> frames = RangeOfMotion(600, 4);
  for (MarkerFrame& f : frames) f.points.erase(f.points.begin() + 2);  // no J3
  const std::string err = ErrorOf([&] { FitSubjectModel(frames); });
  EXPECT_NE(err.find("never has J3"), std::string::npos) << err;
}

TEST(SubjectModel, AFallbackNeedingMoreMarkersThanTheModelIsRefused) {
  RegressionModel m;
  m.frame = ModelFrame::kHand;
  m.angle_convention = AngleConvention::kNone;
  auto fb = std::make_shared<RegressionModel>();
  fb->frame = ModelFrame::kHand;
  fb->angle_convention = AngleConvention::kUnitVector;
  m.fallback = fb;
  const std::string err =
      ErrorOf([&] { RegressionModel::FromYaml(YamlNode::LoadString(m.ToYamlString(), "m.yaml")); });
  EXPECT_NE(err.find("fallback must need a subset"), std::string::npos) << err;
}

}  // namespace
}  // namespace yubi
