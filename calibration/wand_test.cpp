#include "calibration/wand.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <iostream>
#include <memory>
#include <random>

#include "calibration/ground.h"
#include "sim/motion.h"
#include "sim/testing/calibration_testing.h"
#include "tracking/evaluation.h"

namespace yubi {
namespace {

using testing::CompareRigs;
using testing::ConfigRig;
using testing::IntrinsicsOnly;

// The accuracy a wand calibration must reach, after the L-frame has set the world.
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

// --- The conditions of a real two-camera wand wave.

// Two cameras like the real rig's: 960×720, zero distortion (blob centroids come undistorted),
// `distance_mm` from the volume's centre and `apart_deg` apart around it, looking at it from a
// little above.
Rig TwoCameraRig(double distance_mm, double apart_deg, double focal_px,
                 const Eigen::Vector3d& target) {
  Rig rig;
  for (int c = 0; c < 2; ++c) {
    PinholeCamera cam;
    cam.name = "cam" + std::to_string(c);
    cam.width = 960;
    cam.height = 720;
    cam.fx = focal_px;
    cam.fy = focal_px;
    cam.cx = 479.5;
    cam.cy = 359.5;
    const double a = (c == 0 ? -0.5 : 0.5) * apart_deg * M_PI / 180;
    const Eigen::Vector3d centre =
        target + distance_mm * Eigen::Vector3d(std::sin(a), 0.35, std::cos(a)).normalized();
    // Camera axes: z toward the target, y down (against world Y), x = y × z.
    const Eigen::Vector3d z = (target - centre).normalized();
    const Eigen::Vector3d x = (-Eigen::Vector3d::UnitY()).cross(z).normalized();
    const Eigen::Vector3d y = z.cross(x);
    cam.rotation.row(0) = x;
    cam.rotation.row(1) = y;
    cam.rotation.row(2) = z;
    cam.translation = -cam.rotation * centre;
    rig.cameras.push_back(cam);
  }
  return rig;
}

struct WaveOptions {
  double fps = 40;
  double seconds = 60;
  double noise_px = 0.15;  // blob centroid noise per axis
  // Cameras clock-synchronised, not triggered: every camera after the first captures this much
  // later (uniform, per frame).
  double min_offset_ms = 0.02, max_offset_ms = 0.2;
  double wrong_fraction = 0;  // views with a wrong blob: one marker moved 3–8 px along the wand
  uint64_t seed = 31;
};

struct Wave {
  std::vector<WandSample> samples;
  std::vector<double> image_fraction;  // per camera: the wand's bounding box over the image area
  int wrong_views = 0;                 // views found by the finder with a wrong blob
};

// The wand as each camera sees it at its own capture time, through the wand finder (as from a
// recording's blobs.csv).
Wave WaveSamples(const Rig& truth, const MotionOptions& motion, const WandGeometry& wand,
                 const WaveOptions& w) {
  const std::unique_ptr<Motion> m = MakeMotion(motion);
  std::mt19937_64 rng(w.seed);
  std::normal_distribution<double> noise(0, w.noise_px);
  std::uniform_real_distribution<double> offset(w.min_offset_ms, w.max_offset_ms), unit(0, 1);
  const size_t n = truth.cameras.size();
  std::vector<Eigen::AlignedBox2d> box(n);
  Wave out;
  const int frames = static_cast<int>(w.fps * w.seconds);
  for (int f = 0; f < frames; ++f) {
    WandSample s;
    s.frame = f;
    for (size_t c = 0; c < n; ++c) {
      const PinholeCamera& cam = truth.cameras[c];
      const double t = f / w.fps + (c == 0 ? 0.0 : 1e-3 * offset(rng));
      const Scene scene = m->At(t);
      std::vector<Eigen::Vector2d> blobs;
      for (const SceneMarker& marker : scene.markers) {
        Eigen::Vector2d uv;
        if (!cam.Project(marker.position, &uv) || uv.x() < 0 || uv.y() < 0 ||
            uv.x() > cam.width - 1 || uv.y() > cam.height - 1)
          break;
        blobs.push_back(uv);
      }
      if (blobs.size() != 3) continue;
      for (const Eigen::Vector2d& b : blobs) box[c].extend(b);
      for (Eigen::Vector2d& b : blobs) {
        // Drawn y first, in a fixed order (a constructor's arguments are evaluated in no set
        // order, and GCC and clang differ): the known answers below come from these draws.
        const double dy = noise(rng);
        b += Eigen::Vector2d(noise(rng), dy);
      }
      const bool wrong = unit(rng) < w.wrong_fraction;
      if (wrong) {
        // A stray blob taken for a marker, or two blobs merged: one marker moved along the wand.
        const Eigen::Vector2d along = (blobs[2] - blobs[0]).normalized();
        const int which = static_cast<int>(unit(rng) * 3);
        const double shift = (unit(rng) < 0.5 ? -1 : 1) * (3 + 5 * unit(rng));
        blobs[std::min(which, 2)] += shift * along;
      }
      const auto found = FindWand(blobs, cam, wand, WandFinderOptions());
      if (!found) continue;
      s.views.push_back({static_cast<int>(c), *found});
      out.wrong_views += wrong ? 1 : 0;
    }
    if (s.views.size() >= 2) out.samples.push_back(std::move(s));
  }
  for (size_t c = 0; c < n; ++c)
    out.image_fraction.push_back(
        box[c].isEmpty() ? 0.0
                         : box[c].volume() / (truth.cameras[c].width * truth.cameras[c].height));
  return out;
}

// The real wave's rig and motion: wand 0 / 55 / 157 mm in a volume that fills 12–19 % of each
// image.
struct RealLikeSetup {
  Rig truth;
  MotionOptions motion;
  WandCalibrationOptions options;
};
RealLikeSetup RealLikeWaveSetup(uint64_t seed = 41) {
  RealLikeSetup r;
  const Eigen::Vector3d target(0, 300, 0);
  r.truth = TwoCameraRig(2000, 50, 900, target);
  r.motion.kind = MotionKind::kWand;
  r.motion.seed = seed;
  r.motion.wand.positions_mm = {0, 55, 157};
  r.motion.volume.centre = target;
  r.motion.volume.half_size = {490, 350, 490};
  r.options.wand.positions_mm = {0, 55, 157};
  return r;
}

// `est` (in its first camera's frame, as the wand calibration leaves it) carried into `truth`'s
// world through that camera's true pose: what remains is the error of the others relative to it.
Rig InTruthWorldByFirstCamera(const Rig& est, const Rig& truth) {
  const PinholeCamera& first = truth.cameras[0];
  Rig out = est;
  for (PinholeCamera& c : out.cameras) {
    // x_cam = R_c x_est + t_c and x_est = R_0 x_world + t_0.
    c.translation = c.rotation * first.translation + c.translation;
    c.rotation = c.rotation * first.rotation;
  }
  return out;
}

// The real wave's conditions: two unsynchronised cameras at 40 Hz, 960×720, the wand in 12–19 % of
// each image, 0.15 px of blob noise and 2 % of views with a wrong blob. Every view the first solve
// drops leaves its sample with one view; the second solve must run on what is left and converge.
TEST(WandCalibrationRealWave, TwoCamerasSmallCoverageConverges) {
  const RealLikeSetup setup = RealLikeWaveSetup();
  WaveOptions w;
  w.wrong_fraction = 0.02;
  const Wave wave = WaveSamples(setup.truth, setup.motion, setup.options.wand, w);
  for (double f : wave.image_fraction) {
    EXPECT_GE(f, 0.11);
    EXPECT_LE(f, 0.19);
  }
  const WandCalibrationResult r =
      CalibrateWand(IntrinsicsOnly(setup.truth), wave.samples, setup.options);
  const testing::RigError e =
      CompareRigs(InTruthWorldByFirstCamera(r.rig, setup.truth), setup.truth);
  std::printf("%zu samples, %d wrong views, wand in %.1f %% / %.1f %% of the images\n%s",
              wave.samples.size(), wave.wrong_views, 100 * wave.image_fraction[0],
              100 * wave.image_fraction[1], r.ToText().c_str());
  std::printf(
      "converged %s; wand length %.3f ± %.3f mm; cam1 centre error %.3f mm, rotation "
      "error %.4f deg\n",
      r.converged ? "yes" : "no", 157 + r.length_error_mean_mm, r.length_error_std_mm,
      e.centre_mm[1], e.rotation_deg[1]);
  ASSERT_NE(r.verdict, Verdict::kBad) << r.ToText();
  EXPECT_TRUE(r.converged) << r.solver_summary;
  EXPECT_NE(r.solver_summary.find("pass 2:"), std::string::npos) << r.solver_summary;
  EXPECT_EQ(r.solver_summary.find("FAILURE"), std::string::npos) << r.solver_summary;
  EXPECT_EQ(r.verdict, Verdict::kGood) << r.ToText();
  // The wrong views are found: most of them, and not many more.
  const int outliers = r.cameras[0].outliers + r.cameras[1].outliers;
  EXPECT_GE(outliers, 0.8 * wave.wrong_views);
  EXPECT_LE(outliers, 1.2 * wave.wrong_views + 5);
  // Blob noise measured from the images, and a fit that it explains.
  EXPECT_NEAR(r.blob_noise_px, w.noise_px, 0.2 * w.noise_px);
  EXPECT_LE(r.rms_px, 1.2 * r.expected_rms_px);
  EXPECT_LE(std::abs(r.length_error_mean_mm), 0.1);
  EXPECT_LE(r.length_error_std_mm, 0.8);
  EXPECT_EQ(r.rating, "good");
  EXPECT_LE(e.centre_mm[1], 2.0);
  EXPECT_LE(e.rotation_deg[1], 0.05);
}

// Two cameras and wrong views: each outlier leaves its sample with one view, which must go too;
// one-view samples given to the bundle adjustment are left out. Every solve runs (a problem made
// afresh from the views left) and converges.
TEST(WandBundleAdjustment, OutliersLeavingOneViewSamples) {
  const RealLikeSetup setup = RealLikeWaveSetup(42);
  WaveOptions w;
  w.seconds = 20;
  w.wrong_fraction = 0.05;
  Wave wave = WaveSamples(setup.truth, setup.motion, setup.options.wand, w);
  // A few samples seen by one camera only.
  for (int k = 0; k < 5; ++k) {
    WandSample s = wave.samples[10 * k];
    s.views.resize(1);
    wave.samples.push_back(s);
  }
  Rig rig;
  std::vector<std::string> reasons;
  ASSERT_TRUE(
      InitializeWandRig(IntrinsicsOnly(setup.truth), wave.samples, setup.options, &rig, &reasons));
  std::vector<std::vector<double>> view_sq;
  const WandBundleStats st = BundleAdjustWand(&rig, wave.samples, setup.options, &view_sq);
  std::printf("%d wrong views: %d outliers, %d views left alone; %s\n", wave.wrong_views,
              st.outliers, st.unused, st.summary.c_str());
  EXPECT_FALSE(st.failed) << st.message;
  EXPECT_TRUE(st.converged) << st.summary;
  EXPECT_GE(st.passes, 2);
  EXPECT_GE(st.outliers, 0.8 * wave.wrong_views);
  EXPECT_LE(st.outliers, 1.2 * wave.wrong_views + 3);
  int minus1 = 0, minus2 = 0;
  for (const auto& v : view_sq)
    for (double x : v) {
      minus1 += x == -1 ? 1 : 0;
      minus2 += x == -2 ? 1 : 0;
    }
  EXPECT_EQ(minus1, st.outliers);
  EXPECT_EQ(minus2, st.unused);
  // The five one-view samples, and the partner of each outlier that was its sample's only one.
  EXPECT_GE(st.unused, 5);
  EXPECT_LE(st.unused, 5 + st.outliers);
  const testing::RigError e = CompareRigs(InTruthWorldByFirstCamera(rig, setup.truth), setup.truth);
  EXPECT_LE(e.centre_mm[1], 3.0);
  EXPECT_LE(st.rms_px, 0.25);
}

// The robust loss keeps one solve over 10 % wrong views near the truth; a plain quadratic loss is
// pulled away by them.
TEST(WandBundleAdjustment, RobustLossResistsWrongViews) {
  const RealLikeSetup setup = RealLikeWaveSetup(43);
  WaveOptions w;
  w.seconds = 20;
  w.wrong_fraction = 0.10;
  const Wave wave = WaveSamples(setup.truth, setup.motion, setup.options.wand, w);
  auto centre_error = [&](double huber_px) {
    WandCalibrationOptions o = setup.options;
    o.huber_px = huber_px;
    o.max_passes = 1;  // no outlier rejection: the loss alone
    Rig rig;
    std::vector<std::string> reasons;
    EXPECT_TRUE(InitializeWandRig(IntrinsicsOnly(setup.truth), wave.samples, o, &rig, &reasons));
    const WandBundleStats st = BundleAdjustWand(&rig, wave.samples, o);
    EXPECT_FALSE(st.failed) << st.message;
    return CompareRigs(InTruthWorldByFirstCamera(rig, setup.truth), setup.truth).centre_mm[1];
  };
  const double robust = centre_error(1.0), quadratic = centre_error(1e4);
  std::printf("%d wrong views: cam1 centre error %.3f mm with the Huber loss, %.3f mm without\n",
              wave.wrong_views, robust, quadratic);
  EXPECT_LE(robust, 0.5 * quadratic);
  EXPECT_LE(robust, 3.0);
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

// What is usable is written with its verdict and reasons; each reason says what it means.
TEST(WandCalibrationVerdict, UsableButPoorRigsAreMarginalWithReasons) {
  const RealLikeSetup setup = RealLikeWaveSetup(44);
  const Rig start = IntrinsicsOnly(setup.truth);
  auto calibrate = [&](const WaveOptions& w, const MotionOptions& motion, const Rig& from) {
    const Wave wave = WaveSamples(setup.truth, motion, setup.options.wand, w);
    WandCalibrationResult r = CalibrateWand(from, wave.samples, setup.options);
    std::printf("%s", r.ToText().c_str());
    return r;
  };
  WaveOptions w;
  w.seconds = 20;
  {
    // Noisy blobs: a wand length spread beyond what commercial systems accept.
    WaveOptions noisy = w;
    noisy.noise_px = 0.7;
    const WandCalibrationResult r = calibrate(noisy, setup.motion, start);
    EXPECT_EQ(r.verdict, Verdict::kMarginal);
    EXPECT_EQ(r.rating, "poor");
    EXPECT_GT(r.length_error_std_mm, 2.0);
    EXPECT_TRUE(HasReason(r.reasons, "length varies", "expect 3-D points off by"))
        << Joined(r.reasons);
    // The noise is the blobs': the fit explains it, so reprojection is no reason.
    EXPECT_FALSE(HasReason(r.reasons, "reprojection")) << Joined(r.reasons);
    // Verdict and reasons travel in the rig file.
    const Rig back = Rig::FromYaml(YamlNode::LoadString(r.rig.ToYamlString(), "rig"));
    EXPECT_EQ(back.quality.at("wand_verdict"), 1.0);
    ASSERT_EQ(back.quality_text.count("wand_reasons"), 1u);
    EXPECT_EQ(back.quality_text.at("wand_reasons"), r.reasons);
    ASSERT_EQ(back.quality_text.count("wand_summary"), 1u);
    EXPECT_NE(back.quality_text.at("wand_summary")[0].find("marginal (poor)"), std::string::npos);
  }
  {
    // The demo rig's six cameras, cam1's focal length 2 % off in x only: their redundancy shows
    // cam1's views fitting far worse than the blob noise explains (the wand still images straight,
    // so the measured noise does not grow). Two cameras would absorb much of it into their poses.
    const Rig demo = ConfigRig("demo_rig.yaml");
    const auto samples =
        testing::ProjectedWandSamples(demo, WandSim(45), 20 * 120, 2, 0.15, WandGeometry());
    Rig wrong = IntrinsicsOnly(demo);
    wrong.cameras[1].fx *= 1.02;
    const WandCalibrationResult r = CalibrateWand(wrong, samples, {});
    std::printf("%s", r.ToText().c_str());
    EXPECT_EQ(r.verdict, Verdict::kMarginal);
    EXPECT_TRUE(HasReason(r.reasons, "cam1: ", "wrong intrinsics")) << Joined(r.reasons);
    for (const std::string& reason : r.reasons) EXPECT_EQ(reason.find("cam0"), std::string::npos);
  }
  {
    // The wand kept in a small corner of the volume: little of each image visited.
    MotionOptions small = setup.motion;
    small.volume.half_size = {90, 80, 90};
    WandCalibrationOptions o = setup.options;
    o.good_coverage = 0.1;
    const Wave wave = WaveSamples(setup.truth, small, o.wand, w);
    const WandCalibrationResult r = CalibrateWand(start, wave.samples, o);
    std::printf("%s", r.ToText().c_str());
    ASSERT_LT(r.cameras[0].coverage, o.good_coverage);
    EXPECT_EQ(r.verdict, Verdict::kMarginal);
    EXPECT_TRUE(HasReason(r.reasons, "cam0: the wand visited only", "extrapolated"))
        << Joined(r.reasons);
  }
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
