// Intrinsic calibration on real boards filmed by other people: OpenCV's sample chessboard against
// OpenCV's own published result, and caliscope's hand-held inverted ChArUco board on four webcams
// against OpenCV's own ChArUco detection and caliscope's calibration.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "calibration/intrinsics.h"
#include "util/testing/real_data.h"

#if __has_include(<opencv2/aruco/charuco.hpp>)
#include <opencv2/aruco/charuco.hpp>
#define YUBI_TEST_HAVE_ARUCO 1
#endif

namespace yubi {
namespace {

double Seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// OpenCV's modules/python/test/test_calibration.py: findChessboardCorners, cornerSubPix with a
// 5 × 5 (half) window, calibrateCamera without flags over left01…left14 (no left10).
constexpr double kOpenCvRms = 0.196334638034, kOpenCvRmsTol = 0.01;
constexpr double kOpenCvK[4] = {532.80992189, 532.93346422, 342.4952186,
                                233.8879292};  // fx fy cx cy
constexpr double kOpenCvKTol = 10;             // L1 of the camera matrix's difference
constexpr double kOpenCvDist[5] = {-2.81325576e-01, 2.91130406e-02, 1.21234330e-03, -1.40825372e-04,
                                   1.54865844e-01};
constexpr double kOpenCvDistTol = 0.05;  // L1

IntrinsicsResult CalibrateOpenCvChessboard(const std::string& dir, IntrinsicsCalibrator* cal) {
  for (int i = 1; i <= 14; ++i) {
    if (i == 10) continue;
    char name[32];
    std::snprintf(name, sizeof name, "left%02d.jpg", i);
    const cv::Mat grey = cv::imread(dir + "/" + name, cv::IMREAD_GRAYSCALE);
    EXPECT_FALSE(grey.empty()) << name;
    if (grey.empty()) continue;
    BoardDetection det;
    const auto status =
        cal->AddImage(grey.data, grey.cols, grey.rows, static_cast<int>(grey.step), name, &det);
    EXPECT_EQ(status, IntrinsicsCalibrator::ViewStatus::kAccepted)
        << name << ": " << ViewStatusName(status) << " " << det.problem << " edge width "
        << det.edge_width_px;
  }
  return cal->Calibrate("left");
}

double KL1(const PinholeCamera& c) {
  return std::abs(c.fx - kOpenCvK[0]) + std::abs(c.fy - kOpenCvK[1]) +
         std::abs(c.cx - kOpenCvK[2]) + std::abs(c.cy - kOpenCvK[3]);
}
double DistL1(const PinholeCamera& c) {
  double s = 0;
  for (int i = 0; i < 5; ++i) s += std::abs(c.dist[i] - kOpenCvDist[i]);
  return s;
}

BoardSpec OpenCvChessboard() {
  BoardSpec b;
  b.cols = 9;
  b.rows = 6;
  b.square_mm = 25;  // any: intrinsics do not depend on the board's scale
  return b;
}

void PrintAgainstOpenCv(const char* what, const IntrinsicsResult& r) {
  std::printf(
      "%s: %d views, RMS %.6f px (OpenCV %.6f), fx %.3f fy %.3f cx %.3f cy %.3f (K L1 %.3f), "
      "dist %.5f %.5f %.6f %.6f %.5f (L1 %.4f)\n",
      what, r.views_used, r.rms_px, kOpenCvRms, r.camera.fx, r.camera.fy, r.camera.cx, r.camera.cy,
      KL1(r.camera), r.camera.dist[0], r.camera.dist[1], r.camera.dist[2], r.camera.dist[3],
      r.camera.dist[4], DistL1(r.camera));
}

// With OpenCV's method (its window, no smoothing, every view, one solve), yubi reproduces OpenCV's
// published figures within OpenCV's own tolerances.
TEST(IntrinsicsRealData, OpenCvChessboardWithOpenCvsMethod) {
  YUBI_REQUIRE_REAL_DATA(dir, "opencv_chessboard/left01.jpg");
  IntrinsicsOptions o;
  o.subpix_half_window = 5;
  o.subpix_smoothing_px = 0;
  o.drop_outliers = false;
  IntrinsicsCalibrator cal(OpenCvChessboard(), o);
  const IntrinsicsResult r = CalibrateOpenCvChessboard(dir.substr(0, dir.rfind('/')), &cal);
  PrintAgainstOpenCv("OpenCV's method", r);
  ASSERT_EQ(r.views_used, 13);
  EXPECT_LT(std::abs(r.rms_px - kOpenCvRms), kOpenCvRmsTol);
  EXPECT_LT(KL1(r.camera), kOpenCvKTol);
  EXPECT_LT(DistL1(r.camera), kOpenCvDistTol);
}

// yubi's own method (a window sized from the corner spacing, a lightly smoothed image, outlier
// corners dropped) on the same images.
TEST(IntrinsicsRealData, OpenCvChessboardWithYubisMethod) {
  YUBI_REQUIRE_REAL_DATA(dir, "opencv_chessboard/left01.jpg");
  IntrinsicsCalibrator cal(OpenCvChessboard());
  const IntrinsicsResult r = CalibrateOpenCvChessboard(dir.substr(0, dir.rfind('/')), &cal);
  PrintAgainstOpenCv("yubi's method", r);
  std::printf("%s", r.ToText().c_str());
  ASSERT_EQ(r.views_used, 13);
  EXPECT_EQ(r.verdict, Verdict::kGood);
  EXPECT_LT(KL1(r.camera), kOpenCvKTol);
  // Its larger window and smoothing fit the corners more tightly (RMS 0.175 px, from 0.195 with
  // OpenCV's window: the window is most of it), and k2, k3 trade off (k3 ± 0.12): the distortion
  // coefficients differ by more than OpenCV's L1 tolerance, the mapping they make does not. Every
  // corner's undistorted ray through OpenCV's published camera, projected through yubi's, lands
  // within a fraction of a pixel of the corner.
  EXPECT_LT(r.rms_px, kOpenCvRms);
  const cv::Mat K_ref =
      (cv::Mat_<double>(3, 3) << kOpenCvK[0], 0, kOpenCvK[2], 0, kOpenCvK[1], kOpenCvK[3], 0, 0, 1);
  const cv::Mat D_ref(5, 1, CV_64F, const_cast<double*>(kOpenCvDist));
  const PinholeCamera& c = r.camera;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
  const cv::Mat D(5, 1, CV_64F, const_cast<double*>(c.dist.data()));
  std::vector<cv::Point2f> px, rays, back;
  for (const Eigen::Vector2d& p : cal.AllCorners()) px.emplace_back(p.x(), p.y());
  cv::undistortPoints(px, rays, K_ref, D_ref);
  std::vector<cv::Point3f> rays3;
  for (const auto& q : rays) rays3.emplace_back(q.x, q.y, 1.0f);
  cv::projectPoints(rays3, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, D, back);
  double worst = 0;
  for (size_t i = 0; i < px.size(); ++i) worst = std::max(worst, double(cv::norm(back[i] - px[i])));
  std::printf("OpenCV's published camera vs yubi's: at most %.3f px apart over %zu corners\n",
              worst, px.size());
  EXPECT_LT(worst, 0.5);
}

#ifdef YUBI_TEST_HAVE_ARUCO
// caliscope's calibration (camera_array.toml, [cameras.N]): fx fy cx cy and k1 k2 p1 p2 k3.
struct CaliscopeCamera {
  double k[4] = {0, 0, 0, 0};
  double dist[5] = {0, 0, 0, 0, 0};
  double rms = 0;
};
CaliscopeCamera ReadCaliscopeCamera(const std::string& path, int cam) {
  std::ifstream in(path);
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string text = ss.str();
  CaliscopeCamera out;
  const size_t at = text.find("[cameras." + std::to_string(cam) + "]");
  if (at == std::string::npos) {
    ADD_FAILURE() << path << ": no [cameras." << cam << "]";
    return out;
  }
  auto numbers = [&](const std::string& key) {
    std::vector<double> v;
    const size_t k = text.find("\n" + key + " = ", at);
    if (k == std::string::npos) return v;
    const std::string line = text.substr(k + 1, text.find('\n', k + 1) - k - 1);
    const std::regex number(R"([-+]?[0-9]*\.?[0-9]+(?:[eE][-+]?[0-9]+)?)");
    for (auto it = std::sregex_iterator(line.begin() + key.size(), line.end(), number);
         it != std::sregex_iterator(); ++it)
      v.push_back(std::stod(it->str()));
    return v;
  };
  const std::vector<double> m = numbers("matrix"), d = numbers("distortions"), e = numbers("error");
  if (m.size() != 9 || d.size() != 5 || e.size() != 1) {
    ADD_FAILURE() << path << ": [cameras." << cam << "] has no 3 × 3 matrix, 5 distortions, error";
    return out;
  }
  out.k[0] = m[0];
  out.k[1] = m[4];
  out.k[2] = m[2];
  out.k[3] = m[5];
  for (int i = 0; i < 5; ++i) out.dist[i] = d[i];
  out.rms = e[0];
  return out;
}

// The board of caliscope's charuco.toml: 4 × 5 squares of 54 mm, markers 0.75 of a square,
// DICT_4X4_1000, printed inverted (white markers on black).
BoardSpec CaliscopeBoard() {
  BoardSpec b;
  b.kind = BoardSpec::Kind::kCharuco;
  b.cols = 4;
  b.rows = 5;
  b.square_mm = 54;
  b.marker_mm = 0.75 * 54;
  b.dictionary = "DICT_4X4_1000";
  return b;
}

class CaliscopeCharuco : public ::testing::TestWithParam<int> {};

// Every frame in which OpenCV's own ChArUco detection finds the board (at least 4 interpolated
// corners, found in the inverted image as caliscope does) is a view for yubi too, found without
// being told the board is inverted.
TEST_P(CaliscopeCharuco, FindsTheViewsOpenCvFinds) {
  if (!CharucoSupported()) GTEST_SKIP() << "this build has no OpenCV aruco module";
  const int cam = GetParam();
  YUBI_REQUIRE_REAL_DATA(video, "caliscope/post_optimization/calibration/extrinsic/cam_" +
                                    std::to_string(cam) + ".mp4");
  YUBI_REQUIRE_REAL_DATA(toml, "caliscope/post_optimization/camera_array.toml");
  const auto t0 = std::chrono::steady_clock::now();
  cv::VideoCapture cap(video);
  ASSERT_TRUE(cap.isOpened()) << video;
  const BoardSpec board = CaliscopeBoard();
  const auto dictionary = cv::aruco::getPredefinedDictionary(cv::aruco::DICT_4X4_1000);
  const auto cv_board =
      cv::aruco::CharucoBoard::create(board.cols, board.rows, static_cast<float>(board.square_mm),
                                      static_cast<float>(board.marker_mm), dictionary);
  IntrinsicsCalibrator cal(board);
  int frames = 0, opencv_views = 0, opencv_posed = 0, opencv_whole = 0, yubi_found = 0,
      found_not_opencv = 0, opencv_not_found = 0;
  double opencv_s = 0;
  std::vector<BoardDetection> accepted;
  cv::Mat frame, grey, inverted;
  while (cap.read(frame)) {
    cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
    const auto t1 = std::chrono::steady_clock::now();
    cv::bitwise_not(grey, inverted);
    std::vector<std::vector<cv::Point2f>> marker_corners;
    std::vector<int> marker_ids, ids;
    std::vector<cv::Point2f> corners;
    cv::aruco::detectMarkers(inverted, dictionary, marker_corners, marker_ids);
    if (!marker_ids.empty())
      cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, inverted, cv_board, corners,
                                           ids);
    opencv_s += Seconds(t1);
    // A view OpenCV can calibrate with: 4 corners or more, not all on one line of the board
    // (calibrateCamera fails on such a view).
    std::vector<cv::Point2f> on_board;
    for (int id : ids)
      on_board.emplace_back(cv_board->chessboardCorners[id].x, cv_board->chessboardCorners[id].y);
    const bool opencv_found = ids.size() >= 4 && cv::minAreaRect(on_board).size.area() >
                                                     0.25 * board.square_mm * board.square_mm;
    opencv_views += ids.size() >= 4;
    opencv_posed += opencv_found;
    opencv_whole += static_cast<int>(ids.size()) == board.CornerCount();
    BoardDetection det;
    const auto status = cal.AddImage(grey.data, grey.cols, grey.rows, static_cast<int>(grey.step),
                                     "frame " + std::to_string(frames), &det);
    yubi_found += det.found;
    if (status == IntrinsicsCalibrator::ViewStatus::kAccepted) accepted.push_back(det);
    found_not_opencv += det.found && !opencv_found;
    opencv_not_found += !det.found && opencv_found;
    if (det.found != opencv_found)
      std::printf("frame %d: OpenCV %zu corners, yubi %s (%zu corners%s)\n", frames, ids.size(),
                  ViewStatusName(status), det.ids.size(),
                  det.problem.empty() ? "" : (": " + det.problem).c_str());
    ++frames;
  }
  const IntrinsicsResult r = cal.Calibrate("cam_" + std::to_string(cam));
  const CaliscopeCamera ref = ReadCaliscopeCamera(toml, cam);
  std::printf(
      "cam_%d: %d frames; OpenCV finds the board in %d (%d whole, %d not on one line, %.2f s); "
      "yubi in %d, accepts %d (%d blurred, %d near duplicates), %d only yubi, %d only OpenCV; "
      "%.2f s in all\n",
      cam, frames, opencv_views, opencv_whole, opencv_posed, opencv_s, yubi_found, cal.accepted(),
      cal.rejected_blurred(), cal.rejected_duplicate(), found_not_opencv, opencv_not_found,
      Seconds(t0));
  std::printf("%s", r.ToText().c_str());
  std::printf(
      "  caliscope: fx %.3f fy %.3f cx %.3f cy %.3f  k1 %.6f k2 %.6f p1 %.6f p2 %.6f k3 %.6f (RMS "
      "%.3f px, from other videos)\n",
      ref.k[0], ref.k[1], ref.k[2], ref.k[3], ref.dist[0], ref.dist[1], ref.dist[2], ref.dist[3],
      ref.dist[4], ref.rms);
  // caliscope's own detections of this camera (xy_CHARUCO.csv) name the same frames as OpenCV's.
  EXPECT_EQ(frames, 57);
  EXPECT_LE(std::abs(yubi_found - opencv_posed), 2);
  EXPECT_LE(opencv_not_found, 2);
  EXPECT_LE(found_not_opencv, 2);
  EXPECT_GE(cal.accepted(), yubi_found / 3);  // near duplicates are a board held still, no more
  // These videos show the board in the middle of the image only (10–20 % of it): too little for
  // a camera's intrinsics, which caliscope took from other videos. yubi says so.
  EXPECT_EQ(r.verdict, Verdict::kBad);
  ASSERT_GE(r.views_used, 8);
  EXPECT_LT(r.rms_px, 0.3);
  // Yet the corners yubi found agree with caliscope's camera: through its K and distortion (fixed),
  // each view's best pose reprojects them within a pixel.
  const cv::Mat K =
      (cv::Mat_<double>(3, 3) << ref.k[0], 0, ref.k[2], 0, ref.k[1], ref.k[3], 0, 0, 1);
  const cv::Mat D(5, 1, CV_64F, const_cast<double*>(ref.dist));
  const std::vector<Eigen::Vector3d> where = board.CornerPositions();
  double sq = 0;
  int n = 0;
  for (const BoardDetection& d : accepted) {
    std::vector<cv::Point3f> obj;
    std::vector<cv::Point2f> px, back;
    for (size_t i = 0; i < d.ids.size(); ++i) {
      obj.emplace_back(where[d.ids[i]].x(), where[d.ids[i]].y(), 0.0f);
      px.emplace_back(d.corners[i].x(), d.corners[i].y());
    }
    cv::Mat rvec, tvec;
    ASSERT_TRUE(cv::solvePnP(obj, px, K, D, rvec, tvec, false, cv::SOLVEPNP_IPPE) ||
                cv::solvePnP(obj, px, K, D, rvec, tvec, false, cv::SOLVEPNP_ITERATIVE));
    cv::solvePnPRefineLM(obj, px, K, D, rvec, tvec);
    cv::projectPoints(obj, rvec, tvec, K, D, back);
    for (size_t i = 0; i < px.size(); ++i) sq += std::pow(cv::norm(back[i] - px[i]), 2);
    n += static_cast<int>(px.size());
  }
  const double rms_caliscope = std::sqrt(sq / n);
  std::printf(
      "  yubi's %d accepted views through caliscope's camera: RMS %.3f px over %d corners\n",
      static_cast<int>(accepted.size()), rms_caliscope, n);
  EXPECT_LT(rms_caliscope, 1.0);
}

INSTANTIATE_TEST_SUITE_P(FourWebcams, CaliscopeCharuco, ::testing::Values(0, 1, 2, 3));
#endif  // YUBI_TEST_HAVE_ARUCO

}  // namespace
}  // namespace yubi
