#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "calibration/camera.h"
#include "calibration/rig.h"
#include "calibration/verdict.h"

namespace yubi {

// A planar calibration board.
//   Checkerboard: `cols` × `rows` inner corners (OpenCV's pattern size); corner (r, c) — row-major
//   index r·cols + c — is at (c, r, 0)·square_mm in the board's frame.
//   ChArUco: `cols` × `rows` squares with ArUco markers of `marker_mm` in the white ones (OpenCV's
//   CharucoBoard); corner id k = r·(cols − 1) + c is at (c + 1, r + 1, 0)·square_mm.
struct BoardSpec {
  enum class Kind { kCheckerboard, kCharuco };
  Kind kind = Kind::kCheckerboard;
  int cols = 9;
  int rows = 6;
  double square_mm = 25;
  double marker_mm = 0;                     // ChArUco only
  std::string dictionary = "DICT_5X5_100";  // ChArUco only: an OpenCV predefined dictionary name
  // Names the first problem, or returns "".
  std::string Check() const;
  int CornerCount() const;
  // Board-frame positions (mm, z = 0) of the corners, indexed by corner id.
  std::vector<Eigen::Vector3d> CornerPositions() const;
  // Pairs of corner ids one square apart, whose joining segment is a black/white edge.
  std::vector<std::array<int, 2>> AdjacentCorners() const;
};

// True when this build has OpenCV's aruco module (ChArUco boards).
bool CharucoSupported();
// A texel-exact image of the board for printing or the simulator: `px_per_square` pixels per
// square, a white margin of `margin_px`. ChArUco needs px_per_square a multiple of the marker's
// bit count so its bits fall on whole pixels. Board-frame (0, 0) — the checkerboard's first inner
// corner, the ChArUco board's outer corner — is at pixel position *origin_px.
std::vector<uint8_t> DrawBoard(const BoardSpec& board, int px_per_square, int margin_px, int* width,
                               int* height, Eigen::Vector2d* origin_px);

struct IntrinsicsOptions {
  // A view whose median black/white edge is wider than this (10–90 % rise, px) is blurred.
  double max_edge_width_px = 4.0;
  // A view whose corners lie on average within this fraction of the image diagonal of a kept
  // view's (3.7 px at 1280 × 720) adds nothing: the board was held still, a near duplicate.
  double duplicate_fraction = 0.0025;
  int min_views = 12;  // fewer accepted views: the calibration is bad
  // A ChArUco view is a partial board as much as a whole one: it needs this many corners (4 fix a
  // plane's pose), not all on one line, spread over at least min_spread_ratio of their longer
  // extent across it in the image (a board seen edge-on gives no pose).
  int min_charuco_corners = 4;
  double min_spread_ratio = 0.05;
  bool use_sb = false;               // findChessboardCornersSB instead of the classic detector
  double subpix_smoothing_px = 1.0;  // Gaussian sigma applied before cornerSubPix; 0: none
  // Checkerboard: cornerSubPix's half window (OpenCV's winSize); 0 sizes it from the corner
  // spacing (0.3 × spacing, 2–8 px).
  int subpix_half_window = 0;
  // Drop outlier corners and views after the first solve (below); false: one plain solve over
  // every kept view, as OpenCV's own calibration sample does.
  bool drop_outliers = true;
  // After a first solve, a corner whose error exceeds this many times twice the RMS, or a view
  // whose RMS exceeds this many times the median, is dropped (when also over
  // outlier_view_min_px), and the calibration solved again.
  double outlier_view_factor = 3.0;
  double outlier_view_min_px = 0.3;
  int coverage_cols = 10, coverage_rows = 8;  // grid for the image coverage figure
  // Verdict thresholds.
  double good_rms_px = 0.3, marginal_rms_px = 1.0;
  double good_coverage = 0.6, marginal_coverage = 0.35;  // fraction of grid cells with corners
  std::string Check() const;
};

// The board as found in one image.
struct BoardDetection {
  bool found = false;
  std::string problem;                   // why not found / not usable
  std::vector<Eigen::Vector2d> corners;  // distorted pixels
  std::vector<int> ids;                  // corner ids (BoardSpec::CornerPositions order)
  double edge_width_px = 0;              // median 10–90 % edge rise: the view's sharpness
  bool inverted = false;                 // ChArUco: found as white markers on black
};

// Finds the board in an 8-bit grey image (width × height, `stride` bytes a row) and measures its
// sharpness; sub-pixel corners. A ChArUco board is looked for in both polarities (printed black
// on white, or inverted), `inverted_first` first: the other is tried when that finds no board.
BoardDetection DetectBoard(const uint8_t* image, int width, int height, int stride,
                           const BoardSpec& board, const IntrinsicsOptions& options,
                           bool inverted_first = false);

// Median 10–90 % width (px) of the black/white edges between adjacent detected corners: about
// 2.56 × the Gaussian blur sigma. 0 when no edge could be measured.
double MeasureEdgeWidth(const uint8_t* image, int width, int height, int stride,
                        const std::vector<Eigen::Vector2d>& corners, const std::vector<int>& ids,
                        const BoardSpec& board);

struct IntrinsicsResult {
  Verdict verdict = Verdict::kBad;
  std::vector<std::string> reasons;
  PinholeCamera camera;  // name, size, fx fy cx cy, k1 k2 p1 p2 k3; pose identity
  double rms_px = 0;     // reprojection RMS over the views used
  // One standard deviation of fx, fy, cx, cy, k1, k2, p1, p2, k3 (OpenCV's estimate from the
  // Jacobian, scaled by the residual).
  std::array<double, 9> std_dev{};
  int views_used = 0;
  int views_outliers = 0;               // dropped after the first solve
  int corners_outliers = 0;             // single corners dropped after the first solve
  double coverage = 0;                  // fraction of image grid cells holding a corner
  std::vector<std::string> view_names;  // of the views used
  std::vector<double> view_rms_px;
  std::string ToText() const;
};

// Collects views one image at a time, then calibrates. Not thread-safe.
class IntrinsicsCalibrator {
 public:
  IntrinsicsCalibrator(BoardSpec board, IntrinsicsOptions options = {});

  enum class ViewStatus { kAccepted, kNoBoard, kBlurred, kDuplicate };
  // Detects the board and keeps the view unless the board is missing, blurred or a near duplicate
  // of a view kept earlier. Every image must have the same size (InputError otherwise).
  ViewStatus AddImage(const uint8_t* image, int width, int height, int stride,
                      const std::string& name, BoardDetection* detection = nullptr);
  // Adds an already detected view (tests, other detectors).
  ViewStatus AddDetection(const BoardDetection& detection, int width, int height,
                          const std::string& name);

  // cv::calibrateCamera (k1, k2, p1, p2, k3) over the kept views, drops outlier corners and views
  // and solves again. `camera_name` names the result.
  IntrinsicsResult Calibrate(const std::string& camera_name) const;

  int accepted() const { return static_cast<int>(views_.size()); }
  // The corners of every accepted view (distorted px): where the calibration has data.
  std::vector<Eigen::Vector2d> AllCorners() const;
  int rejected_no_board() const { return no_board_; }
  int rejected_blurred() const { return blurred_; }
  int rejected_duplicate() const { return duplicate_; }
  const BoardSpec& board() const { return board_; }

 private:
  struct View {
    std::string name;
    std::vector<Eigen::Vector2d> corners;
    std::vector<int> ids;
  };
  bool IsDuplicate(const BoardDetection& d) const;

  BoardSpec board_;
  IntrinsicsOptions o_;
  std::vector<View> views_;
  int width_ = 0, height_ = 0;
  bool inverted_ = false;  // the polarity the board was last found in: tried first
  int no_board_ = 0, blurred_ = 0, duplicate_ = 0;
};

const char* ViewStatusName(IntrinsicsCalibrator::ViewStatus s);

// Writes the intrinsics (and their quality figures) of `intr` into the rig's camera of the same
// name, keeping its pose, or appends the camera with the identity pose when the rig has none.
void UpdateRigIntrinsics(Rig* rig, const IntrinsicsResult& intr);

}  // namespace yubi
