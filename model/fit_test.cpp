#include "model/fit.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>
#include <string>

#include "util/error.h"

namespace yubi {
namespace {

constexpr int kJ1 = 0, kJ2 = 1, kJ3 = 2, kJ4 = 3, kJ5 = 4, kJ6 = 5, kJ7 = 6, kJ8 = 7, kJ9 = 8;

std::string ErrorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

CoefficientMatrix RandomCoefficients(std::mt19937& rng) {
  std::uniform_real_distribution<double> k(-1, 1), constant(-50, 50);
  CoefficientMatrix c;
  for (int r = 0; r < kNumOutputs; ++r) {
    for (int i = 0; i < kNumInputs; ++i) c(r, i) = k(rng);
    c(r, kNumInputs) = constant(rng);
  }
  return c;
}

// Random fingertips whose distal directions stay within a cone, so no raw angle comes near ±180°
// unless `thumb_near_cut`, which points the thumb along −x so that θxy9 crosses the cut all the
// time. Markers are in the model frame of the generated data (world, or the hand's own frame).
LabelledMarkers RandomTips(std::mt19937& rng, bool thumb_near_cut = false) {
  std::uniform_real_distribution<double> pos(-40, 40), n(-0.4, 0.4);
  LabelledMarkers m;
  m.Set(kJ1, Eigen::Vector3d(30 + pos(rng), 150 + pos(rng), 20 + pos(rng)));
  m.Set(kJ9, Eigen::Vector3d(-50 + pos(rng), 90 + pos(rng), 30 + pos(rng)));
  const Eigen::Vector3d d1(1 + n(rng), 0.5 + n(rng), 0.3 + n(rng));
  const Eigen::Vector3d d9 = thumb_near_cut
                                 ? Eigen::Vector3d(-1, n(rng), 0.5 + 0.5 * n(rng))
                                 : Eigen::Vector3d(-0.3 + n(rng), 0.8 + n(rng), 0.5 + n(rng));
  m.Set(kJ2, m.pos[kJ1] - 25 * d1.normalized());
  m.Set(kJ8, m.pos[kJ9] - 25 * d9.normalized());
  return m;
}

// Sets J3, J4, J5, J7 (the outputs that are not also inputs) from a planted model-frame relation.
// J2 and J8 shape the inputs themselves, so their rows cannot be planted; they stay as generated.
void PlantOutputs(const CoefficientMatrix& c, const InputVector& inputs,
                  const Eigen::Isometry3d& world_from_model, LabelledMarkers* m) {
  RegressionModel planted;
  planted.coefficients = c;
  const OutputVector y = planted.Predict(inputs);
  for (int joint : {3, 4, 5, 7}) {
    const int s = OutputSlot(joint);
    m->Set(joint - 1, world_from_model * Eigen::Vector3d(y[OutputRow(0, s)], y[OutputRow(1, s)],
                                                         y[OutputRow(2, s)]));
  }
}

InputVector InputsOf(const LabelledMarkers& m, const FeatureOptions& options = {}) {
  Features f;
  const char* why = "";
  EXPECT_TRUE(ComputeFeatures(options, m, &f, &why)) << why;
  return f.inputs;
}

void ExpectPlantedRowsRecovered(const CoefficientMatrix& want, const CoefficientMatrix& got,
                                std::initializer_list<int> joints, double tol) {
  for (int joint : joints) {
    for (int c = 0; c < 3; ++c) {
      const int r = OutputRow(c, OutputSlot(joint));
      EXPECT_NEAR((want.row(r) - got.row(r)).cwiseAbs().maxCoeff(), 0.0, tol)
          << CoordName(c) << joint << "\nwant " << want.row(r) << "\ngot  " << got.row(r);
    }
  }
}

TEST(SolveLeastSquares, RecoversAPlantedRelationExactly) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> in(-100, 100);
  const CoefficientMatrix c = RandomCoefficients(rng);
  const int n = 200;
  Eigen::MatrixXd x(n, kNumInputs), y(n, kNumOutputs);
  RegressionModel planted;
  planted.coefficients = c;
  for (int r = 0; r < n; ++r) {
    InputVector v;
    for (int i = 0; i < kNumInputs; ++i) v[i] = in(rng);
    x.row(r) = v.transpose();
    y.row(r) = planted.Predict(v).transpose();
  }
  std::vector<std::string> warnings;
  const CoefficientMatrix got = SolveLeastSquares(x, y, &warnings);
  EXPECT_NEAR((got - c).cwiseAbs().maxCoeff(), 0.0, 1e-9);
  EXPECT_TRUE(warnings.empty());
}

TEST(Fit, RecoversAPlantedRelationInTheWorldFrame) {
  std::mt19937 rng(2);
  const CoefficientMatrix c = RandomCoefficients(rng);
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 300; ++i) {
    LabelledMarkers m = RandomTips(rng);
    m.Set(kJ6, {0, 0, 0});
    PlantOutputs(c, InputsOf(m), Eigen::Isometry3d::Identity(), &m);
    frames.push_back(m);
  }
  const FitResult res = Fit(frames, FitOptions());
  EXPECT_EQ(res.frames_usable, 300);
  EXPECT_EQ(res.fit_frames.size(), 300u);
  ExpectPlantedRowsRecovered(c, res.model.coefficients, {3, 4, 5, 7}, 1e-9);
  for (int joint : {3, 4, 5, 7}) {
    for (int coord = 0; coord < 3; ++coord) {
      const CoordinateStats& st = res.fitted.stats[OutputRow(coord, OutputSlot(joint))];
      EXPECT_NEAR(st.r, 1.0, 1e-12);
      EXPECT_NEAR(st.r2, 1.0, 1e-12);
      EXPECT_NEAR(st.rmse_mm, 0.0, 1e-9);
    }
  }
  // No angle came near the cut, so none needed wrapping.
  for (int a = 0; a < kNumAngles; ++a) {
    EXPECT_EQ(res.cut_crossings[a], 0);
    EXPECT_EQ(res.wrapped_jumps[a], 0);
  }
  ASSERT_TRUE(res.model.fit_info.node().IsMap());
  EXPECT_EQ(res.model.fit_info.node()["frames_fit"].as<int>(), 300);
}

TEST(Fit, RecoversAPlantedRelationInTheWristFrame) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> wrist(-200, 200);
  const CoefficientMatrix c = RandomCoefficients(rng);
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 200; ++i) {
    LabelledMarkers local = RandomTips(rng);  // wrist-frame positions
    const Eigen::Vector3d j6(wrist(rng), wrist(rng), wrist(rng));
    Eigen::Isometry3d world_from_wrist = Eigen::Isometry3d::Identity();
    world_from_wrist.translation() = j6;
    PlantOutputs(c, InputsOf(local), Eigen::Isometry3d::Identity(), &local);
    LabelledMarkers m;
    for (int j = 0; j < kNumJoints; ++j)
      if (local.Has(j)) m.Set(j, world_from_wrist * local.pos[j]);
    m.Set(kJ6, j6);
    frames.push_back(m);
  }
  FitOptions options;
  options.frame = ModelFrame::kWrist;
  const FitResult res = Fit(frames, options);
  EXPECT_EQ(res.model.frame, ModelFrame::kWrist);
  ExpectPlantedRowsRecovered(c, res.model.coefficients, {3, 4, 5, 7}, 1e-9);
}

TEST(Fit, RecoversAPlantedRelationInTheHandFrame) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  const CoefficientMatrix c = RandomCoefficients(rng);
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 200; ++i) {
    // Generated in the hand's own frame: J6 at the origin, J4 on +x, J5 in the xy plane (y > 0).
    LabelledMarkers local = RandomTips(rng);
    local.Set(kJ6, {0, 0, 0});
    local.Set(kJ4, {80 + 5 * u(rng), 0, 0});
    local.Set(kJ5, {20 + 5 * u(rng), 30 + 5 * u(rng), 0});
    PlantOutputs(c, InputsOf(local), Eigen::Isometry3d::Identity(), &local);
    local.Set(kJ4, {80 + 5 * u(rng), 0, 0});  // PlantOutputs set J4, J5; put the frame back
    local.Set(kJ5, {20 + 5 * u(rng), 30 + 5 * u(rng), 0});
    // Anywhere in the world, in any orientation.
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() =
        Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 300;
    LabelledMarkers m;
    for (int j = 0; j < kNumJoints; ++j)
      if (local.Has(j)) m.Set(j, pose * local.pos[j]);
    frames.push_back(m);
  }
  FitOptions options;
  options.frame = ModelFrame::kHand;
  const FitResult res = Fit(frames, options);
  ExpectPlantedRowsRecovered(c, res.model.coefficients, {3, 7}, 1e-9);
}

TEST(Fit, AngleAcrossTheCutIsWrappedAroundItsCentre) {
  // θxy9 lives around 180°; the planted relation uses its continuous value in (90, 270).
  std::mt19937 rng(5);
  const CoefficientMatrix c = RandomCoefficients(rng);
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 300; ++i) {
    LabelledMarkers m = RandomTips(rng, /*thumb_near_cut=*/true);
    m.Set(kJ6, {0, 0, 0});
    InputVector in = InputsOf(m);
    in[9] = WrapDegrees(in[9], 180);
    PlantOutputs(c, in, Eigen::Isometry3d::Identity(), &m);
    frames.push_back(m);
  }
  const FitResult res = Fit(frames, FitOptions());
  EXPECT_GT(res.cut_crossings[3], 10);  // txy9 crossed the cut often ...
  EXPECT_EQ(res.wrapped_jumps[3], 0);   // ... but not after centring
  const double center = res.model.angle_center_deg[3];
  EXPECT_NEAR(std::abs(center), 180, 20);
  // A centre just below −180's side of the cut (e.g. −179.6) puts the continuous angles 360° lower
  // than the planted ones, which only moves the constant: k13 − k10 · shift.
  CoefficientMatrix want = c;
  const double shift = WrapDegrees(180, center) - 180;
  want.col(kNumInputs) -= shift * c.col(9);
  ExpectPlantedRowsRecovered(want, res.model.coefficients, {3, 4, 5, 7}, 1e-9);
  bool warned = false;
  for (const auto& w : res.warnings) warned = warned || w.find("txy9 crosses") != std::string::npos;
  EXPECT_TRUE(warned);
  // The saved model reproduces the fit on a frame just across the cut from its centre.
  const JointEstimate e = res.model.Apply(frames[0]);
  ASSERT_TRUE(e.ok);
  EXPECT_NEAR((e.joint(3) - frames[0].pos[kJ3]).norm(), 0.0, 1e-8);
}

TEST(CompareSeries, HandComputedExample) {
  const CoordinateStats st = CompareSeries({1, 2, 3, 4}, {1.1, 1.9, 3.2, 3.8});
  // SS_tot = 5, SS_res = 0.1; cov = 4.7, SS_est = 4.5.
  EXPECT_NEAR(st.r2, 1 - 0.1 / 5, 1e-12);
  EXPECT_NEAR(st.r, 4.7 / std::sqrt(5 * 4.5), 1e-12);
  EXPECT_NEAR(st.rmse_mm, std::sqrt(0.1 / 4), 1e-12);
  EXPECT_TRUE(std::isnan(CompareSeries({2, 2, 2}, {1, 2, 3}).r2));  // nothing to explain
  EXPECT_TRUE(std::isnan(CompareSeries({1}, {1}).r));
}

// R and R² of Fit and Evaluate against a direct computation on noisy data, with a hold-out.
TEST(Fit, RAndR2EqualADirectComputation) {
  std::mt19937 rng(6);
  std::normal_distribution<double> noise(0, 2);
  const CoefficientMatrix c = RandomCoefficients(rng);
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 200; ++i) {
    LabelledMarkers m = RandomTips(rng);
    PlantOutputs(c, InputsOf(m), Eigen::Isometry3d::Identity(), &m);
    for (int j : {kJ3, kJ4, kJ5, kJ7})
      m.pos[j] += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    frames.push_back(m);
  }
  FitOptions options;
  options.holdout = 0.3;
  const FitResult res = Fit(frames, options);
  ASSERT_EQ(res.fit_frames.size(), 140u);
  ASSERT_EQ(res.holdout_frames.size(), 60u);
  EXPECT_EQ(res.holdout_frames.front(), 140u);  // the last 30 %, in order
  EXPECT_EQ(res.holdout_frames.back(), 199u);
  EXPECT_EQ(res.fitted.frames, 140);
  EXPECT_EQ(res.held_out.frames, 60);

  for (bool held : {false, true}) {
    const auto& index = held ? res.holdout_frames : res.fit_frames;
    const Evaluation& e = held ? res.held_out : res.fitted;
    for (int joint : kOutputJoints) {
      for (int coord = 0; coord < 3; ++coord) {
        // Direct: the estimate from the coefficients and the features, in plain loops.
        const int row = OutputRow(coord, OutputSlot(joint));
        const size_t n = index.size();
        Eigen::VectorXd meas(n), est(n);
        for (size_t i = 0; i < n; ++i) {
          const LabelledMarkers& m = frames[index[i]];
          const InputVector in = InputsOf(m);
          double sum = res.model.coefficients(row, 12);
          for (int k = 0; k < 12; ++k) sum += res.model.coefficients(row, k) * in[k];
          meas[i] = m.pos[joint - 1][coord];
          est[i] = sum;
        }
        const Eigen::VectorXd dm = meas.array() - meas.mean();
        const Eigen::VectorXd de = est.array() - est.mean();
        const double r = dm.dot(de) / (dm.norm() * de.norm());
        const double r2 = 1 - (meas - est).squaredNorm() / dm.squaredNorm();
        EXPECT_NEAR(e.stats[row].r, r, 1e-9) << CoordName(coord) << joint << " held " << held;
        EXPECT_NEAR(e.stats[row].r2, r2, 1e-9) << CoordName(coord) << joint << " held " << held;
        // On its own frames, a least-squares fit with a constant has R² = R².
        if (!held) {
          EXPECT_NEAR(e.stats[row].r2, r * r, 1e-9);
        }
      }
    }
  }
  // Evaluate gives the same for the same frames.
  std::vector<LabelledMarkers> held_frames;
  for (size_t i : res.holdout_frames) held_frames.push_back(frames[i]);
  const Evaluation again = Evaluate(res.model, held_frames);
  for (int r = 0; r < kNumOutputs; ++r) EXPECT_EQ(again.stats[r].r2, res.held_out.stats[r].r2);

  const nlohmann::json j = EvaluationToJson(res.held_out);
  EXPECT_EQ(j["frames"], 60);
  ASSERT_EQ(j["coords"].size(), 18u);
  EXPECT_EQ(j["coords"][0]["joint"], 2);
  EXPECT_EQ(j["coords"][0]["coord"], "x");
  EXPECT_EQ(j["coords"][3]["name"], "index_pip");
}

std::vector<LabelledMarkers> CompleteFrames(int n, unsigned seed) {
  std::mt19937 rng(seed);
  const CoefficientMatrix c = RandomCoefficients(rng);
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < n; ++i) {
    LabelledMarkers m = RandomTips(rng);
    m.Set(kJ6, {0, 0, 0});
    PlantOutputs(c, InputsOf(m), Eigen::Isometry3d::Identity(), &m);
    frames.push_back(m);
  }
  return frames;
}

TEST(Fit, MissingFingertipMarkersGiveAClearError) {
  for (int j : {kJ1, kJ2, kJ8, kJ9}) {
    auto frames = CompleteFrames(100, 7);
    for (auto& m : frames) m.valid.reset(j);
    const std::string err = ErrorOf([&] { Fit(frames, FitOptions()); });
    EXPECT_NE(err.find("no frame has every marker the fit needs"), std::string::npos) << err;
    EXPECT_NE(err.find(std::string(JointDescription(j)) + " in 100 frames"), std::string::npos)
        << err;
  }
  // The wrist frame also needs J6.
  auto frames = CompleteFrames(100, 8);
  for (auto& m : frames) m.valid.reset(kJ6);
  FitOptions wrist;
  wrist.frame = ModelFrame::kWrist;
  const std::string err = ErrorOf([&] { Fit(frames, wrist); });
  EXPECT_NE(err.find("J6 (wrist) in 100 frames"), std::string::npos) << err;
}

TEST(Fit, TooFewFramesGiveAClearError) {
  const auto frames = CompleteFrames(20, 9);
  std::string err = ErrorOf([&] { Fit(frames, FitOptions()); });
  EXPECT_NE(err.find("too few frames: 20 frames, all with every marker the fit needs"),
            std::string::npos)
      << err;
  EXPECT_EQ(err.find("20 of 20"), std::string::npos) << err;
  EXPECT_NE(err.find("at least 39"), std::string::npos) << err;
  // Enough frames, but not after the hold-out.
  const auto more = CompleteFrames(50, 9);
  FitOptions options;
  options.holdout = 0.5;
  err = ErrorOf([&] { Fit(more, options); });
  EXPECT_NE(err.find("25 after holding out 50 %"), std::string::npos) << err;
  EXPECT_NE(ErrorOf([] { Fit({}, FitOptions()); }).find("no frames"), std::string::npos);
  options.holdout = 1.5;
  EXPECT_EQ(ErrorOf([&] { Fit(more, options); }), "fit: holdout must be in [0, 0.9] (is 1.5)");
  options.holdout = 0;
  options.segment_starts = {30, 10};
  EXPECT_EQ(options.Check(), "segment_starts must be ascending");
  EXPECT_EQ(FitOptions().Check(), "");
}

TEST(Fit, SomeFramesMissingAreSkippedWithAWarning) {
  auto frames = CompleteFrames(100, 10);
  for (int i = 0; i < 100; i += 10) frames[i].valid.reset(kJ3);
  const FitResult res = Fit(frames, FitOptions());
  EXPECT_EQ(res.frames_usable, 90);
  ASSERT_FALSE(res.warnings.empty());
  EXPECT_NE(res.warnings[0].find("J3 (index PIP) in 10 frames"), std::string::npos)
      << res.warnings[0];
}

TEST(Fit, RankDeficientDesignGivesAClearError) {
  // The index tip never moves in depth: z1 is constant, indistinguishable from the constant term.
  auto frames = CompleteFrames(100, 11);
  for (auto& m : frames) {
    const Eigen::Vector3d shift(0, 0, 5 - m.pos[kJ1].z());
    m.pos[kJ1] += shift;
    m.pos[kJ2] += shift;  // keep the index direction
  }
  const std::string err = ErrorOf([&] { Fit(frames, FitOptions()); });
  EXPECT_NE(err.find("rank-deficient (rank 12 of 13)"), std::string::npos) << err;
  EXPECT_TRUE(err.find("z1") != std::string::npos || err.find("the constant") != std::string::npos)
      << err;
}

TEST(SolveLeastSquares, RankDeficiencyNamesTheInputsThatNeverChangeFirst) {
  std::mt19937 rng(21);
  std::uniform_real_distribution<double> in(-100, 100);
  const int n = 100;
  Eigen::MatrixXd x(n, kNumInputs), y = Eigen::MatrixXd::Zero(n, kNumOutputs);
  for (int r = 0; r < n; ++r) {
    for (int i = 0; i < kNumInputs; ++i) x(r, i) = in(rng);
    x(r, 2) = 5;            // z1 never changes
    x(r, 7) = 2 * x(r, 6);  // y9 follows x9
  }
  const std::string err = ErrorOf([&] { SolveLeastSquares(x, y, nullptr); });
  EXPECT_NE(err.find("rank-deficient (rank 11 of 13) over these 100 frames"), std::string::npos)
      << err;
  const size_t never = err.find("z1 never changes");
  const size_t combination = err.find("a linear combination of the other inputs");
  ASSERT_NE(never, std::string::npos) << err;
  ASSERT_NE(combination, std::string::npos) << err;
  EXPECT_LT(never, combination) << err;
  const std::string dependent = err.substr(never, combination - never);
  EXPECT_TRUE(dependent.find("x9") != std::string::npos ||
              dependent.find("y9") != std::string::npos)
      << err;
  EXPECT_EQ(dependent.find("the constant is"), std::string::npos) << err;

  // Inputs that are zero throughout, named with the convention's names.
  Eigen::MatrixXd z = x;
  z.col(2).setRandom();
  z.col(7).setRandom();
  z.col(5).setZero();
  z.col(11).setZero();
  const std::string zero =
      ErrorOf([&] { SolveLeastSquares(z, y, nullptr, InputNames(AngleConvention::kUnitVector)); });
  EXPECT_NE(zero.find("inputs dz1, dz9 are zero in every frame"), std::string::npos) << zero;
  z.col(11).setRandom();
  EXPECT_NE(ErrorOf([&] {
              SolveLeastSquares(z, y, nullptr);
            }).find("input tyz1 is zero in every frame, so its coefficient is undetermined"),
            std::string::npos);
}

// The hand-frame fit with the unit-vector inputs: exact for a planted relation, nothing wrapped,
// and the outputs that define the frame flagged rather than scored.
TEST(Fit, UnitVectorRecoversAPlantedRelationInTheHandFrame) {
  std::mt19937 rng(22);
  std::uniform_real_distribution<double> u(-1, 1);
  CoefficientMatrix c = RandomCoefficients(rng);
  for (int k : kAngleInputs) c.col(k) *= 30;  // mm per unit of direction
  const FeatureOptions local_options{ModelFrame::kWorld, AngleConvention::kUnitVector};
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 200; ++i) {
    LabelledMarkers local = RandomTips(rng);
    local.Set(kJ6, {0, 0, 0});
    PlantOutputs(c, InputsOf(local, local_options), Eigen::Isometry3d::Identity(), &local);
    local.Set(kJ4, {80 + 5 * u(rng), 0, 0});
    local.Set(kJ5, {20 + 5 * u(rng), 30 + 5 * u(rng), 0});
    Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
    pose.linear() =
        Eigen::Quaterniond(u(rng), u(rng), u(rng), u(rng)).normalized().toRotationMatrix();
    pose.translation() = Eigen::Vector3d(u(rng), u(rng), u(rng)) * 300;
    LabelledMarkers m;
    for (int j = 0; j < kNumJoints; ++j)
      if (local.Has(j)) m.Set(j, pose * local.pos[j]);
    frames.push_back(m);
  }
  FitOptions options;
  options.frame = ModelFrame::kHand;
  options.angles = AngleConvention::kUnitVector;
  options.holdout = 0.2;
  const FitResult res = Fit(frames, options);
  EXPECT_EQ(res.model.angle_convention, AngleConvention::kUnitVector);
  ExpectPlantedRowsRecovered(c, res.model.coefficients, {3, 7}, 1e-9);
  for (int a = 0; a < kNumAngles; ++a) {
    EXPECT_EQ(res.model.angle_center_deg[a], 0.0);
    EXPECT_EQ(res.cut_crossings[a], 0);
  }
  for (const auto& w : res.warnings) EXPECT_EQ(w.find("angle"), std::string::npos) << w;
  EXPECT_NE(res.model.description.find("unit_vector"), std::string::npos);
  const std::string text = res.model.ToYamlString();
  EXPECT_NE(text.find("dx1, dy1, dz1"), std::string::npos);

  for (const Evaluation* e : {&res.fitted, &res.held_out}) {
    EXPECT_EQ(e->frame, ModelFrame::kHand);
    EXPECT_EQ(e->defines_frame, FrameDefinedOutputs(ModelFrame::kHand));
    for (int joint : {3, 7}) {
      for (int coord = 0; coord < 3; ++coord) {
        const int r = OutputRow(coord, OutputSlot(joint));
        EXPECT_NEAR(e->model_stats[r].r, 1.0, 1e-9);
        EXPECT_NEAR(e->model_stats[r].rmse_mm, 0.0, 1e-8);
      }
    }
    // J4 y, z and J5 z are not scored in the model frame; J4 x (its distance from the wrist) is.
    for (int r = 0; r < kNumOutputs; ++r) {
      if (e->defines_frame.test(r)) {
        EXPECT_TRUE(std::isnan(e->model_stats[r].r));
        EXPECT_TRUE(std::isnan(e->model_stats[r].rmse_mm));
      }
    }
    EXPECT_TRUE(std::isfinite(e->model_stats[OutputRow(0, OutputSlot(4))].rmse_mm));
  }
  const nlohmann::json j = EvaluationToJson(res.held_out);
  EXPECT_EQ(j["frame"], "hand");
  ASSERT_TRUE(j["model_frame"].is_object());
  EXPECT_EQ(j["model_frame"]["frame"], "hand");
  const auto& mc = j["model_frame"]["coords"];
  ASSERT_EQ(mc.size(), 18u);
  // Table 2 order: joint, then x, y, z; J4 is the third joint.
  EXPECT_EQ(mc[7]["joint"], 4);
  EXPECT_EQ(mc[7]["coord"], "y");
  EXPECT_EQ(mc[7]["defines_frame"], true);
  EXPECT_TRUE(mc[7]["R"].is_null());
  EXPECT_TRUE(mc[7]["rmse_mm"].is_null());
  EXPECT_EQ(mc[8]["defines_frame"], true);           // J4 z
  EXPECT_EQ(mc[11]["defines_frame"], true);          // J5 z
  EXPECT_EQ(mc[6]["defines_frame"], false);          // J4 x
  EXPECT_EQ(mc[10]["defines_frame"], false);         // J5 y
  EXPECT_NEAR(mc[3]["R"].get<double>(), 1.0, 1e-9);  // J3 x
  // World rows: J4 and J5 define the frame, so their world estimates lean on their measurements.
  const auto& wc = j["coords"];
  for (int i = 0; i < 18; ++i) EXPECT_EQ(wc[i]["frame_marker"], i >= 6 && i < 12) << i;
  // The fit section of the model file has the model-frame tables too.
  const YAML::Node info = res.model.fit_info.node();
  EXPECT_EQ(info["fitted"]["model_frame"]["frame"].as<std::string>(), "hand");
  EXPECT_EQ(info["fitted"]["model_frame"]["R"]["y"][4].as<std::string>(), "defines the frame");
}

// A fingertip direction that sweeps round (here the index tip turning about the z axis, so θxy
// covers the whole circle): the plane angles cannot follow it, the unit vector can.
TEST(Fit, UnitVectorFollowsASweepThatDefeatsThePlaneAngles) {
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> phi(-179, 179), n(-0.2, 0.2);
  CoefficientMatrix c = RandomCoefficients(rng);
  for (int k : kAngleInputs) c.col(k) *= 30;
  const FeatureOptions unit{ModelFrame::kWorld, AngleConvention::kUnitVector};
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 400; ++i) {
    LabelledMarkers m = RandomTips(rng);
    const double p = phi(rng) * M_PI / 180;
    const Eigen::Vector3d d1(std::cos(p), std::sin(p), 0.3 + n(rng));
    m.Set(kJ2, m.pos[kJ1] - 25 * d1.normalized());
    PlantOutputs(c, InputsOf(m, unit), Eigen::Isometry3d::Identity(), &m);
    frames.push_back(m);
  }
  const FitResult angles = Fit(frames, FitOptions());
  EXPECT_GT(angles.wrapped_jumps[0], 10);  // txy1
  bool warned = false;
  for (const auto& w : angles.warnings) {
    if (w.find("txy1 spans the whole circle") == std::string::npos) continue;
    warned = true;
    EXPECT_NE(w.find("--angles unit_vector"), std::string::npos) << w;
    EXPECT_EQ(w.find("try another angle convention"), std::string::npos) << w;
  }
  EXPECT_TRUE(warned);
  FitOptions options;
  options.angles = AngleConvention::kUnitVector;
  const FitResult res = Fit(frames, options);
  ExpectPlantedRowsRecovered(c, res.model.coefficients, {3, 4, 5, 7}, 1e-9);
  double worst_angles = 0, worst_unit = 0;
  for (int coord = 0; coord < 3; ++coord) {
    const int r = OutputRow(coord, OutputSlot(3));
    worst_angles = std::max(worst_angles, angles.fitted.stats[r].rmse_mm);
    worst_unit = std::max(worst_unit, res.fitted.stats[r].rmse_mm);
  }
  EXPECT_GT(worst_angles, 1.0);
  EXPECT_LT(worst_unit, 1e-8);
}

MarkerFrame Stamp(int64_t frame, int64_t timestamp_ns) {
  MarkerFrame f;
  f.frame = frame;
  f.timestamp_ns = timestamp_ns;
  return f;
}

TEST(FindSegments, SplitsAtResetsAndGaps) {
  constexpr int64_t kPeriod = 8333333;  // 120 Hz
  std::vector<MarkerFrame> frames;
  for (int i = 0; i < 100; ++i) frames.push_back(Stamp(i, i * kPeriod));
  EXPECT_EQ(FindSegments(frames), std::vector<size_t>({0}));
  // Dropped frames (a gap of 3 frame numbers and periods) do not start a segment.
  std::vector<MarkerFrame> dropped = frames;
  dropped.erase(dropped.begin() + 40, dropped.begin() + 42);
  EXPECT_EQ(FindSegments(dropped), std::vector<size_t>({0}));
  // A second recording appended: frame numbers and timestamps start over.
  std::vector<MarkerFrame> joined = frames;
  for (int i = 0; i < 50; ++i) joined.push_back(Stamp(i, i * kPeriod));
  EXPECT_EQ(FindSegments(joined), std::vector<size_t>({0, 100}));
  // A gap of 11 frame numbers (timestamps with it), and one in timestamps alone.
  std::vector<MarkerFrame> gaps = frames;
  for (int i = 0; i < 50; ++i) gaps.push_back(Stamp(110 + i, (110 + i) * kPeriod));
  for (int i = 0; i < 50; ++i) gaps.push_back(Stamp(160 + i, (160 + i) * kPeriod + 1000000000));
  EXPECT_EQ(FindSegments(gaps), std::vector<size_t>({0, 100, 150}));
  // The threshold is in frame periods: a gap of 11 is fine at 20.
  EXPECT_EQ(FindSegments(gaps, 20), std::vector<size_t>({0, 150}));
  EXPECT_EQ(FindSegments(gaps, 0), std::vector<size_t>({0}));
  // A file of every 20th frame has steps of 20 throughout: no gaps.
  std::vector<MarkerFrame> sparse;
  for (int i = 0; i < 30; ++i) sparse.push_back(Stamp(20 * i, 20 * i * kPeriod));
  EXPECT_EQ(FindSegments(sparse), std::vector<size_t>({0}));
  // Without timestamps (all 0) the frame numbers alone decide.
  std::vector<MarkerFrame> untimed;
  for (int i = 0; i < 30; ++i) untimed.push_back(Stamp(i < 20 ? i : i + 100, 0));
  EXPECT_EQ(FindSegments(untimed), std::vector<size_t>({0, 20}));
  EXPECT_TRUE(FindSegments({}).empty());
}

TEST(Fit, HoldsOutTheEndOfEachSegment) {
  const auto frames = CompleteFrames(160, 24);
  FitOptions options;
  options.holdout = 0.25;
  options.segment_starts = {100};
  const FitResult res = Fit(frames, options);
  ASSERT_EQ(res.segments.size(), 2u);
  EXPECT_EQ(res.segments[0].begin, 0u);
  EXPECT_EQ(res.segments[0].end, 100u);
  EXPECT_EQ(res.segments[0].fit, 75);
  EXPECT_EQ(res.segments[0].held_out, 25);
  EXPECT_EQ(res.segments[1].begin, 100u);
  EXPECT_EQ(res.segments[1].end, 160u);
  EXPECT_EQ(res.segments[1].fit, 45);
  EXPECT_EQ(res.segments[1].held_out, 15);
  std::vector<size_t> want_hold, want_fit;
  for (size_t i = 0; i < 160; ++i)
    (i % 100 >= (i < 100 ? 75u : 45u) ? want_hold : want_fit).push_back(i);
  EXPECT_EQ(res.holdout_frames, want_hold);
  EXPECT_EQ(res.fit_frames, want_fit);
  EXPECT_EQ(res.held_out.frames, 40);
  EXPECT_EQ(res.model.fit_info.node()["segments"].as<int>(), 2);

  // Unusable frames count per segment: 20 of the second segment's frames lack J3.
  auto holes = frames;
  for (size_t i = 100; i < 120; ++i) holes[i].valid.reset(kJ3);
  const FitResult h = Fit(holes, options);
  EXPECT_EQ(h.segments[1].usable, 40);
  EXPECT_EQ(h.segments[1].held_out, 10);
  EXPECT_EQ(h.holdout_frames.front(), 75u);
  EXPECT_EQ(h.holdout_frames[25], 150u);

  // A one-frame segment cannot be split: said so.
  options.segment_starts = {100, 159};
  const FitResult tiny = Fit(frames, options);
  ASSERT_EQ(tiny.segments.size(), 3u);
  EXPECT_EQ(tiny.segments[2].held_out, 0);
  bool warned = false;
  for (const auto& w : tiny.warnings)
    warned = warned || (w.find("segment 3") != std::string::npos &&
                        w.find("none held out") != std::string::npos);
  EXPECT_TRUE(warned);
  // Without segments, the old rule: the last 25 % of everything.
  options.segment_starts.clear();
  const FitResult one = Fit(frames, options);
  ASSERT_EQ(one.segments.size(), 1u);
  EXPECT_EQ(one.holdout_frames.front(), 120u);
  options.segment_starts = {100, 50};
  EXPECT_EQ(ErrorOf([&] { Fit(frames, options); }), "fit: segment_starts must be ascending");
}

// For the wrist frame the world-frame R is dominated by the wrist's own travel; the model-frame R
// scores the finger movement alone, and equals a direct computation on J − J6.
TEST(Fit, ModelFrameStatsScoreTheFingerMovementAlone) {
  std::mt19937 rng(25);
  std::uniform_real_distribution<double> wrist(-200, 200);
  std::normal_distribution<double> noise(0, 10);
  const CoefficientMatrix c = RandomCoefficients(rng);
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 200; ++i) {
    LabelledMarkers local = RandomTips(rng);
    PlantOutputs(c, InputsOf(local), Eigen::Isometry3d::Identity(), &local);
    local.pos[kJ3] += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    const Eigen::Vector3d j6(wrist(rng), wrist(rng), wrist(rng));
    LabelledMarkers m;
    for (int j = 0; j < kNumJoints; ++j)
      if (local.Has(j)) m.Set(j, local.pos[j] + j6);
    m.Set(kJ6, j6);
    frames.push_back(m);
  }
  FitOptions options;
  options.frame = ModelFrame::kWrist;
  const FitResult res = Fit(frames, options);
  EXPECT_TRUE(res.fitted.defines_frame.none());
  for (int coord = 0; coord < 3; ++coord) {
    const int r = OutputRow(coord, OutputSlot(3));
    std::vector<double> meas, est;
    for (const LabelledMarkers& m : frames) {
      const JointEstimate e = res.model.Apply(m);
      meas.push_back(m.pos[kJ3][coord] - m.pos[kJ6][coord]);
      est.push_back(e.joint(3)[coord] - m.pos[kJ6][coord]);
    }
    const CoordinateStats direct = CompareSeries(meas, est);
    EXPECT_NEAR(res.fitted.model_stats[r].r, direct.r, 1e-9);
    EXPECT_NEAR(res.fitted.model_stats[r].r2, direct.r2, 1e-9);
    EXPECT_NEAR(res.fitted.model_stats[r].rmse_mm, direct.rmse_mm, 1e-9);
    // The same error, but the world-frame series also carries the wrist's ±200 mm.
    EXPECT_NEAR(res.fitted.stats[r].rmse_mm, direct.rmse_mm, 1e-9);
    EXPECT_GT(res.fitted.stats[r].r2, 0.98);
    EXPECT_LT(res.fitted.model_stats[r].r2, res.fitted.stats[r].r2 - 0.03);
  }
  const nlohmann::json j = EvaluationToJson(res.fitted);
  EXPECT_EQ(j["model_frame"]["frame"], "wrist");
  for (const auto& row : j["model_frame"]["coords"]) EXPECT_EQ(row["defines_frame"], false);

  // A world-frame model: the model frame is the world, and JSON has no separate table.
  const FitResult world = Fit(CompleteFrames(100, 26), FitOptions());
  for (int r = 0; r < kNumOutputs; ++r)
    EXPECT_EQ(world.fitted.model_stats[r].rmse_mm, world.fitted.stats[r].rmse_mm);
  EXPECT_TRUE(EvaluationToJson(world.fitted)["model_frame"].is_null());
  EXPECT_FALSE(world.model.fit_info.node()["fitted"]["model_frame"].IsDefined());
}

// A curved relation: J3 and J7 planted as a degree-3 model of the tip positions (hand frame, no
// direction inputs). A degree-3 fit recovers every coefficient; a linear fit cannot follow it.
TEST(Fit, DegreeThreeRecoversAPlantedCurvedRelation) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> u(-1, 1);
  RegressionModel planted;
  planted.frame = ModelFrame::kHand;
  planted.angle_convention = AngleConvention::kNone;
  planted.degree = 3;
  planted.coefficients = RandomCoefficients(rng);
  for (int r = 0; r < kNumOutputs; ++r)
    for (int k : {3, 4, 5, 9, 10, 11}) planted.coefficients(r, k) = 0.0;  // no direction inputs
  planted.polynomial.setZero(kNumOutputs, NumPolynomialTerms(3));
  for (int r = 0; r < kNumOutputs; ++r)
    for (int k = 0; k < planted.polynomial.cols(); ++k) planted.polynomial(r, k) = 5 * u(rng);
  std::vector<LabelledMarkers> frames;
  for (int i = 0; i < 400; ++i) {
    LabelledMarkers m = RandomTips(rng);
    m.Set(kJ6, {0, 0, 0});
    m.Set(kJ4, {80, 0, 0});
    m.Set(kJ5, {20, 30, 0});
    const OutputVector y = planted.Predict(InputsOf(m, planted.feature_options()));
    for (int joint : {2, 3, 7, 8}) {
      const int s = OutputSlot(joint);
      m.Set(joint - 1, Eigen::Vector3d(y[OutputRow(0, s)], y[OutputRow(1, s)], y[OutputRow(2, s)]));
    }
    frames.push_back(m);
  }
  FitOptions options;
  options.frame = ModelFrame::kHand;
  options.angles = AngleConvention::kNone;
  options.degree = 3;
  const FitResult res = Fit(frames, options);
  EXPECT_EQ(res.model.degree, 3);
  ExpectPlantedRowsRecovered(planted.coefficients, res.model.coefficients, {2, 3, 7, 8}, 1e-6);
  ASSERT_EQ(res.model.polynomial.cols(), planted.polynomial.cols());
  for (int joint : {2, 3, 7, 8})
    for (int c = 0; c < 3; ++c) {
      const int r = OutputRow(c, OutputSlot(joint));
      EXPECT_NEAR((res.model.polynomial.row(r) - planted.polynomial.row(r)).cwiseAbs().maxCoeff(),
                  0.0, 1e-6)
          << CoordName(c) << joint;
    }
  EXPECT_LT(res.fitted.model_stats[OutputRow(1, OutputSlot(3))].rmse_mm, 1e-6);
  // Saved and read back, the model gives the same estimates.
  const RegressionModel back =
      RegressionModel::FromYaml(YamlNode::LoadString(res.model.ToYamlString(), "c.yaml"));
  const JointEstimate a = res.model.Apply(frames[7]), b = back.Apply(frames[7]);
  ASSERT_TRUE(a.ok && b.ok);
  EXPECT_EQ(a.joint(3), b.joint(3));
  EXPECT_NEAR((a.joint(7) - frames[7].pos[kJ7]).norm(), 0.0, 1e-6);

  // The linear fit of the same frames misses the curve by far.
  options.degree = 1;
  const FitResult linear = Fit(frames, options);
  EXPECT_GT(linear.fitted.model_stats[OutputRow(1, OutputSlot(3))].rmse_mm, 1.0);

  // Each of the 45 coefficients of degree 3 needs its frames.
  std::vector<LabelledMarkers> few(frames.begin(), frames.begin() + 100);
  options.degree = 3;
  EXPECT_NE(
      ErrorOf([&] { Fit(few, options); }).find("at least 135 (3 per coefficient, 45 coefficients)"),
      std::string::npos)
      << ErrorOf([&] { Fit(few, options); });
  options.degree = 5;
  EXPECT_NE(ErrorOf([&] { Fit(frames, options); }).find("degree must be in [1, 4] (is 5)"),
            std::string::npos)
      << ErrorOf([&] { Fit(frames, options); });
}

}  // namespace
}  // namespace yubi
