#include "calibration/ground.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>

#include "sim/synth.h"
#include "sim/testing/calibration_testing.h"
#include "tracking/calibration_input.h"

namespace yubi {
namespace {

using testing::CompareRigs;
using testing::ConfigRig;

Eigen::Isometry3d SomePose() {
  // Where a wand calibration leaves the world: camera 0's frame, say.
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.3, -1, 0.4).normalized()).toRotationMatrix();
  t.translation() = Eigen::Vector3d(120, -340, 910);
  return t;
}

TEST(Ground, IdentifiesTheLFrameAmongStrays) {
  const LFrameGeometry l;
  ASSERT_EQ(l.Check(), "");
  const Eigen::Isometry3d pose = SomePose();
  std::vector<Eigen::Vector3d> pts = {{5, 5, 5}, {300, 20, -40}, {-200, 90, 10}};
  std::vector<int> where;
  for (const auto& m : l.markers) {
    where.push_back(static_cast<int>(pts.size()));
    pts.push_back(pose * m);
  }
  // Shuffle, and remember where each marker went.
  std::mt19937 rng(4);
  std::vector<int> perm(pts.size());
  std::iota(perm.begin(), perm.end(), 0);
  std::shuffle(perm.begin(), perm.end(), rng);
  std::vector<Eigen::Vector3d> shuffled(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) shuffled[perm[i]] = pts[i];
  double rms = -1;
  const auto id = IdentifyLFrame(shuffled, l, 2.0, 0.0, &rms);
  ASSERT_TRUE(id.has_value());
  for (size_t k = 0; k < l.markers.size(); ++k) EXPECT_EQ((*id)[k], perm[where[k]]);
  EXPECT_LT(rms, 1e-9);
  // Missing a marker: not found.
  shuffled.erase(shuffled.begin() + perm[where[2]]);
  EXPECT_FALSE(IdentifyLFrame(shuffled, l, 2.0).has_value());
}

TEST(Ground, GeometryChecks) {
  LFrameGeometry l;
  l.markers = {{0, 0, 0}, {100, 0, 0}, {0, 0, 100}};  // isosceles: the arms cannot be told apart
  EXPECT_NE(l.Check().find("symmetric"), std::string::npos) << l.Check();
  l.markers = {{0, 0, 0}, {100, 0, 0}, {300, 0, 0}};
  EXPECT_NE(l.Check().find("one line"), std::string::npos) << l.Check();
  l.markers = {{0, 0, 0}, {150, 0, 0}, {0, 0, 250}};  // a three-marker L is fine
  EXPECT_EQ(l.Check(), "");
}

TEST(Ground, RigidFitAndRigTransform) {
  const Eigen::Isometry3d pose = SomePose();
  const LFrameGeometry l;
  std::vector<Eigen::Vector3d> src;
  for (const auto& m : l.markers) src.push_back(pose * m);
  double scale = 0;
  const Eigen::Isometry3d fit = FitRigidTransform(src, l.markers, &scale);
  EXPECT_LT((fit.matrix() - pose.inverse().matrix()).norm(), 1e-9);
  EXPECT_NEAR(scale, 1.0, 1e-12);
  // A rig moved into another world projects a point moved with it to the same pixels.
  const Rig rig = ConfigRig("demo_rig.yaml");
  const Rig moved = TransformRig(rig, pose);
  const Eigen::Vector3d p(30, 140, -60);
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    Eigen::Vector2d a, b;
    ASSERT_TRUE(rig.cameras[c].Project(p, &a));
    ASSERT_TRUE(moved.cameras[c].Project(pose * p, &b));
    EXPECT_LT((a - b).norm(), 1e-9);
  }
}

// A rig in some other world (as a wand calibration leaves it) is brought back to the true one by
// the rendered, detected and reconstructed L-frame.
TEST(Ground, LFrameSetsTheWorld) {
  for (const char* name : {"demo_rig.yaml", "ring8_rig.yaml"}) {
    const Rig truth = ConfigRig(name);
    const Rig elsewhere = TransformRig(truth, SomePose());
    const GroundResult g =
        SetGroundFromLFrame(elsewhere, testing::RenderedLFramePoints(truth, elsewhere, 30), {});
    std::printf("%s: %s", name, g.ToText().c_str());
    ASSERT_EQ(g.verdict, Verdict::kGood) << g.ToText();
    EXPECT_EQ(g.frames_found, 30);
    const testing::RigError e = CompareRigs(g.rig, truth);
    std::printf("  max centre error %.4f mm, rotation %.5f deg\n", e.max_centre_mm,
                e.max_rotation_deg);
    EXPECT_LE(e.max_centre_mm, 0.2) << name;
    EXPECT_LE(e.max_rotation_deg, 0.01) << name;
    EXPECT_NEAR(g.rig.quality.at("ground_rms_mm"), g.rms_mm, 1e-12);
  }
}

TEST(Ground, WrongWandLengthShowsAsScale) {
  // A rig calibrated with a wand 3 % longer than configured is 3 % too small: the L-frame says so.
  const Rig truth = ConfigRig("demo_rig.yaml");
  Rig small = truth;
  for (PinholeCamera& c : small.cameras) c.translation /= 1.03;
  const GroundResult g =
      SetGroundFromLFrame(small, testing::RenderedLFramePoints(truth, small, 5), {});
  std::printf("%s", g.ToText().c_str());
  EXPECT_EQ(g.verdict, Verdict::kBad);
  EXPECT_NEAR(g.scale, 1 / 1.03, 0.001);
  ASSERT_FALSE(g.reasons.empty());
  EXPECT_NE(g.reasons[0].find("wand's length"), std::string::npos) << g.reasons[0];
}

TEST(Ground, MissingOrMirroredLFrame) {
  const Rig truth = ConfigRig("demo_rig.yaml");
  // Nothing in view.
  GroundResult g = SetGroundFromLFrame(truth, {{}, {{1, 2, 3}}}, {});
  EXPECT_EQ(g.verdict, Verdict::kBad);
  ASSERT_FALSE(g.reasons.empty());
  EXPECT_NE(g.reasons[0].find("found in 0 of 2 frames"), std::string::npos) << g.reasons[0];
  // The configured Z arm on the wrong side of X: the world comes out upside down.
  GroundOptions o;
  o.lframe.markers = {{0, 0, 0}, {150, 0, 0}, {400, 0, 0}, {0, 0, -250}};
  g = SetGroundFromLFrame(truth, testing::RenderedLFramePoints(truth, truth, 3), o);
  EXPECT_EQ(g.verdict, Verdict::kBad);
  bool below = false;
  for (const auto& r : g.reasons) below = below || r.find("below the floor") != std::string::npos;
  EXPECT_TRUE(below) << g.ToText();
}

// The command's path end to end on recordings: wand wave and L-frame written by the synthesiser
// (ground truth only, and one with video), wand samples collected from them, calibrated, grounded.
class RecordingTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ =
        std::filesystem::temp_directory_path() / ("yubi_ground_test_" + std::to_string(::getpid()));
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string Write(MotionKind kind, double seconds, bool video, const std::string& name) {
    SimOptions sim;
    sim.motion.kind = kind;
    sim.motion.seed = 31;
    const SyntheticWorld world(ConfigRig("demo_rig.yaml"), sim, 120);
    SynthOptions so;
    so.seconds = seconds;
    so.video = video;
    so.codec = VideoCodec::kFfv1;
    const std::string out = (dir_ / name).string();
    WriteSyntheticRecording(world, out, so);
    return out;
  }
  std::filesystem::path dir_;
};

TEST_F(RecordingTest, WandAndGroundFromRecordings) {
  const Rig truth = ConfigRig("demo_rig.yaml");
  const std::string wand_dir = Write(MotionKind::kWand, 10, false, "wand");
  const std::string l_dir = Write(MotionKind::kLFrame, 0.1, true, "lframe");
  const RecordingReader wand_rec = RecordingReader::Open(wand_dir);
  const Rig start =
      RigOfRecordingCameras(testing::IntrinsicsOnly(truth), wand_rec.info(), "test rig");
  RecordingObservationOptions ro;
  ro.truth_noise_px = 0.03;
  const WandCollection wc =
      CollectWandSamples(wand_rec, start, WandGeometry(), WandFinderOptions(), ro);
  EXPECT_EQ(wc.source, ObservationSource::kTruth);
  EXPECT_EQ(wc.frames, 1200);
  EXPECT_GE(wc.samples.size(), 1190u);
  EXPECT_TRUE(wc.Problems(start, WandGeometry(), WandFinderOptions()).empty());
  const WandCalibrationResult w = CalibrateWand(start, wc.samples, {});
  ASSERT_EQ(w.verdict, Verdict::kGood) << w.ToText();

  const RecordingReader l_rec = RecordingReader::Open(l_dir);
  ObservationSource used;
  const auto frames = ReconstructRecordingPoints(l_rec, w.rig, ReconstructionOptions(),
                                                 RecordingObservationOptions(), &used);
  EXPECT_EQ(used, ObservationSource::kVideo);
  EXPECT_EQ(frames.size(), 12u);
  const GroundResult g = SetGroundFromLFrame(w.rig, frames, {});
  ASSERT_EQ(g.verdict, Verdict::kGood) << g.ToText();
  const testing::RigError e = CompareRigs(g.rig, truth);
  EXPECT_LE(e.max_centre_mm, 0.5);
  EXPECT_LE(e.max_rotation_deg, 0.02);
  // A rig written and read back keeps its quality figures.
  const std::string path = (dir_ / "rig.yaml").string();
  g.rig.Save(path);
  const Rig back = Rig::Load(path);
  EXPECT_NEAR(back.quality.at("wand_length_std_mm"), w.length_error_std_mm, 1e-12);
  EXPECT_NEAR(back.quality.at("ground_rms_mm"), g.rms_mm, 1e-12);
}

}  // namespace
}  // namespace yubi
