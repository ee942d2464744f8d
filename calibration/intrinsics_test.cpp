#include "calibration/intrinsics.h"

#include <gtest/gtest.h>

#include <opencv2/imgproc.hpp>

#include <chrono>
#include <cmath>
#include <cstdio>

#include "sim/checkerboard.h"
#include "util/error.h"

namespace yubi {
namespace {

Rig ConfigRig(const std::string& name) {
  return Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/" + name);
}

// How far the estimated camera's distortion is from the true one over the whole image: for every
// pixel's true ray, the difference (px, through the true fx, fy, cx, cy) between where the
// estimated and the true distortion put it.
struct DistortionError {
  double max_px = 0, rms_px = 0;
  double max_covered_px = 0;  // inside the convex hull of the corners the calibration saw
  Eigen::Vector2d worst_at = Eigen::Vector2d::Zero();
};
DistortionError CompareDistortion(const PinholeCamera& est, const PinholeCamera& truth,
                                  const std::vector<Eigen::Vector2d>& corners) {
  std::vector<cv::Point2f> pts, hull;
  for (const auto& c : corners)
    pts.emplace_back(static_cast<float>(c.x()), static_cast<float>(c.y()));
  if (pts.size() >= 3) cv::convexHull(pts, hull);
  DistortionError e;
  double sq = 0;
  int n = 0;
  for (int y = 0; y <= truth.height; y += 8) {
    for (int x = 0; x <= truth.width; x += 8) {
      const Eigen::Vector2d uv(std::min(x, truth.width - 1), std::min(y, truth.height - 1));
      const Eigen::Vector2d xy = truth.NormalizedFromPixel(uv);
      double xd, yd;
      CameraModel::Distort(est.dist.data(), xy.x(), xy.y(), &xd, &yd);
      const Eigen::Vector2d with_est(truth.fx * xd + truth.cx, truth.fy * yd + truth.cy);
      const double d = (with_est - uv).norm();
      if (d > e.max_px) {
        e.max_px = d;
        e.worst_at = uv;
      }
      if (!hull.empty() && cv::pointPolygonTest(hull, cv::Point2f(uv.x(), uv.y()), false) >= 0)
        e.max_covered_px = std::max(e.max_covered_px, d);
      sq += d * d;
      ++n;
    }
  }
  e.rms_px = std::sqrt(sq / n);
  return e;
}

struct Simulated {
  IntrinsicsResult result;
  DistortionError distortion;
  int accepted = 0;
};

Simulated Simulate(const PinholeCamera& truth, const BoardSpec& board, const PlanarTarget& target,
                   int views, uint64_t seed, double min_span = 0.35, double max_span = 0.7) {
  const auto t0 = std::chrono::steady_clock::now();
  TargetRenderer renderer(truth);
  // Keep the checkerboard's pattern (with one square of its margin, the detector's quiet zone)
  // inside the image. A ChArUco board is found in part too: keep only its middle in view, so its
  // corners reach the image's borders and corners.
  const double s = board.square_mm;
  const bool charuco = board.kind == BoardSpec::Kind::kCharuco;
  const Eigen::Vector2d size(board.cols * s, board.rows * s);
  const Eigen::Vector2d lo = charuco ? Eigen::Vector2d(0.3 * size) : Eigen::Vector2d(-s, -s);
  const Eigen::Vector2d hi =
      charuco ? Eigen::Vector2d(0.7 * size) : Eigen::Vector2d(board.cols * s, board.rows * s);
  const std::vector<Eigen::Vector3d> outline = {
      {lo.x(), lo.y(), 0}, {hi.x(), lo.y(), 0}, {lo.x(), hi.y(), 0}, {hi.x(), hi.y(), 0}};
  const auto poses = MakeTargetPoses(truth, outline, views, seed, 3, min_span, max_span);
  IntrinsicsCalibrator cal(board);
  std::vector<uint8_t> img;
  for (size_t k = 0; k < poses.size(); ++k) {
    renderer.Render(target, poses[k], seed * 1000 + k, &img);
    cal.AddImage(img.data(), truth.width, truth.height, truth.width, "view" + std::to_string(k));
  }
  Simulated out;
  out.accepted = cal.accepted();
  out.result = cal.Calibrate(truth.name);
  out.distortion = CompareDistortion(out.result.camera, truth, cal.AllCorners());
  std::printf("%zu views rendered, %d accepted (%d no board, %d blurred, %d duplicates), %.1f s\n",
              poses.size(), cal.accepted(), cal.rejected_no_board(), cal.rejected_blurred(),
              cal.rejected_duplicate(),
              std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count());
  return out;
}

// The issue's figures: focal lengths within 0.1 %, principal point within 0.5 px, distortion
// within 0.05 px of the true mapping. `whole_image`: that last one over the whole image, or (a
// checkerboard must be whole in view, so its corners stay a square away from the image's corners)
// where the board was, with the whole image's RMS and a looser bound on its corners.
void ExpectIssueAccuracy(const Simulated& s, const PinholeCamera& truth, bool whole_image) {
  const IntrinsicsResult& r = s.result;
  std::printf("%s", r.ToText().c_str());
  std::printf(
      "errors: fx %+.4f %%, fy %+.4f %%, cx %+.3f px, cy %+.3f px; distortion max %.4f px, "
      "RMS %.4f px over the image (worst at %.0f, %.0f), max %.4f px where the board was\n",
      100 * (r.camera.fx / truth.fx - 1), 100 * (r.camera.fy / truth.fy - 1),
      r.camera.cx - truth.cx, r.camera.cy - truth.cy, s.distortion.max_px, s.distortion.rms_px,
      s.distortion.worst_at.x(), s.distortion.worst_at.y(), s.distortion.max_covered_px);
  ASSERT_NE(r.verdict, Verdict::kBad);
  EXPECT_EQ(r.verdict, Verdict::kGood);
  EXPECT_LE(std::abs(r.camera.fx / truth.fx - 1), 0.001);
  EXPECT_LE(std::abs(r.camera.fy / truth.fy - 1), 0.001);
  EXPECT_LE(std::abs(r.camera.cx - truth.cx), 0.5);
  EXPECT_LE(std::abs(r.camera.cy - truth.cy), 0.5);
  EXPECT_LE(s.distortion.max_covered_px, 0.05);
  EXPECT_LE(s.distortion.rms_px, 0.02);
  EXPECT_LE(s.distortion.max_px, whole_image ? 0.05 : 0.1);
  // The reported uncertainty is honest: the errors are within a few sigma.
  EXPECT_LE(std::abs(r.camera.fx - truth.fx), 4 * r.std_dev[0] + 1e-3);
  EXPECT_LE(std::abs(r.camera.cx - truth.cx), 4 * r.std_dev[2] + 1e-3);
  EXPECT_LE(std::abs(r.camera.cy - truth.cy), 4 * r.std_dev[3] + 1e-3);
}

BoardSpec Checkerboard() {
  BoardSpec b;
  b.cols = 11;
  b.rows = 8;
  b.square_mm = 25;
  return b;
}

TEST(Intrinsics, CheckerboardOnDemoCamera) {
  const PinholeCamera truth = ConfigRig("demo_rig.yaml").cameras[0];
  const BoardSpec board = Checkerboard();
  const Simulated s = Simulate(
      truth, board, MakeCheckerboardTarget(board.cols, board.rows, board.square_mm), 60, 2);
  ExpectIssueAccuracy(s, truth, false);
  // Into a rig: a new camera gets the identity pose, an existing one keeps its pose.
  Rig rig = ConfigRig("demo_rig.yaml");
  IntrinsicsResult renamed = s.result;
  renamed.camera.name = "cam9";
  UpdateRigIntrinsics(&rig, renamed);
  ASSERT_EQ(rig.cameras.size(), 7u);
  EXPECT_TRUE(rig.cameras[6].rotation.isIdentity());
  EXPECT_DOUBLE_EQ(rig.cameras[6].fx, s.result.camera.fx);
  const Eigen::Matrix3d r0 = rig.cameras[0].rotation;
  UpdateRigIntrinsics(&rig, s.result);
  EXPECT_EQ(rig.cameras.size(), 7u);
  EXPECT_TRUE(rig.cameras[0].rotation.isApprox(r0));
  EXPECT_DOUBLE_EQ(rig.cameras[0].dist[0], s.result.camera.dist[0]);
  EXPECT_NEAR(rig.camera_quality["cam0"]["intrinsics_rms_px"], s.result.rms_px, 1e-12);
}

TEST(Intrinsics, CheckerboardOnWideAngleCamera) {
  // The ring rig's 77° lens with stronger barrel distortion.
  const PinholeCamera truth = ConfigRig("ring8_rig.yaml").cameras[3];
  const BoardSpec board = Checkerboard();
  const Simulated s = Simulate(
      truth, board, MakeCheckerboardTarget(board.cols, board.rows, board.square_mm), 80, 3);
  ExpectIssueAccuracy(s, truth, false);
}

TEST(Intrinsics, Charuco) {
  if (!CharucoSupported()) GTEST_SKIP() << "this build has no OpenCV aruco module";
  const PinholeCamera truth = ConfigRig("demo_rig.yaml").cameras[1];
  BoardSpec board;
  board.kind = BoardSpec::Kind::kCharuco;
  board.cols = 12;
  board.rows = 9;
  board.square_mm = 24;
  board.marker_mm = 12;  // half a square: a wide white margin for the corner refinement
  board.dictionary = "DICT_4X4_100";
  ASSERT_EQ(board.Check(), "");
  // 12 texels a square: each marker bit (4 + 2 border across 6 texels) is one whole texel, so
  // edges stay exact.
  int w = 0, h = 0;
  Eigen::Vector2d origin;
  std::vector<uint8_t> texels = DrawBoard(board, 12, 12, &w, &h, &origin);
  const PlanarTarget target =
      MakeImageTarget(std::move(texels), w, h, board.square_mm / 12, origin);
  // Smaller in the image than the checkerboards, and partly out of it: its corners reach the
  // image's corners.
  const Simulated s = Simulate(truth, board, target, 60, 4, 0.2, 0.4);
  ExpectIssueAccuracy(s, truth, true);
}

TEST(Intrinsics, RejectsBlurredViews) {
  const PinholeCamera truth = ConfigRig("demo_rig.yaml").cameras[0];
  const BoardSpec board = Checkerboard();
  const PlanarTarget target = MakeCheckerboardTarget(board.cols, board.rows, board.square_mm);
  const std::vector<Eigen::Vector3d> outline = {
      {-25, -25, 0}, {275, -25, 0}, {-25, 200, 0}, {275, 200, 0}};
  const auto poses = MakeTargetPoses(truth, outline, 2, 9, 20);
  ASSERT_EQ(poses.size(), 2u);
  TargetRenderOptions sharp, blurred;
  blurred.blur_px = 2.5;
  std::vector<uint8_t> img;
  IntrinsicsCalibrator cal(board);
  BoardDetection det;
  TargetRenderer(truth, sharp).Render(target, poses[0], 1, &img);
  EXPECT_EQ(cal.AddImage(img.data(), truth.width, truth.height, truth.width, "sharp", &det),
            IntrinsicsCalibrator::ViewStatus::kAccepted);
  std::printf("sharp view: edge width %.2f px\n", det.edge_width_px);
  EXPECT_LT(det.edge_width_px, 3.0);
  TargetRenderer(truth, blurred).Render(target, poses[1], 2, &img);
  EXPECT_EQ(cal.AddImage(img.data(), truth.width, truth.height, truth.width, "blurred", &det),
            IntrinsicsCalibrator::ViewStatus::kBlurred);
  std::printf("blurred view (sigma 2.5 px): edge width %.2f px\n", det.edge_width_px);
  EXPECT_GT(det.edge_width_px, 5.0);
  // The same pose again (new noise) is a near duplicate.
  TargetRenderer(truth, sharp).Render(target, poses[0], 3, &img);
  EXPECT_EQ(cal.AddImage(img.data(), truth.width, truth.height, truth.width, "again"),
            IntrinsicsCalibrator::ViewStatus::kDuplicate);
  // No board at all.
  std::fill(img.begin(), img.end(), 40);
  EXPECT_EQ(cal.AddImage(img.data(), truth.width, truth.height, truth.width, "empty"),
            IntrinsicsCalibrator::ViewStatus::kNoBoard);
  EXPECT_EQ(cal.accepted(), 1);
  EXPECT_EQ(cal.rejected_blurred(), 1);
  EXPECT_EQ(cal.rejected_duplicate(), 1);
  EXPECT_EQ(cal.rejected_no_board(), 1);
  // Too few views: bad, and it says why.
  const IntrinsicsResult r = cal.Calibrate("cam0");
  EXPECT_EQ(r.verdict, Verdict::kBad);
  ASSERT_FALSE(r.reasons.empty());
  EXPECT_NE(r.reasons[0].find("usable views"), std::string::npos) << r.reasons[0];
  // Another image size is an input error.
  EXPECT_THROW(cal.AddImage(img.data(), 640, 480, 640, "small"), InputError);
}

TEST(Intrinsics, BoardChecks) {
  BoardSpec b;
  b.cols = 7;
  b.rows = 7;
  EXPECT_NE(b.Check(), "");  // square: ambiguous orientation
  b.rows = 5;
  EXPECT_EQ(b.Check(), "");
  EXPECT_EQ(b.CornerCount(), 35);
  EXPECT_EQ(b.CornerPositions()[8], Eigen::Vector3d(1 * 25, 1 * 25, 0));
  b.kind = BoardSpec::Kind::kCharuco;
  b.marker_mm = 30;  // larger than the square
  EXPECT_NE(b.Check(), "");
  b.marker_mm = 18;
  b.dictionary = "DICT_NOPE";
  if (CharucoSupported()) {
    EXPECT_NE(b.Check().find("unknown ArUco dictionary"), std::string::npos);
  }
}

}  // namespace
}  // namespace yubi
