#include "calibration/wand.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "calibration/calibration_testing.h"
#include "calibration/ground.h"
#include "tracking/evaluation.h"

namespace yubi {
namespace {

using testing::CompareRigs;
using testing::ConfigRig;
using testing::IntrinsicsOnly;

// The figures the issue asks of a wand calibration, after the L-frame has set the world.
struct Figures {
  WandCalibrationResult wand;
  GroundResult ground;
  testing::RigError error;             // after the L-frame ground step
  testing::RigError error_similarity;  // after a similarity alignment on the camera centres
  double similarity_scale = 1;
};

void Print(const std::string& what, const Figures& f) {
  std::printf("%s\n%s%s", what.c_str(), f.wand.ToText().c_str(), f.ground.ToText().c_str());
  std::printf("camera      centre_mm  rotation_deg   (after L-frame; after similarity)\n");
  for (size_t c = 0; c < f.error.centre_mm.size(); ++c)
    std::printf("%-10s  %9.4f  %12.5f   %9.4f  %12.5f\n", f.wand.cameras[c].name.c_str(),
                f.error.centre_mm[c], f.error.rotation_deg[c], f.error_similarity.centre_mm[c],
                f.error_similarity.rotation_deg[c]);
  std::printf("max: centre %.4f mm, rotation %.5f deg; similarity scale %.6f\n",
              f.error.max_centre_mm, f.error.max_rotation_deg, f.similarity_scale);
}

// Calibrates `truth`'s cameras from their intrinsics and a rendered wand wave, then sets the world
// with a rendered L-frame.
Figures CalibrateFromRenderedWand(const Rig& truth, const SimOptions& sim, int frames, int step,
                                  const WandCalibrationOptions& options = {}) {
  Figures f;
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<WandSample> samples =
      testing::RenderedWandSamples(truth, sim, frames, step, options.wand);
  const auto t1 = std::chrono::steady_clock::now();
  f.wand = CalibrateWand(IntrinsicsOnly(truth), samples, options);
  const auto t2 = std::chrono::steady_clock::now();
  if (f.wand.verdict == Verdict::kBad) return f;
  f.ground = SetGroundFromLFrame(f.wand.rig, testing::RenderedLFramePoints(truth, f.wand.rig, 30),
                                 GroundOptions());
  const auto t3 = std::chrono::steady_clock::now();
  std::printf("render+detect %.1f s, calibrate %.1f s, ground %.1f s\n",
              std::chrono::duration<double>(t1 - t0).count(),
              std::chrono::duration<double>(t2 - t1).count(),
              std::chrono::duration<double>(t3 - t2).count());
  f.error = CompareRigs(f.ground.rig, truth);
  f.error_similarity =
      CompareRigs(testing::AlignBySimilarity(f.wand.rig, truth, &f.similarity_scale), truth);
  return f;
}

void ExpectIssueFigures(const Figures& f, const std::string& what) {
  ASSERT_NE(f.wand.verdict, Verdict::kBad) << what << "\n" << f.wand.ToText();
  EXPECT_EQ(f.wand.verdict, Verdict::kGood) << what << "\n" << f.wand.ToText();
  EXPECT_EQ(f.ground.verdict, Verdict::kGood) << what << "\n" << f.ground.ToText();
  EXPECT_LE(f.error.max_centre_mm, 0.5) << what;
  EXPECT_LE(f.error.max_rotation_deg, 0.02) << what;
  EXPECT_LE(f.wand.rms_px, 0.1) << what;
  EXPECT_LE(f.wand.length_error_std_mm, 0.1) << what;
  EXPECT_LE(std::abs(f.wand.length_error_mean_mm), 0.1) << what;
}

// The demo rig, 30 s of wand at 120 Hz with the default noise, detected in rendered images.
const Figures& DemoFigures() {
  static const Figures f = [] {
    SimOptions sim;
    sim.motion.kind = MotionKind::kWand;
    sim.motion.seed = 11;
    return CalibrateFromRenderedWand(ConfigRig("demo_rig.yaml"), sim, 30 * 120, 1);
  }();
  return f;
}

TEST(WandCalibration, DemoRigFromDetectedWand) {
  const Figures& f = DemoFigures();
  Print("demo rig, 30 s wand wave at 120 Hz, blob detection on rendered images", f);
  ExpectIssueFigures(f, "demo rig");
}

TEST(WandCalibration, TrackingWithCalibratedRigMatchesTrueRig) {
  const Figures& f = DemoFigures();
  ASSERT_NE(f.wand.verdict, Verdict::kBad);
  const Rig truth = ConfigRig("demo_rig.yaml");
  // A free hand motion, reconstructed once with the true rig and once with the calibrated one.
  SimOptions sim;
  sim.motion.kind = MotionKind::kFree;
  sim.motion.seed = 5;
  const SyntheticWorld world(truth, sim, 120);
  const int frames = 240;
  BlobDetector detector;
  Reconstructor with_truth(truth), with_calibrated(f.ground.rig);
  std::vector<std::vector<uint8_t>> img(6, std::vector<uint8_t>(1280 * 1024));
  std::vector<std::vector<Observation>> obs(6);
  std::vector<const std::vector<Observation>*> ptrs;
  for (auto& o : obs) ptrs.push_back(&o);
  std::vector<std::vector<TrackedPoint>> a(frames), b(frames);
  std::vector<std::vector<TruthRow>> rows(frames);
  std::vector<Point3D> points;
  for (int fr = 0; fr < frames; ++fr) {
    const FrameTruth t = world.Truth(fr);
    for (int c = 0; c < 6; ++c) {
      world.Render(c, t, img[c].data(), 1280);
      detector.Detect(img[c].data(), 1280, 1024, 1280, &obs[c]);
    }
    with_truth.Reconstruct(ptrs, &points);
    for (const Point3D& p : points) a[fr].push_back({"unlabeled", p.position, p.cameras()});
    with_calibrated.Reconstruct(ptrs, &points);
    for (const Point3D& p : points) b[fr].push_back({"unlabeled", p.position, p.cameras()});
    for (size_t m = 0; m < t.scene.markers.size(); ++m)
      rows[fr].push_back({fr, t.timestamp_ns, t.scene.markers[m].label, t.scene.markers[m].position,
                          t.VisibleCameras(m, truth)});
  }
  const MarkerEvaluation ea = EvaluateMarkers(a, rows), eb = EvaluateMarkers(b, rows);
  std::printf("3-D RMS: true rig %.4f mm (%lld matched), calibrated rig %.4f mm (%lld matched)\n",
              ea.rms_mm, static_cast<long long>(ea.matched), eb.rms_mm,
              static_cast<long long>(eb.matched));
  EXPECT_LE(eb.rms_mm, 1.1 * ea.rms_mm);
  EXPECT_GE(eb.reconstructed_fraction(), ea.reconstructed_fraction() - 0.002);
}

TEST(WandCalibration, RingOfEightWideCameras) {
  SimOptions sim;
  sim.motion.kind = MotionKind::kWand;
  sim.motion.seed = 12;
  const Figures f = CalibrateFromRenderedWand(ConfigRig("ring8_rig.yaml"), sim, 30 * 120, 1);
  Print("ring of eight wide-angle cameras, 30 s wand wave at 120 Hz, blob detection", f);
  ExpectIssueFigures(f, "ring8 rig");
}

// Strays, static reflections and dropped frames must not spoil it (10 s is enough for the figures).
TEST(WandCalibration, StraysAndDroppedFrames) {
  SimOptions sim;
  sim.motion.kind = MotionKind::kWand;
  sim.motion.seed = 13;
  sim.motion.moving_strays = 2;
  sim.render.static_strays_per_camera = 3;
  sim.render.drop_probability = 0.02;
  const Figures f = CalibrateFromRenderedWand(ConfigRig("demo_rig.yaml"), sim, 10 * 120, 1);
  Print("demo rig, 10 s wand wave with strays and dropped frames", f);
  ExpectIssueFigures(f, "strays");
}

TEST(WandCalibration, RefinesFocalLengthsAndDistortion) {
  // Intrinsics off by 0.4 % in focal length and 0.01 in k1; a wand waved through a large volume
  // (the whole image) pulls them back.
  const Rig truth = ConfigRig("demo_rig.yaml");
  SimOptions sim;
  sim.motion.kind = MotionKind::kWand;
  sim.motion.seed = 14;
  sim.motion.volume.half_size = {450, 330, 450};
  sim.motion.volume.centre = {0, 200, 0};
  WandCalibrationOptions o;
  o.refine_intrinsics = true;
  const auto samples = testing::ProjectedWandSamples(truth, sim, 20 * 120, 2, 0.03, o.wand);
  Rig start = IntrinsicsOnly(truth);
  for (PinholeCamera& c : start.cameras) {
    c.fx *= 1.004;
    c.fy *= 1.004;
    c.dist[0] += 0.01;
  }
  const WandCalibrationResult r = CalibrateWand(start, samples, o);
  std::printf("%s", r.ToText().c_str());
  ASSERT_NE(r.verdict, Verdict::kBad);
  EXPECT_LE(r.rms_px, 0.05);
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    const PinholeCamera& a = r.rig.cameras[c];
    const PinholeCamera& b = truth.cameras[c];
    std::printf("%s: fx %+.3f %%  fy %+.3f %%  k1 %+.5f  k2 %+.5f\n", a.name.c_str(),
                100 * (a.fx / b.fx - 1), 100 * (a.fy / b.fy - 1), a.dist[0] - b.dist[0],
                a.dist[1] - b.dist[1]);
    EXPECT_LE(std::abs(a.fx / b.fx - 1), 0.001) << a.name;
    EXPECT_LE(std::abs(a.fy / b.fy - 1), 0.001) << a.name;
  }
  const testing::RigError e = CompareRigs(testing::AlignBySimilarity(r.rig, truth), truth);
  EXPECT_LE(e.max_centre_mm, 1.0);
  EXPECT_LE(e.max_rotation_deg, 0.05);
}

// --- Bad input: a report that names the problem, and no rig to write.

bool HasReason(const std::vector<std::string>& reasons, const std::string& a,
               const std::string& b = "") {
  for (const auto& r : reasons)
    if (r.find(a) != std::string::npos && r.find(b) != std::string::npos) return true;
  return false;
}

std::string Joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += "  " + x + "\n";
  return s;
}

SimOptions WandSim(uint64_t seed) {
  SimOptions sim;
  sim.motion.kind = MotionKind::kWand;
  sim.motion.seed = seed;
  return sim;
}

TEST(WandCalibrationBadInput, TooFewSamples) {
  const Rig truth = ConfigRig("demo_rig.yaml");
  const auto samples =
      testing::ProjectedWandSamples(truth, WandSim(21), 120, 1, 0.05, WandGeometry());
  const WandCalibrationResult r = CalibrateWand(IntrinsicsOnly(truth), samples, {});
  EXPECT_EQ(r.verdict, Verdict::kBad);
  EXPECT_TRUE(HasReason(r.reasons, "only 120 wand samples")) << Joined(r.reasons);
}

TEST(WandCalibrationBadInput, CameraThatNeverSeesTheWand) {
  Rig truth = ConfigRig("demo_rig.yaml");
  // cam3 turned around: it looks away from the volume.
  PinholeCamera& c = truth.cameras[3];
  const Eigen::Vector3d centre = c.Center();
  c.rotation = c.rotation * Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitY()).toRotationMatrix();
  c.translation = -c.rotation * centre;
  const auto samples =
      testing::ProjectedWandSamples(truth, WandSim(22), 1200, 1, 0.05, WandGeometry());
  const WandCalibrationResult r = CalibrateWand(IntrinsicsOnly(truth), samples, {});
  EXPECT_EQ(r.verdict, Verdict::kBad);
  EXPECT_TRUE(HasReason(r.reasons, "cam3", "never saw the wand")) << Joined(r.reasons);
}

TEST(WandCalibrationBadInput, CameraGraphInTwoPieces) {
  const Rig truth = ConfigRig("demo_rig.yaml");
  // cam0–cam2 see the wand only in the first half of the wave, cam3–cam5 only in the second.
  const int frames = 1200;
  const auto samples =
      testing::ProjectedWandSamples(truth, WandSim(23), frames, 1, 0.05, WandGeometry(),
                                    [&](int f, int c) { return (f < frames / 2) == (c < 3); });
  const WandCalibrationResult r = CalibrateWand(IntrinsicsOnly(truth), samples, {});
  EXPECT_EQ(r.verdict, Verdict::kBad);
  EXPECT_TRUE(HasReason(r.reasons, "2 pieces", "{cam0, cam1, cam2} and {cam3, cam4, cam5}"))
      << Joined(r.reasons);
}

TEST(WandCalibrationBadInput, WandSpacingFarFromConfigured) {
  // The wand waved has its middle marker at 60 mm, the configuration says 120: the finder rejects
  // every view and says why.
  const Rig truth = ConfigRig("demo_rig.yaml");
  SimOptions sim = WandSim(24);
  sim.motion.wand.positions_mm = {0, 60, 300};
  std::vector<WandFinderStats> stats;
  const auto samples = testing::RenderedWandSamples(truth, sim, 240, 2, WandGeometry(), &stats);
  EXPECT_TRUE(samples.empty());
  const std::string why = DiagnoseWandFinder("cam0", stats[0], WandGeometry(), WandFinderOptions());
  std::printf("%s\n", why.c_str());
  EXPECT_NE(why.find("spacing does not match"), std::string::npos) << why;
  EXPECT_NE(why.find("puts it at 0.32–0.48"), std::string::npos) << why;
  const WandCalibrationResult r = CalibrateWand(IntrinsicsOnly(truth), samples, {});
  EXPECT_EQ(r.verdict, Verdict::kBad);
}

TEST(WandCalibrationBadInput, WandSpacingSlightlyOff) {
  // Middle marker at 135 mm instead of 120: close enough for the finder, but it cannot sit where
  // the wand's hard constraint puts it.
  const Rig truth = ConfigRig("demo_rig.yaml");
  SimOptions sim = WandSim(25);
  sim.motion.wand.positions_mm = {0, 135, 300};
  const auto samples = testing::ProjectedWandSamples(truth, sim, 1200, 1, 0.05, WandGeometry());
  ASSERT_GT(samples.size(), 1000u);
  const WandCalibrationResult r = CalibrateWand(IntrinsicsOnly(truth), samples, {});
  std::printf("%s", r.ToText().c_str());
  EXPECT_EQ(r.verdict, Verdict::kBad);
  EXPECT_TRUE(HasReason(r.reasons, "middle marker", "spacing does not match")) << Joined(r.reasons);
  EXPECT_NEAR(r.middle_error_mean_mm, 15, 2);
}

TEST(WandFinder, PicksTheWandAndItsEnds) {
  const Rig rig = ConfigRig("demo_rig.yaml");
  const PinholeCamera& cam = rig.cameras[0];
  const WandGeometry wand;
  const Eigen::Vector3d w1(-80, 170, 30), dir = Eigen::Vector3d(0.8, 0.3, -0.5).normalized();
  std::vector<Eigen::Vector2d> blobs;
  std::array<Eigen::Vector2d, 3> truth;
  for (int m = 0; m < 3; ++m) ASSERT_TRUE(cam.Project(w1 + wand.positions_mm[m] * dir, &truth[m]));
  // Strays around it, and the wand's blobs in shuffled order.
  blobs = {{100, 100}, truth[2], {900, 200}, truth[0], {400, 900}, truth[1], {640, 512}};
  WandFinderStats st;
  auto found = FindWand(blobs, cam, wand, WandFinderOptions(), &st);
  ASSERT_TRUE(found.has_value());
  for (int m = 0; m < 3; ++m) EXPECT_LT(((*found)[m] - truth[m]).norm(), 1e-9);
  EXPECT_EQ(st.found, 1);
  // Too few blobs.
  EXPECT_FALSE(FindWand({truth[0], truth[1]}, cam, wand, WandFinderOptions(), &st).has_value());
  EXPECT_EQ(st.too_few_blobs, 1);
  // Two wands: ambiguous.
  std::vector<Eigen::Vector2d> two = {truth[0], truth[1], truth[2]};
  for (int m = 0; m < 3; ++m) two.push_back(truth[m] + Eigen::Vector2d(0, 200));
  EXPECT_FALSE(FindWand(two, cam, wand, WandFinderOptions(), &st).has_value());
  EXPECT_EQ(st.ambiguous, 1);
  // Equal spacing does not fit the wand.
  const Eigen::Vector2d mid = 0.5 * (truth[0] + truth[2]);
  EXPECT_FALSE(
      FindWand({truth[0], mid, truth[2]}, cam, wand, WandFinderOptions(), &st).has_value());
  EXPECT_EQ(st.wrong_spacing, 1);
}

TEST(WandGeometry, Checks) {
  WandGeometry w;
  EXPECT_EQ(w.Check(), "");
  w.positions_mm = {0, 150, 300};
  EXPECT_NE(w.Check(), "");
  w.positions_mm = {0, 300, 120};
  EXPECT_NE(w.Check(), "");
  WandCalibrationOptions o;
  o.threads = 0;
  EXPECT_NE(o.Check(), "");
}

}  // namespace
}  // namespace yubi
