#include "calibration/intrinsics.h"

#include <ceres/ceres.h>
#include <ceres/rotation.h>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgproc.hpp>

#include "util/error.h"
#include "util/stats.h"

#if __has_include(<opencv2/aruco/charuco.hpp>)
#include <opencv2/aruco/charuco.hpp>
#define YUBI_HAVE_ARUCO 1
#endif

namespace yubi {
namespace {

#ifdef YUBI_HAVE_ARUCO
struct DictionaryName {
  const char* name;
  cv::aruco::PREDEFINED_DICTIONARY_NAME id;
  int bits;  // marker side in bits, without the border
};
constexpr DictionaryName kDictionaries[] = {
    {"DICT_4X4_50", cv::aruco::DICT_4X4_50, 4},
    {"DICT_4X4_100", cv::aruco::DICT_4X4_100, 4},
    {"DICT_4X4_250", cv::aruco::DICT_4X4_250, 4},
    {"DICT_4X4_1000", cv::aruco::DICT_4X4_1000, 4},
    {"DICT_5X5_50", cv::aruco::DICT_5X5_50, 5},
    {"DICT_5X5_100", cv::aruco::DICT_5X5_100, 5},
    {"DICT_5X5_250", cv::aruco::DICT_5X5_250, 5},
    {"DICT_5X5_1000", cv::aruco::DICT_5X5_1000, 5},
    {"DICT_6X6_50", cv::aruco::DICT_6X6_50, 6},
    {"DICT_6X6_100", cv::aruco::DICT_6X6_100, 6},
    {"DICT_6X6_250", cv::aruco::DICT_6X6_250, 6},
    {"DICT_6X6_1000", cv::aruco::DICT_6X6_1000, 6},
    {"DICT_7X7_50", cv::aruco::DICT_7X7_50, 7},
    {"DICT_7X7_100", cv::aruco::DICT_7X7_100, 7},
    {"DICT_7X7_250", cv::aruco::DICT_7X7_250, 7},
    {"DICT_7X7_1000", cv::aruco::DICT_7X7_1000, 7},
    {"DICT_ARUCO_ORIGINAL", cv::aruco::DICT_ARUCO_ORIGINAL, 5},
};

const DictionaryName* FindDictionary(const std::string& name) {
  for (const auto& d : kDictionaries)
    if (name == d.name) return &d;
  return nullptr;
}

cv::Ptr<cv::aruco::CharucoBoard> MakeCharucoBoard(const BoardSpec& b) {
  const DictionaryName* d = FindDictionary(b.dictionary);
  return cv::aruco::CharucoBoard::create(b.cols, b.rows, static_cast<float>(b.square_mm),
                                         static_cast<float>(b.marker_mm),
                                         cv::aruco::getPredefinedDictionary(d->id));
}
#endif

double Bilinear(const uint8_t* img, int w, int h, int stride, double x, double y) {
  x = std::clamp(x, 0.0, w - 1.001);
  y = std::clamp(y, 0.0, h - 1.001);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const double fx = x - x0, fy = y - y0;
  const uint8_t* r0 = img + static_cast<size_t>(y0) * stride + x0;
  const uint8_t* r1 = r0 + stride;
  return (1 - fy) * ((1 - fx) * r0[0] + fx * r0[1]) + fy * ((1 - fx) * r1[0] + fx * r1[1]);
}

// Why `ids` (with their image positions `px`) make no well-conditioned view, or "": fewer than
// `min_corners`, all on one line of the board (no plane, no pose: OpenCV's pose initialisation
// fails on them), or on nearly one line in the image (the board seen edge-on).
std::string SpreadProblem(const BoardSpec& board, const std::vector<int>& ids,
                          const std::vector<Eigen::Vector2d>& px, int min_corners,
                          double min_ratio) {
  if (static_cast<int>(ids.size()) < min_corners)
    return "only " + std::to_string(ids.size()) + " usable corners (need " +
           std::to_string(min_corners) + ")";
  const std::vector<Eigen::Vector3d> where = board.CornerPositions();
  // Eigenvalues of the points' 2-D scatter: the smaller one is their spread across their line.
  auto scatter = [](const std::vector<Eigen::Vector2d>& p) {
    Eigen::Vector2d mean = Eigen::Vector2d::Zero();
    for (const auto& q : p) mean += q;
    mean /= static_cast<double>(p.size());
    Eigen::Matrix2d c = Eigen::Matrix2d::Zero();
    for (const auto& q : p) c += (q - mean) * (q - mean).transpose();
    return Eigen::Vector2d(
        Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d>(c / p.size()).eigenvalues());  // ascending
  };
  std::vector<Eigen::Vector2d> on_board;
  for (int id : ids) on_board.push_back(where[id].head<2>() / board.square_mm);
  // Lattice points off one line spread at least ~0.1 square across it.
  if (scatter(on_board)[0] < 0.01) return "its corners lie on one line of the board: no pose";
  const Eigen::Vector2d e = scatter(px);
  if (!(e[0] >= min_ratio * min_ratio * e[1]))
    return "the board is seen edge-on (its corners nearly on one line in the image)";
  return "";
}

// One board corner seen in one view: its reprojection error (px) through the intrinsics
// {fx, fy, cx, cy, k1, k2, p1, p2, k3} and the view's pose {angle-axis, t} (cam_from_board).
struct BoardCornerCost {
  BoardCornerCost(const cv::Point3f& board, const cv::Point2f& px)
      : x(board.x), y(board.y), u(px.x), v(px.y) {}
  template <typename T>
  bool operator()(const T* intr, const T* pose, T* residual) const {
    const T p[3] = {T(x), T(y), T(0)};
    T uv[2];
    if (!CameraModel::ImgFromWorld(intr, intr + 4, pose, pose + 3, p, uv)) return false;
    residual[0] = uv[0] - T(u);
    residual[1] = uv[1] - T(v);
    return true;
  }
  double x, y, u, v;
};

struct Solution {
  double rms_px = 1e300;
  std::array<double, 9> intr{};  // fx fy cx cy k1 k2 p1 p2 k3
  std::array<double, 9> std_dev{};
  std::vector<std::array<double, 6>> poses;
  std::vector<double> view_rms_px;
};

// The least-squares calibration OpenCV's calibrateCamera solves (fx, fy, cx, cy, k1, k2, p1, p2,
// k3 and every view's pose), from the start `intr` with every pose from solvePnP through it. Ceres
// keeps each pose's corners to themselves (Schur complement), where calibrateCamera decomposes the
// whole normal matrix by SVD on every step: seconds for a few dozen views, minutes for hundreds.
// Throws cv::Exception when a view gives no pose.
Solution SolveIntrinsics(const std::vector<std::vector<cv::Point3f>>& obj,
                         const std::vector<std::vector<cv::Point2f>>& img,
                         const std::array<double, 9>& start) {
  Solution s;
  s.intr = start;
  const cv::Mat K =
      (cv::Mat_<double>(3, 3) << start[0], 0, start[2], 0, start[1], start[3], 0, 0, 1);
  const cv::Mat D = (cv::Mat_<double>(5, 1) << start[4], start[5], start[6], start[7], start[8]);
  ceres::Problem problem;
  s.poses.resize(obj.size());
  int corners = 0;
  for (size_t v = 0; v < obj.size(); ++v) {
    // A pose to start from: planar PnP, else OpenCV's iterative one, else the board straight
    // ahead (the solve moves it).
    cv::Mat rvec, tvec;
    bool posed = false;
    for (const int method : {cv::SOLVEPNP_IPPE, cv::SOLVEPNP_ITERATIVE}) {
      rvec.release();
      tvec.release();
      posed = cv::solvePnP(obj[v], img[v], K, D, rvec, tvec, false, method) && rvec.total() == 3 &&
              tvec.total() == 3 && cv::checkRange(rvec) && cv::checkRange(tvec) &&
              tvec.at<double>(2) > 0;
      if (posed) break;
    }
    for (int i = 0; i < 3; ++i) {
      s.poses[v][i] = posed ? rvec.at<double>(i) : 0.0;
      s.poses[v][3 + i] = posed ? tvec.at<double>(i) : (i == 2 ? start[0] : 0.0);
    }
    for (size_t i = 0; i < obj[v].size(); ++i)
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<BoardCornerCost, 2, 9, 6>(
                                   new BoardCornerCost(obj[v][i], img[v][i])),
                               nullptr, s.intr.data(), s.poses[v].data());
    corners += static_cast<int>(obj[v].size());
  }
  ceres::Solver::Options opt;
  opt.linear_solver_type = ceres::DENSE_SCHUR;
  opt.max_num_iterations = 200;
  opt.function_tolerance = 1e-15;
  opt.gradient_tolerance = 1e-15;
  opt.parameter_tolerance = 1e-13;
  opt.num_threads = 1;
  ceres::Solver::Summary summary;
  ceres::Solve(opt, &problem, &summary);
  if (!summary.IsSolutionUsable()) return s;
  double sq = 0;
  for (size_t v = 0; v < obj.size(); ++v) {
    double view_sq = 0;
    for (size_t i = 0; i < obj[v].size(); ++i) {
      double r[2] = {0, 0};
      BoardCornerCost(obj[v][i], img[v][i])(s.intr.data(), s.poses[v].data(), r);
      view_sq += r[0] * r[0] + r[1] * r[1];
    }
    s.view_rms_px.push_back(std::sqrt(view_sq / obj[v].size()));
    sq += view_sq;
  }
  s.rms_px = std::sqrt(sq / corners);
  // One sigma as OpenCV reports it: the intrinsics' block of (JᵀJ)⁻¹ (poses marginalised),
  // scaled by the residual variance.
  // OpenCV divides by the corner count, not the residual count (2 per corner): its sigmas are
  // √2 larger than the textbook ones. Kept, so the figures and thresholds read as OpenCV's.
  const int dof = corners - 9 - 6 * static_cast<int>(obj.size());
  const std::vector<std::pair<const double*, const double*>> blocks = {
      {s.intr.data(), s.intr.data()}};
  // Sparse QR first (fast for many views); a rank-deficient problem (too little data) gets the
  // pseudo-inverse's figures, as OpenCV's SVD gives.
  for (const auto algorithm : {ceres::SPARSE_QR, ceres::DENSE_SVD}) {
    if (dof <= 0) break;
    ceres::Covariance::Options copt;
    copt.algorithm_type = algorithm;
    copt.null_space_rank = -1;
    ceres::Covariance cov(copt);
    double c[81];
    if (cov.Compute(blocks, &problem) && cov.GetCovarianceBlock(s.intr.data(), s.intr.data(), c)) {
      const double sigma2 = sq / dof;
      for (int i = 0; i < 9; ++i) s.std_dev[i] = std::sqrt(std::max(0.0, c[i * 9 + i] * sigma2));
      break;
    }
  }
  return s;
}

}  // namespace

std::string BoardSpec::Check() const {
  if (kind == Kind::kCheckerboard) {
    if (cols < 2 || rows < 2) return "a checkerboard needs at least 2 × 2 inner corners";
    if (cols == rows)
      return "a square checkerboard (" + std::to_string(cols) + " × " + std::to_string(rows) +
             ") has an ambiguous orientation: use different inner-corner counts";
  } else {
    if (cols < 3 || rows < 3) return "a ChArUco board needs at least 3 × 3 squares";
    if (!(marker_mm > 0 && marker_mm < square_mm))
      return "the ChArUco marker size must be positive and smaller than the square";
#ifdef YUBI_HAVE_ARUCO
    if (FindDictionary(dictionary) == nullptr)
      return "unknown ArUco dictionary '" + dictionary + "' (e.g. DICT_4X4_50, DICT_5X5_100)";
#else
    return "this build has no OpenCV aruco module: ChArUco boards are not supported";
#endif
  }
  if (!(square_mm > 0)) return "the square size must be positive";
  return "";
}

int BoardSpec::CornerCount() const {
  return kind == Kind::kCheckerboard ? cols * rows : (cols - 1) * (rows - 1);
}

std::vector<Eigen::Vector3d> BoardSpec::CornerPositions() const {
  std::vector<Eigen::Vector3d> out;
  if (kind == Kind::kCheckerboard) {
    for (int r = 0; r < rows; ++r)
      for (int c = 0; c < cols; ++c) out.emplace_back(c * square_mm, r * square_mm, 0);
  } else {
    for (int r = 0; r < rows - 1; ++r)
      for (int c = 0; c < cols - 1; ++c)
        out.emplace_back((c + 1) * square_mm, (r + 1) * square_mm, 0);
  }
  return out;
}

std::vector<std::array<int, 2>> BoardSpec::AdjacentCorners() const {
  const int nc = kind == Kind::kCheckerboard ? cols : cols - 1;
  const int nr = kind == Kind::kCheckerboard ? rows : rows - 1;
  std::vector<std::array<int, 2>> out;
  for (int r = 0; r < nr; ++r)
    for (int c = 0; c < nc; ++c) {
      if (c + 1 < nc) out.push_back({r * nc + c, r * nc + c + 1});
      if (r + 1 < nr) out.push_back({r * nc + c, (r + 1) * nc + c});
    }
  return out;
}

bool CharucoSupported() {
#ifdef YUBI_HAVE_ARUCO
  return true;
#else
  return false;
#endif
}

std::vector<uint8_t> DrawBoard(const BoardSpec& board, int px_per_square, int margin_px, int* width,
                               int* height, Eigen::Vector2d* origin_px) {
  const std::string problem = board.Check();
  if (!problem.empty()) throw InputError("board: " + problem);
  if (board.kind == BoardSpec::Kind::kCheckerboard) {
    const int sx = board.cols + 1, sy = board.rows + 1;
    *width = sx * px_per_square + 2 * margin_px;
    *height = sy * px_per_square + 2 * margin_px;
    std::vector<uint8_t> img(static_cast<size_t>(*width) * *height, 255);
    for (int y = 0; y < sy * px_per_square; ++y)
      for (int x = 0; x < sx * px_per_square; ++x)
        if ((x / px_per_square + y / px_per_square) % 2 == 0)
          img[static_cast<size_t>(y + margin_px) * *width + x + margin_px] = 0;
    *origin_px = Eigen::Vector2d(margin_px + px_per_square, margin_px + px_per_square);
    return img;
  }
#ifdef YUBI_HAVE_ARUCO
  // OpenCV draws the board's frame x right, y down from the board's top-left outer corner.
  *width = board.cols * px_per_square + 2 * margin_px;
  *height = board.rows * px_per_square + 2 * margin_px;
  cv::Mat img;
  MakeCharucoBoard(board)->draw(cv::Size(*width, *height), img, margin_px, 1);
  *origin_px = Eigen::Vector2d(margin_px, margin_px);
  std::vector<uint8_t> out(static_cast<size_t>(*width) * *height);
  for (int y = 0; y < *height; ++y)
    std::copy_n(img.ptr<uint8_t>(y), *width, out.data() + static_cast<size_t>(y) * *width);
  return out;
#else
  throw InputError("this build has no OpenCV aruco module: ChArUco boards are not supported");
#endif
}

std::string IntrinsicsOptions::Check() const {
  if (!(max_edge_width_px > 0)) return "max_edge_width_px must be positive";
  if (!(duplicate_fraction >= 0 && duplicate_fraction < 0.5))
    return "duplicate_fraction must be in [0, 0.5)";
  if (min_views < 3) return "min_views must be at least 3";
  if (coverage_cols < 1 || coverage_rows < 1) return "the coverage grid needs at least one cell";
  if (!(outlier_view_factor > 1)) return "outlier_view_factor must exceed 1";
  return "";
}

double MeasureEdgeWidth(const uint8_t* image, int width, int height, int stride,
                        const std::vector<Eigen::Vector2d>& corners, const std::vector<int>& ids,
                        const BoardSpec& board) {
  std::map<int, int> index_of;
  for (size_t i = 0; i < ids.size(); ++i) index_of[ids[i]] = static_cast<int>(i);
  std::vector<double> widths;
  constexpr double kStep = 0.25;
  for (const auto& pair : board.AdjacentCorners()) {
    auto a = index_of.find(pair[0]), b = index_of.find(pair[1]);
    if (a == index_of.end() || b == index_of.end()) continue;
    const Eigen::Vector2d pa = corners[a->second], pb = corners[b->second];
    const double d = (pb - pa).norm();
    if (d < 10) continue;
    // The segment between two adjacent corners is an edge between a black and a white square.
    // Across it, away from the corners (and, on a ChArUco board, from the markers inside the white
    // squares: they keep 15 % of a square clear), the grey level rises from black to white.
    const double reach = std::min(0.13 * d, 8.0);
    const Eigen::Vector2d e = (pb - pa) / d, n(-e.y(), e.x());
    const int ns = static_cast<int>(2 * reach / kStep) + 1;
    std::vector<double> profile(ns, 0.0);
    for (double t : {0.4, 0.5, 0.6}) {
      const Eigen::Vector2d m = pa + t * (pb - pa);
      for (int k = 0; k < ns; ++k) {
        const Eigen::Vector2d p = m + (-reach + k * kStep) * n;
        profile[k] += Bilinear(image, width, height, stride, p.x(), p.y());
      }
    }
    const int edge = std::max(1, ns / 7);
    double lo = 0, hi = 0;
    for (int k = 0; k < edge; ++k) {
      lo += profile[k];
      hi += profile[ns - 1 - k];
    }
    lo /= edge;
    hi /= edge;
    if (std::abs(hi - lo) < 3 * 20) continue;  // three samples summed: too little contrast
    if (hi < lo) {
      std::reverse(profile.begin(), profile.end());
      std::swap(lo, hi);
    }
    auto crossing = [&](double level) {
      const double target = lo + level * (hi - lo);
      for (int k = 1; k < ns; ++k)
        if (profile[k] >= target && profile[k - 1] < target)
          return (k - 1 + (target - profile[k - 1]) / (profile[k] - profile[k - 1])) * kStep;
      return -1.0;
    };
    const double s10 = crossing(0.1), s90 = crossing(0.9);
    if (s10 < 0 || s90 < 0) continue;
    widths.push_back(s90 - s10);
  }
  return Median(widths);
}

BoardDetection DetectBoard(const uint8_t* image, int width, int height, int stride,
                           const BoardSpec& board, const IntrinsicsOptions& options,
                           bool inverted_first) {
  BoardDetection det;
  const cv::Mat img(height, width, CV_8UC1, const_cast<uint8_t*>(image), stride);
  if (board.kind == BoardSpec::Kind::kCheckerboard) {
    std::vector<cv::Point2f> pts;
    const cv::Size pattern(board.cols, board.rows);
    bool ok;
    if (options.use_sb) {
      ok = cv::findChessboardCornersSB(img, pattern, pts,
                                       cv::CALIB_CB_EXHAUSTIVE | cv::CALIB_CB_ACCURACY);
    } else {
      // Cheap global thresholds first; the adaptive threshold copes with uneven light but can take
      // seconds on a full-size image (quad linking), so it runs on a half-size copy and the
      // corners are refined at full size below.
      ok = cv::findChessboardCorners(img, pattern, pts, cv::CALIB_CB_FAST_CHECK) ||
           cv::findChessboardCorners(img, pattern, pts,
                                     cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
      if (!ok) {
        cv::Mat half;
        cv::resize(img, half, cv::Size(), 0.5, 0.5, cv::INTER_AREA);
        ok = cv::findChessboardCorners(
            half, pattern, pts,
            cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE | cv::CALIB_CB_FAST_CHECK);
        // Half-size pixel i averages full-size pixels 2i and 2i + 1, centred at 2i + 0.5.
        for (auto& p : pts) p = p * 2.0f + cv::Point2f(0.5f, 0.5f);
      }
      if (ok) {
        // The refinement window should hold one corner's four squares but not the next corner.
        double spacing = 1e9;
        for (const auto& p : board.AdjacentCorners())
          spacing = std::min(spacing, static_cast<double>(cv::norm(pts[p[0]] - pts[p[1]])));
        const int half = options.subpix_half_window > 0
                             ? options.subpix_half_window
                             : std::clamp(static_cast<int>(0.3 * spacing), 2, 8);
        // Refining on a slightly smoothed copy averages sensor noise (~35 % less corner noise in
        // simulation) without moving the saddle point of a symmetric corner.
        // (Into a new buffer: `img` wraps the caller's pixels.)
        cv::Mat smooth;
        if (options.subpix_smoothing_px > 0) {
          cv::GaussianBlur(img, smooth, cv::Size(0, 0), options.subpix_smoothing_px);
        } else {
          smooth = img;
        }
        cv::cornerSubPix(
            smooth, pts, cv::Size(half, half), cv::Size(-1, -1),
            cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4));
      }
    }
    if (!ok) {
      det.problem = "no checkerboard found";
      return det;
    }
    for (size_t i = 0; i < pts.size(); ++i) {
      det.corners.emplace_back(pts[i].x, pts[i].y);
      det.ids.push_back(static_cast<int>(i));
    }
  } else {
#ifdef YUBI_HAVE_ARUCO
    const auto cboard = MakeCharucoBoard(board);
    // Markers and their interpolated corners in one polarity: OpenCV's detector reads black
    // markers on white, so an inverted board is looked for in the inverted image.
    std::vector<cv::Point2f> pts;
    std::vector<int> ids;
    int markers = 0;
    for (int attempt = 0; attempt < 2; ++attempt) {
      const bool inverted = (attempt == 0) == inverted_first;
      cv::Mat in = img;
      if (inverted) cv::bitwise_not(img, in);
      std::vector<std::vector<cv::Point2f>> marker_corners;
      std::vector<int> marker_ids;
      cv::aruco::detectMarkers(in, cboard->dictionary, marker_corners, marker_ids);
      std::vector<cv::Point2f> p;
      std::vector<int> i;
      // A corner needs its two neighbouring markers (OpenCV's minMarkers = 2).
      if (marker_ids.size() >= 2)
        cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, in, cboard, p, i);
      if (i.size() > ids.size() || (ids.empty() && static_cast<int>(marker_ids.size()) > markers)) {
        pts = std::move(p);
        ids = std::move(i);
        markers = static_cast<int>(marker_ids.size());
        det.inverted = inverted;
      }
      if (static_cast<int>(ids.size()) >= options.min_charuco_corners) break;
    }
    if (markers < 2) {
      det.problem = "no ChArUco markers found (in either polarity)";
      return det;
    }
    if (static_cast<int>(ids.size()) < options.min_charuco_corners) {
      det.problem = "only " + std::to_string(ids.size()) + " ChArUco corners (need " +
                    std::to_string(options.min_charuco_corners) + ")";
      return det;
    }
    // OpenCV 4.6 leaves the interpolated corners off by ~0.7 px (in simulation, nearly the same
    // shift for every corner): refine them again, each with a window that stays inside the white
    // margin around the markers next to it.
    std::map<int, int> index_of;
    for (size_t i = 0; i < ids.size(); ++i) index_of[ids[i]] = static_cast<int>(i);
    std::vector<double> spacing(ids.size(), 1e9);
    for (const auto& p : board.AdjacentCorners()) {
      auto a = index_of.find(p[0]), b = index_of.find(p[1]);
      if (a == index_of.end() || b == index_of.end()) continue;
      const double d = cv::norm(pts[a->second] - pts[b->second]);
      spacing[a->second] = std::min(spacing[a->second], d);
      spacing[b->second] = std::min(spacing[b->second], d);
    }
    const double margin = 0.5 * (board.square_mm - board.marker_mm) / board.square_mm;
    cv::Mat smooth;
    if (options.subpix_smoothing_px > 0) {
      cv::GaussianBlur(img, smooth, cv::Size(0, 0), options.subpix_smoothing_px);
    } else {
      smooth = img;
    }
    for (size_t i = 0; i < pts.size(); ++i) {
      if (spacing[i] > 1e8) continue;  // an isolated corner: nothing to size its window by
      const int half = std::clamp(static_cast<int>(0.75 * margin * spacing[i]), 2, 8);
      // A window cut by the image border pulls the corner off: drop such corners.
      if (pts[i].x < half + 1 || pts[i].y < half + 1 || pts[i].x > width - 2 - half ||
          pts[i].y > height - 2 - half)
        continue;
      std::vector<cv::Point2f> one = {pts[i]};
      // A small window first, which no marker edge reaches even from a poor start, then the full
      // one for precision.
      const int small = std::max(2, static_cast<int>(0.35 * margin * spacing[i]));
      const cv::TermCriteria term(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 50, 1e-4);
      cv::cornerSubPix(smooth, one, cv::Size(small, small), cv::Size(-1, -1), term);
      cv::cornerSubPix(smooth, one, cv::Size(half, half), cv::Size(-1, -1), term);
      // A corner that had to move far was interpolated badly (or lost to a marker's edge).
      if (cv::norm(one[0] - pts[i]) > std::max(1.5, 0.5 * half)) continue;
      det.corners.emplace_back(one[0].x, one[0].y);
      det.ids.push_back(ids[i]);
    }
    det.problem = SpreadProblem(board, det.ids, det.corners, options.min_charuco_corners,
                                options.min_spread_ratio);
    if (!det.problem.empty()) {
      det.corners.clear();
      det.ids.clear();
      return det;
    }
#else
    det.problem = "this build has no OpenCV aruco module";
    return det;
#endif
  }
  det.found = true;
  det.edge_width_px = MeasureEdgeWidth(image, width, height, stride, det.corners, det.ids, board);
  return det;
}

const char* ViewStatusName(IntrinsicsCalibrator::ViewStatus s) {
  switch (s) {
    case IntrinsicsCalibrator::ViewStatus::kAccepted:
      return "accepted";
    case IntrinsicsCalibrator::ViewStatus::kNoBoard:
      return "no board";
    case IntrinsicsCalibrator::ViewStatus::kBlurred:
      return "blurred";
    case IntrinsicsCalibrator::ViewStatus::kDuplicate:
      return "near duplicate";
  }
  return "?";
}

IntrinsicsCalibrator::IntrinsicsCalibrator(BoardSpec board, IntrinsicsOptions options)
    : board_(std::move(board)), o_(options) {
  std::string problem = board_.Check();
  if (!problem.empty()) throw InputError("board: " + problem);
  problem = o_.Check();
  if (!problem.empty()) throw InputError("intrinsics options: " + problem);
}

std::vector<Eigen::Vector2d> IntrinsicsCalibrator::AllCorners() const {
  std::vector<Eigen::Vector2d> out;
  for (const View& v : views_) out.insert(out.end(), v.corners.begin(), v.corners.end());
  return out;
}

bool IntrinsicsCalibrator::IsDuplicate(const BoardDetection& d) const {
  const double limit = o_.duplicate_fraction * std::hypot(width_, height_);
  const int n = board_.CornerCount();
  for (const View& v : views_) {
    std::map<int, Eigen::Vector2d> kept;
    for (size_t i = 0; i < v.ids.size(); ++i) kept[v.ids[i]] = v.corners[i];
    // A checkerboard may be reported turned by 180° (corner k as corner n−1−k): compare both.
    for (int flip = 0; flip < (board_.kind == BoardSpec::Kind::kCheckerboard ? 2 : 1); ++flip) {
      double sum = 0;
      int common = 0;
      for (size_t i = 0; i < d.ids.size(); ++i) {
        const int id = flip ? n - 1 - d.ids[i] : d.ids[i];
        auto it = kept.find(id);
        if (it == kept.end()) continue;
        sum += (it->second - d.corners[i]).norm();
        ++common;
      }
      if (2 * common >= static_cast<int>(d.ids.size()) && sum / common < limit) return true;
    }
  }
  return false;
}

IntrinsicsCalibrator::ViewStatus IntrinsicsCalibrator::AddImage(const uint8_t* image, int width,
                                                                int height, int stride,
                                                                const std::string& name,
                                                                BoardDetection* detection) {
  const BoardDetection d = DetectBoard(image, width, height, stride, board_, o_, inverted_);
  if (d.found) inverted_ = d.inverted;
  if (detection != nullptr) *detection = d;
  return AddDetection(d, width, height, name);
}

IntrinsicsCalibrator::ViewStatus IntrinsicsCalibrator::AddDetection(const BoardDetection& d,
                                                                    int width, int height,
                                                                    const std::string& name) {
  if (width_ == 0) {
    width_ = width;
    height_ = height;
  } else if (width != width_ || height != height_) {
    throw InputError(name + ": image is " + std::to_string(width) + "×" + std::to_string(height) +
                     ", the earlier ones " + std::to_string(width_) + "×" +
                     std::to_string(height_) + " (one camera, one size)");
  }
  if (!d.found) {
    ++no_board_;
    return ViewStatus::kNoBoard;
  }
  // No measurable edge (squares under 10 px, no contrast) is no better than a blurred one.
  if (d.edge_width_px > o_.max_edge_width_px || d.edge_width_px == 0) {
    ++blurred_;
    return ViewStatus::kBlurred;
  }
  if (IsDuplicate(d)) {
    ++duplicate_;
    return ViewStatus::kDuplicate;
  }
  views_.push_back({name, d.corners, d.ids});
  return ViewStatus::kAccepted;
}

IntrinsicsResult IntrinsicsCalibrator::Calibrate(const std::string& camera_name) const {
  IntrinsicsResult r;
  r.camera.name = camera_name;
  r.camera.width = width_;
  r.camera.height = height_;
  VerdictBuilder verdict;
  const std::string rejected = std::to_string(no_board_) + " without a board, " +
                               std::to_string(blurred_) + " blurred, " +
                               std::to_string(duplicate_) + " near duplicates";
  if (static_cast<int>(views_.size()) < std::max(3, o_.min_views / 2)) {
    verdict.Add(Verdict::kBad, "only " + std::to_string(views_.size()) + " usable views (need " +
                                   std::to_string(o_.min_views) + "; rejected: " + rejected + ")");
    r.verdict = verdict.verdict;
    r.reasons = verdict.reasons;
    r.views_used = static_cast<int>(views_.size());
    return r;
  }
  const std::vector<Eigen::Vector3d> board_pts = board_.CornerPositions();
  std::vector<int> use(views_.size());
  for (size_t i = 0; i < use.size(); ++i) use[i] = static_cast<int>(i);
  // Corners kept per view: the second pass drops single corners that do not fit (a ChArUco corner
  // refined onto a marker's edge, say) as well as whole views.
  std::vector<std::vector<uint8_t>> keep_corner(views_.size());
  for (size_t v = 0; v < views_.size(); ++v) keep_corner[v].assign(views_[v].ids.size(), 1);
  Solution sol_prev;
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::vector<cv::Point3f>> obj;
    std::vector<std::vector<cv::Point2f>> img;
    for (int v : use) {
      obj.emplace_back();
      img.emplace_back();
      for (size_t i = 0; i < views_[v].ids.size(); ++i) {
        if (!keep_corner[v][i]) continue;
        const Eigen::Vector3d& p = board_pts[views_[v].ids[i]];
        obj.back().emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.0f);
        img.back().emplace_back(static_cast<float>(views_[v].corners[i].x()),
                                static_cast<float>(views_[v].corners[i].y()));
      }
    }
    Solution sol;
    try {
      if (pass == 0) {
        // OpenCV's own start (Zhang's closed form from the views' homographies, no distortion).
        const cv::Mat K0 = cv::initCameraMatrix2D(obj, img, cv::Size(width_, height_), 0);
        sol = SolveIntrinsics(obj, img,
                              {K0.at<double>(0, 0), K0.at<double>(1, 1), K0.at<double>(0, 2),
                               K0.at<double>(1, 2), 0, 0, 0, 0, 0});
        // Nearly fronto-parallel or small partial views can throw that start far off (a focal
        // length of a few dozen pixels). Then start again from a plain lens (a 53° horizontal
        // view, centred, no distortion) and keep the better fit.
        const double f_lo = 0.2 * std::max(width_, height_),
                     f_hi = 10.0 * std::max(width_, height_);
        const double fx = sol.intr[0], fy = sol.intr[1];
        if (!(fx > f_lo && fx < f_hi && fy > f_lo && fy < f_hi) ||
            !(sol.rms_px <= o_.marginal_rms_px)) {
          Solution plain = SolveIntrinsics(obj, img,
                                           {double(width_), double(width_), 0.5 * (width_ - 1),
                                            0.5 * (height_ - 1), 0, 0, 0, 0, 0});
          if (plain.rms_px < sol.rms_px) sol = std::move(plain);
        }
      } else {
        sol = SolveIntrinsics(obj, img, sol_prev.intr);  // the first pass's solution: a good start
      }
    } catch (const cv::Exception& e) {
      verdict.Add(Verdict::kBad, std::string("OpenCV failed on ") + std::to_string(use.size()) +
                                     " views: " + e.what());
      r.verdict = verdict.verdict;
      r.reasons = verdict.reasons;
      r.views_used = 0;
      return r;
    }
    if (!(sol.rms_px < 1e299)) {
      verdict.Add(Verdict::kBad,
                  "the calibration did not converge on " + std::to_string(use.size()) + " views");
      r.verdict = verdict.verdict;
      r.reasons = verdict.reasons;
      r.views_used = 0;
      return r;
    }
    r.rms_px = sol.rms_px;
    sol_prev = sol;
    if (pass == 1 || !o_.drop_outliers) break;
    const double corner_limit =
        std::max(o_.outlier_view_min_px, o_.outlier_view_factor * 2 * r.rms_px);
    int dropped_corners = 0;
    std::vector<double> errs;
    for (size_t k = 0; k < use.size(); ++k) {
      double sq = 0;
      int n = 0;
      for (size_t i = 0, j = 0; i < views_[use[k]].ids.size(); ++i) {
        if (!keep_corner[use[k]][i]) continue;
        double res[2] = {0, 0};
        BoardCornerCost(obj[k][j], img[k][j])(sol.intr.data(), sol.poses[k].data(), res);
        const double e = std::hypot(res[0], res[1]);
        ++j;
        if (e > corner_limit) {
          keep_corner[use[k]][i] = 0;
          ++dropped_corners;
        } else {
          sq += e * e;
          ++n;
        }
      }
      errs.push_back(n > 0 ? std::sqrt(sq / n) : 1e9);
    }
    r.corners_outliers = dropped_corners;
    // Views that still do not fit after losing their bad corners (a moving board, motion blur
    // the sharpness test missed) go as a whole.
    const double limit = std::max(o_.outlier_view_min_px, o_.outlier_view_factor * Median(errs));
    // A view must still give a pose with the corners it has left.
    const int min_left = board_.kind == BoardSpec::Kind::kCharuco ? o_.min_charuco_corners : 6;
    std::vector<int> keep;
    for (size_t i = 0; i < use.size(); ++i) {
      const View& v = views_[use[i]];
      std::vector<int> ids_left;
      std::vector<Eigen::Vector2d> px_left;
      for (size_t j = 0; j < v.ids.size(); ++j)
        if (keep_corner[use[i]][j]) {
          ids_left.push_back(v.ids[j]);
          px_left.push_back(v.corners[j]);
        }
      if (errs[i] <= limit &&
          SpreadProblem(board_, ids_left, px_left, min_left, o_.min_spread_ratio).empty())
        keep.push_back(use[i]);
    }
    if (static_cast<int>(keep.size()) < 3) break;
    r.views_outliers = static_cast<int>(use.size() - keep.size());
    if (keep.size() == use.size() && dropped_corners == 0) break;
    use = keep;
  }
  r.camera.fx = sol_prev.intr[0];
  r.camera.fy = sol_prev.intr[1];
  r.camera.cx = sol_prev.intr[2];
  r.camera.cy = sol_prev.intr[3];
  for (int i = 0; i < 5; ++i) r.camera.dist[i] = sol_prev.intr[4 + i];
  r.std_dev = sol_prev.std_dev;
  r.views_used = static_cast<int>(use.size());
  for (size_t i = 0; i < use.size(); ++i) {
    r.view_names.push_back(views_[use[i]].name);
    r.view_rms_px.push_back(sol_prev.view_rms_px[i]);
  }
  std::vector<uint8_t> cells(static_cast<size_t>(o_.coverage_cols) * o_.coverage_rows, 0);
  for (int v : use)
    for (const Eigen::Vector2d& c : views_[v].corners) {
      const int gx = std::clamp(static_cast<int>((c.x() + 0.5) * o_.coverage_cols / width_), 0,
                                o_.coverage_cols - 1);
      const int gy = std::clamp(static_cast<int>((c.y() + 0.5) * o_.coverage_rows / height_), 0,
                                o_.coverage_rows - 1);
      cells[static_cast<size_t>(gy) * o_.coverage_cols + gx] = 1;
    }
  r.coverage = static_cast<double>(std::count(cells.begin(), cells.end(), 1)) / cells.size();

  char buf[256];
  if (r.views_used < o_.min_views) {
    verdict.Add(Verdict::kMarginal, "only " + std::to_string(r.views_used) +
                                        " usable views (want " + std::to_string(o_.min_views) +
                                        "; rejected: " + rejected + ")");
  }
  if (r.rms_px > o_.marginal_rms_px) {
    std::snprintf(buf, sizeof buf,
                  "reprojection RMS %.3f px exceeds %.2f px: wrong board size, "
                  "a moving board or a lens the model does not fit",
                  r.rms_px, o_.marginal_rms_px);
    verdict.Add(Verdict::kBad, buf);
  } else if (r.rms_px > o_.good_rms_px) {
    std::snprintf(buf, sizeof buf, "reprojection RMS %.3f px exceeds %.2f px", r.rms_px,
                  o_.good_rms_px);
    verdict.Add(Verdict::kMarginal, buf);
  }
  if (r.coverage < o_.marginal_coverage) {
    std::snprintf(buf, sizeof buf,
                  "the board covered only %.0f %% of the image: show it near the "
                  "edges and corners too",
                  100 * r.coverage);
    verdict.Add(Verdict::kBad, buf);
  } else if (r.coverage < o_.good_coverage) {
    std::snprintf(buf, sizeof buf,
                  "the board covered %.0f %% of the image: distortion near the "
                  "uncovered edges is extrapolated",
                  100 * r.coverage);
    verdict.Add(Verdict::kMarginal, buf);
  }
  if (r.std_dev[0] > 0.005 * r.camera.fx) {
    std::snprintf(buf, sizeof buf, "focal length uncertain (±%.2f px): tilt the board more",
                  r.std_dev[0]);
    verdict.Add(Verdict::kMarginal, buf);
  }
  r.verdict = verdict.verdict;
  r.reasons = verdict.reasons;
  return r;
}

std::string IntrinsicsResult::ToText() const {
  std::string s;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "camera %s (%d×%d): %d views (%d outlier views and %d outlier "
                "corners dropped), reprojection RMS %.4f px, image coverage %.0f %%\n",
                camera.name.c_str(), camera.width, camera.height, views_used, views_outliers,
                corners_outliers, rms_px, 100 * coverage);
  s += buf;
  if (views_used > 0) {
    std::snprintf(
        buf, sizeof buf,
        "  fx %.3f ± %.3f  fy %.3f ± %.3f  cx %.3f ± %.3f  cy %.3f ± %.3f px\n"
        "  k1 %.6f ± %.6f  k2 %.6f ± %.6f  p1 %.6f ± %.6f  p2 %.6f ± %.6f  k3 %.6f ± %.6f\n",
        camera.fx, std_dev[0], camera.fy, std_dev[1], camera.cx, std_dev[2], camera.cy, std_dev[3],
        camera.dist[0], std_dev[4], camera.dist[1], std_dev[5], camera.dist[2], std_dev[6],
        camera.dist[3], std_dev[7], camera.dist[4], std_dev[8]);
    s += buf;
  }
  s += std::string("verdict: ") + VerdictName(verdict) + "\n";
  for (const auto& reason : reasons) s += "  - " + reason + "\n";
  return s;
}

void UpdateRigIntrinsics(Rig* rig, const IntrinsicsResult& intr) {
  const int i = rig->Find(intr.camera.name);
  PinholeCamera* cam;
  if (i < 0) {
    rig->cameras.push_back(intr.camera);  // pose identity until a wand calibration places it
    cam = &rig->cameras.back();
  } else {
    cam = &rig->cameras[i];
  }
  cam->width = intr.camera.width;
  cam->height = intr.camera.height;
  cam->fx = intr.camera.fx;
  cam->fy = intr.camera.fy;
  cam->cx = intr.camera.cx;
  cam->cy = intr.camera.cy;
  cam->dist = intr.camera.dist;
  auto& q = rig->camera_quality[intr.camera.name];
  q["intrinsics_rms_px"] = intr.rms_px;
  q["intrinsics_views"] = intr.views_used;
  q["intrinsics_coverage"] = intr.coverage;
  q["fx_std_px"] = intr.std_dev[0];
}

}  // namespace yubi
