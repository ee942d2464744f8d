#include "tracking/reconstruction.h"

#include <gtest/gtest.h>

#include <random>

#include "sim/world.h"
#include "tracking/blob_detector.h"
#include "tracking/evaluation.h"
#include "tracking/triangulation_baseline.h"

namespace yubi {
namespace {

Rig DemoRig() { return Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml"); }

TEST(Reconstruction, OptionsAreCheckedAndTheBadFieldNamed) {
  EXPECT_EQ(ReconstructionOptions().Check(), "");
  ReconstructionOptions o;
  o.min_angle_deg = 120;
  EXPECT_EQ(o.Check(), "min_angle_deg must be in [0, 90] (is 120)");
  o = {};
  o.volume_max.y() = o.volume_min.y();
  EXPECT_EQ(o.Check(), "volume_min must be below volume_max on every axis");
  o = {};
  o.reproj_px = 0;
  const Rig rig = DemoRig();
  try {
    Reconstructor r(rig, o);
    ADD_FAILURE() << "a reprojection limit of 0 px was taken";
  } catch (const std::exception& e) {
    EXPECT_STREQ(e.what(), "reconstruction: reproj_px must be in [0.01, 100] (is 0)");
  }
}

TEST(Reconstruction, ExactObservationsTriangulateExactly) {
  const Rig rig = DemoRig();
  Reconstructor rec(rig);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-150, 150);
  std::vector<std::vector<Observation>> obs(6);
  std::vector<Eigen::Vector3d> truth;
  for (int k = 0; k < 9; ++k) truth.emplace_back(u(rng), 150 + u(rng) / 2, u(rng));
  for (int c = 0; c < 6; ++c)
    for (const auto& p : truth) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(rig.cameras[c].Project(p, &uv));
      Observation o;
      o.x = static_cast<float>(uv.x());
      o.y = static_cast<float>(uv.y());
      obs[c].push_back(o);
    }
  std::vector<const std::vector<Observation>*> ptrs;
  for (auto& o : obs) ptrs.push_back(&o);
  std::vector<Point3D> points;
  rec.Reconstruct(ptrs, &points);
  ASSERT_EQ(points.size(), 9u);
  for (const Point3D& p : points) {
    EXPECT_EQ(p.cameras(), 6);
    double best = 1e9;
    for (const auto& t : truth) best = std::min(best, (p.position - t).norm());
    EXPECT_LT(best, 1e-3);  // float pixels: ~1e-4 px
    EXPECT_LT(p.residual_px, 1e-3);
  }
}

// The synthetic demo end to end: render, detect, reconstruct, score against ground truth.
struct Run {
  MarkerEvaluation eval;
  // The baseline given the right blob of every camera (nearest to the true projection, within 2
  // px).
  double baseline_rms_mm = 0, yubi_rms_same_views_mm = 0;
  // The baseline on yubi's own correspondences.
  double same_views_baseline_rms_mm = 0, same_views_yubi_rms_mm = 0;
};

Run Reconstruct(MotionKind kind, int frames, uint64_t seed) {
  SimOptions o;
  o.motion.kind = kind;
  o.motion.seed = seed;
  o.motion.moving_strays = 1;
  o.render.static_strays_per_camera = 2;
  const Rig rig = DemoRig();
  const SyntheticWorld world(rig, o, 120);
  BlobDetector det;
  Reconstructor rec(rig);
  std::vector<std::vector<uint8_t>> img(6, std::vector<uint8_t>(1280 * 1024));
  std::vector<std::vector<Observation>> obs(6);
  std::vector<const std::vector<Observation>*> ptrs;
  for (auto& ob : obs) ptrs.push_back(&ob);
  std::vector<std::vector<TrackedPoint>> tracked(frames);
  std::vector<std::vector<TruthRow>> truth(frames);
  std::vector<Point3D> points;
  double sq_base = 0, sq_yubi = 0, sq_same_base = 0, sq_same_yubi = 0;
  int64_t n_cmp = 0, n_same = 0;
  for (int f = 0; f < frames; ++f) {
    const FrameTruth t = world.Truth(f);
    for (int c = 0; c < 6; ++c) {
      world.Render(c, t, img[c].data(), 1280);
      det.Detect(img[c].data(), 1280, 1024, 1280, &obs[c]);
    }
    rec.Reconstruct(ptrs, &points);
    for (const Point3D& p : points) {
      tracked[f].push_back({"unlabeled", p.position, p.cameras()});
      // The plain triangulation on yubi's own correspondences: undistortPoints and linear DLT.
      std::vector<int> cams;
      std::vector<Eigen::Vector2d> px;
      for (const auto& v : p.views) {
        cams.push_back(v.camera);
        px.emplace_back(obs[v.camera][v.blob].x, obs[v.camera][v.blob].y);
      }
      double best = 1e9;
      Eigen::Vector3d near = Eigen::Vector3d::Zero();
      for (const auto& m : t.scene.markers)
        if ((m.position - p.position).norm() < best) {
          best = (m.position - p.position).norm();
          near = m.position;
        }
      if (best < 5) {
        sq_same_base += (TriangulateOpenCvBaseline(rig, cams, px) - near).squaredNorm();
        sq_same_yubi += (p.position - near).squaredNorm();
        ++n_same;
      }
    }
    // The plain baseline on the same 2-D observations: for each marker, the blob nearest its
    // projection (within 2 px) in every camera that sees it, undistortPoints and linear DLT.
    for (size_t m = 0; m < t.scene.markers.size(); ++m) {
      std::vector<int> cams;
      std::vector<Eigen::Vector2d> px;
      for (int c = 0; c < 6; ++c) {
        if (!t.views[c][m].visible) continue;
        double best = 2.0;
        int bi = -1;
        for (size_t b = 0; b < obs[c].size(); ++b) {
          const double d = (Eigen::Vector2d(obs[c][b].x, obs[c][b].y) - t.views[c][m].uv).norm();
          if (d < best) {
            best = d;
            bi = static_cast<int>(b);
          }
        }
        if (bi < 0) continue;
        cams.push_back(c);
        px.emplace_back(obs[c][bi].x, obs[c][bi].y);
      }
      if (cams.size() < 2) continue;
      const Eigen::Vector3d truth_p = t.scene.markers[m].position;
      double best = 1e9;
      for (const Point3D& p : points) best = std::min(best, (p.position - truth_p).norm());
      if (best > 5) continue;  // yubi missed it: counted by the evaluation
      sq_base += (TriangulateOpenCvBaseline(rig, cams, px) - truth_p).squaredNorm();
      sq_yubi += best * best;
      ++n_cmp;
    }
    for (size_t m = 0; m < t.scene.markers.size(); ++m)
      truth[f].push_back({f, t.timestamp_ns, t.scene.markers[m].label, t.scene.markers[m].position,
                          t.VisibleCameras(m, rig)});
  }
  Run r;
  r.eval = EvaluateMarkers(tracked, truth);
  r.baseline_rms_mm = std::sqrt(sq_base / std::max<int64_t>(1, n_cmp));
  r.yubi_rms_same_views_mm = std::sqrt(sq_yubi / std::max<int64_t>(1, n_cmp));
  r.same_views_baseline_rms_mm = std::sqrt(sq_same_base / std::max<int64_t>(1, n_same));
  r.same_views_yubi_rms_mm = std::sqrt(sq_same_yubi / std::max<int64_t>(1, n_same));
  return r;
}

void ExpectAccuracy(const Run& r, const char* what) {
  const MarkerEvaluation& e = r.eval;
  std::cout << what << ":\n"
            << e.ToText() << "  OpenCV baseline (told the right blobs) rms " << r.baseline_rms_mm
            << " mm, yubi " << r.yubi_rms_same_views_mm << " mm\n"
            << "  OpenCV baseline on yubi's correspondences rms " << r.same_views_baseline_rms_mm
            << " mm, yubi " << r.same_views_yubi_rms_mm << " mm\n";
  EXPECT_LE(e.rms_all_views_mm, 0.1) << what;
  EXPECT_LE(e.rms_mm, 0.2) << what;
  EXPECT_GE(e.reconstructed_fraction(), 0.999) << what;
  EXPECT_GE(e.ghost_free_fraction(), 0.999) << what;
  EXPECT_LT(r.same_views_yubi_rms_mm, r.same_views_baseline_rms_mm) << what;
}

// 10 s of each motion by default (one ghost frame in 1000 is what the target allows);
// YUBI_RECON_FRAMES=7200 gives 60 s of motion.
int Frames() {
  const char* env = std::getenv("YUBI_RECON_FRAMES");
  return env ? std::atoi(env) : 1200;
}
TEST(Reconstruction, GraspAgainstGroundTruth) {
  ExpectAccuracy(Reconstruct(MotionKind::kGrasp, Frames(), 1), "grasp");
}
TEST(Reconstruction, FreeAgainstGroundTruth) {
  ExpectAccuracy(Reconstruct(MotionKind::kFree, Frames(), 2), "free");
}
TEST(Reconstruction, IndexRotationAgainstGroundTruth) {
  ExpectAccuracy(Reconstruct(MotionKind::kIndexRotation, Frames(), 3), "index-rotation");
}

// Two markers in contact (centres 5–6 mm apart, 5 mm markers) in random places and directions.
// Their discs touch in every camera, so every view is a merged blob: both markers come from the
// split halves, less precisely than from clean views, and no point lies anywhere else.
TEST(Reconstruction, TouchingMarkers) {
  const Rig rig = DemoRig();
  SimOptions o;
  o.motion.kind = MotionKind::kStatic;
  const SyntheticWorld world(rig, o, 120);
  BlobDetector det;
  std::vector<std::vector<uint8_t>> img(6, std::vector<uint8_t>(1280 * 1024));
  std::vector<std::vector<Observation>> obs(6);
  std::vector<const std::vector<Observation>*> ptrs;
  for (auto& ob : obs) ptrs.push_back(&ob);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-1, 1), gap(5.0, 6.0);
  constexpr int kTrials = 300;
  int both = 0, elsewhere = 0, n = 0;
  double sq = 0, worst = 0;
  for (int trial = 0; trial < kTrials; ++trial) {
    Reconstructor rec(rig);  // each trial is one frame, with no history
    const Eigen::Vector3d centre(80 * u(rng), 150 + 50 * u(rng), 80 * u(rng));
    const Eigen::Vector3d dir = Eigen::Vector3d(u(rng), u(rng), u(rng)).normalized();
    const double d = gap(rng);
    Scene scene;
    scene.markers.push_back({"J1", centre + 0.5 * d * dir, 2.5});
    scene.markers.push_back({"J9", centre - 0.5 * d * dir, 2.5});
    const FrameTruth t = world.TruthOf(trial, scene);
    for (int c = 0; c < 6; ++c) {
      world.Render(c, t, img[c].data(), 1280);
      det.Detect(img[c].data(), 1280, 1024, 1280, &obs[c]);
    }
    std::vector<Point3D> points;
    rec.Reconstruct(ptrs, &points);
    bool found[2] = {false, false};
    for (const Point3D& p : points) {
      const double d0 = (p.position - scene.markers[0].position).norm();
      const double d1 = (p.position - scene.markers[1].position).norm();
      const double best = std::min(d0, d1);
      if (best > 2.5) {  // half the markers' distance: not either of them
        ++elsewhere;
        continue;
      }
      found[d0 < d1 ? 0 : 1] = true;
      sq += best * best;
      worst = std::max(worst, best);
      ++n;
    }
    both += found[0] && found[1];
  }
  const double rms = std::sqrt(sq / std::max(1, n));
  std::printf(
      "touching markers: both reconstructed in %d of %d frames, rms %.3f mm, max %.3f mm, "
      "%d points elsewhere\n",
      both, kTrials, rms, worst, elsewhere);
  EXPECT_GE(both, 0.99 * kTrials);
  EXPECT_EQ(elsewhere, 0);
  EXPECT_LT(rms, 1.0);
}

// A marker's blob in one camera shifted by a reflection touching it (so that the marker's point
// does without it) and a stray blob in another camera on that blob's epipolar line: the two would
// make a two-view point behind the marker. The shifted blob belongs to the marker; no such point is
// made.
TEST(Reconstruction, ABlobNextToAPointMakesNoTwoViewPointBehindIt) {
  const Rig rig = DemoRig();
  const Eigen::Vector3d marker(10, 160, -20);
  for (const double shift_px : {0.0, 1.0}) {
    Reconstructor rec(rig);
    std::vector<std::vector<Observation>> obs(6);
    Eigen::Vector2d uv0;
    for (int c = 0; c < 6; ++c) {
      Eigen::Vector2d uv;
      ASSERT_TRUE(rig.cameras[c].Project(marker, &uv));
      if (c == 0) {
        uv.x() += shift_px;
        uv0 = uv;
      }
      obs[c].push_back({static_cast<float>(uv.x()), static_cast<float>(uv.y())});
    }
    // 30 mm further along camera 0's ray through the shifted blob, seen by camera 5 only.
    const Eigen::Vector3d behind = marker + 30 * rig.cameras[0].RayThrough(uv0).direction;
    Eigen::Vector2d uv5;
    ASSERT_TRUE(rig.cameras[5].Project(behind, &uv5));
    obs[5].push_back({static_cast<float>(uv5.x()), static_cast<float>(uv5.y())});
    std::vector<const std::vector<Observation>*> ptrs;
    for (auto& o : obs) ptrs.push_back(&o);
    std::vector<Point3D> points;
    rec.Reconstruct(ptrs, &points);
    int near_marker = 0, behind_it = 0;
    for (const Point3D& p : points) {
      near_marker += (p.position - marker).norm() < 0.5;
      behind_it += (p.position - behind).norm() < 2;
    }
    EXPECT_EQ(near_marker, 1) << shift_px;
    // Unshifted, camera 0's blob is part of the marker's point and cannot pair with the stray.
    EXPECT_EQ(behind_it, 0) << shift_px;
    EXPECT_EQ(points.size(), 1u) << shift_px;
  }
}

TEST(Reconstruction, MissingCameraAndEmptySets) {
  const Rig rig = DemoRig();
  Reconstructor rec(rig);
  std::vector<Point3D> points;
  rec.Reconstruct({}, &points);
  EXPECT_TRUE(points.empty());
  std::vector<std::vector<Observation>> obs(6);
  const Eigen::Vector3d p(10, 160, -20);
  for (int c = 0; c < 6; ++c) {
    Eigen::Vector2d uv;
    rig.cameras[c].Project(p, &uv);
    obs[c].push_back({static_cast<float>(uv.x()), static_cast<float>(uv.y())});
  }
  // Cameras 1 and 4 missing from the set.
  std::vector<const std::vector<Observation>*> ptrs = {&obs[0], nullptr, &obs[2],
                                                       &obs[3], nullptr, &obs[5]};
  rec.Reconstruct(ptrs, &points);
  ASSERT_EQ(points.size(), 1u);
  EXPECT_EQ(points[0].cameras(), 4);
  EXPECT_EQ(points[0].camera_mask, 0b101101u);
  EXPECT_LT((points[0].position - p).norm(), 1e-3);
}

}  // namespace
}  // namespace yubi
