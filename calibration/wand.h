#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "calibration/rig.h"
#include "calibration/verdict.h"

namespace yubi {

// Wand calibration: the poses of all cameras of a rig (and optionally their focal lengths and
// distortion) from a wand of three markers on a straight bar, waved through the volume.
//   1. FindWand picks the wand out of each image's blobs: three blobs on a line (after
//      undistortion a straight bar images to a straight line) whose spacing matches the wand's.
//   2. InitializeWandRig chains pairwise essential matrices over the best-connected camera graph;
//      the wand's length gives each pair its scale.
//   3. BundleAdjustWand refines camera poses and every sample's wand pose (position of W1 and unit
//      direction, so the wand's geometry is a hard constraint that also fixes the scale) under a
//      robust loss, with Ceres. The first camera is held fixed (the gauge); `yubi calibrate ground`
//      then sets the world from an L-frame.
//   4. CalibrateWand runs it all and judges the result.
// All pixels are distorted image pixels (OpenCV convention), all lengths mm.

// The wand: marker positions along the bar, W1 first. The spacing must be unequal so the ends can
// be told apart (default: W1–W2 120 mm, W2–W3 180 mm).
struct WandGeometry {
  std::array<double, 3> positions_mm = {0, 120, 300};
  double length() const { return positions_mm[2] - positions_mm[0]; }
  // W2's place along the wand as a fraction of W1→W3.
  double middle_fraction() const { return (positions_mm[1] - positions_mm[0]) / length(); }
  std::string Check() const;  // names the problem, or ""
};

struct WandFinderOptions {
  // The middle blob's largest distance from the line through the outer two (undistorted px).
  double collinear_px = 1.5;
  // Perspective moves the middle marker's image along the wand: with one end this many times as
  // far from the camera as the other. Sets the window of accepted spacing ratios.
  double max_depth_ratio = 1.4;
  double min_length_px = 25;  // shorter wand images are too foreshortened to use
  std::string Check() const;
};

// What the finder saw in the images it was given, for diagnosing a wand that is never found.
struct WandFinderStats {
  int64_t images = 0;
  int64_t found = 0;
  int64_t ambiguous = 0;            // more than one triple fitted
  int64_t too_few_blobs = 0;        // under three blobs
  int64_t wrong_spacing = 0;        // images whose only collinear triples had the wrong spacing
  std::vector<float> wrong_ratios;  // a sample of those triples' image spacing ratios
  void Merge(const WandFinderStats& other);
};

// Picks the wand out of one image's blobs. `cam` supplies intrinsics and distortion (its pose is
// unused). Returns W1, W2, W3 in order, or nothing when no triple — or more than one — fits.
std::optional<std::array<Eigen::Vector2d, 3>> FindWand(const std::vector<Eigen::Vector2d>& blobs,
                                                       const PinholeCamera& cam,
                                                       const WandGeometry& wand,
                                                       const WandFinderOptions& options,
                                                       WandFinderStats* stats = nullptr);

// Why a camera rarely found the wand, from its finder statistics ("" when it found it in at least
// `min_found_fraction` of its images): e.g. a wand whose spacing does not match the configured one.
std::string DiagnoseWandFinder(const std::string& camera, const WandFinderStats& stats,
                               const WandGeometry& wand, const WandFinderOptions& options,
                               double min_found_fraction = 0.1);

// One camera's view of the wand at one instant.
struct WandView {
  int camera = 0;                     // index into the rig
  std::array<Eigen::Vector2d, 3> uv;  // W1, W2, W3 (distorted px)
};
// The wand at one instant: every camera that found it.
struct WandSample {
  int64_t frame = 0;
  std::vector<WandView> views;
};

struct WandCalibrationOptions {
  WandGeometry wand;
  bool refine_intrinsics = false;  // also each camera's fx, fy and k1, k2, k3 (cx, cy stay put)
  int min_samples = 200;           // wand samples seen by two or more cameras
  int min_camera_samples = 50;     // per camera
  int min_pair_samples = 20;       // shared by two cameras to link them in the camera graph
  int max_samples = 6000;          // more are thinned evenly (a wave at 120 Hz repeats itself)
  double huber_px = 1.0;           // robust loss: quadratic within, linear beyond
  // Views with a marker error beyond `outlier_sigmas` times the blob noise the fit shows (worst
  // marker of the view; the limit kept within [min_outlier_px, outlier_px]) are dropped.
  double outlier_sigmas = 6.0;
  double min_outlier_px = 0.1, outlier_px = 2.0;
  double max_outlier_fraction = 0.1;  // of one camera's views; more: marginal
  // Solves: the first on every view, each further one on the views the previous one kept (a
  // fresh problem each time), until no view is dropped.
  int max_passes = 3;
  int max_iterations = 200;  // per solve
  int threads = 2;
  bool verbose = false;  // Ceres progress and its full report to stderr
  // Verdict, by what the result means for tracking. The wand triangulated marker by marker
  // (without its geometry): the std of its length over the volume rates the rig — excellent up to
  // `excellent_length_std_mm`, good up to `good_length_std_mm`, acceptable (what commercial
  // systems accept) up to `acceptable_length_std_mm`, beyond that marginal.
  double excellent_length_std_mm = 0.3;
  double good_length_std_mm = 1.0;
  double acceptable_length_std_mm = 2.0;
  double max_length_bias_mm = 1.0;  // |mean length error| beyond this: marginal (scale is off)
  // Reprojection: marginal only when the RMS exceeds both `max_reprojection_px` and
  // `max_noise_ratio` times what the measured blob noise explains (something the camera model
  // lacks: unsynchronised cameras, wrong intrinsics or distortion).
  double max_reprojection_px = 0.5;
  double max_noise_ratio = 2.0;
  // The middle marker, triangulated freely, must sit within this of where the wand puts it; a
  // wand with other spacing than configured misses it.
  double max_middle_error_mm = 2.0;
  // Fraction of an 8×8 image grid the wand must visit per camera: poses need little, distortion
  // refined from the wand needs it wherever the rig will track.
  double good_coverage = 0.05, good_coverage_refine = 0.4;
  std::string Check() const;
};

// Per-camera figures.
struct CameraWandQuality {
  std::string name;
  int samples = 0;      // wand samples this camera saw (after outlier rejection)
  int outliers = 0;     // its views dropped as outliers
  double rms_px = 0;    // reprojection RMS of its views (per marker, 2-D)
  double coverage = 0;  // fraction of an 8×8 image grid holding wand markers
  // Blob noise (px, per axis) measured from the wand's straightness in this camera's images,
  // independent of the calibration, and the reprojection RMS that noise alone explains.
  double blob_noise_px = 0;
  double expected_rms_px = 0;
  // The free-triangulated wand length's error over the samples this camera took part in (mm).
  double length_error_mean_mm = 0;
  double length_error_std_mm = 0;
};

struct WandCalibrationResult {
  Verdict verdict = Verdict::kBad;
  std::vector<std::string> reasons;  // why not good; each names the camera where it is one's
  std::string rating;                // excellent | good | acceptable | poor (wand length std)
  Rig rig;                           // the calibrated rig (meaningful unless kBad)
  std::vector<CameraWandQuality> cameras;
  int samples_used = 0;
  double rms_px = 0;
  double blob_noise_px = 0;    // over all cameras (median of theirs)
  double expected_rms_px = 0;  // what that noise explains
  // The wand triangulated without its geometry (each marker on its own, all cameras): length
  // W1–W3 minus the true length, mean and std, and the middle marker's offset from its place.
  double length_error_mean_mm = 0;
  double length_error_std_mm = 0;
  double middle_error_mean_mm = 0;
  // The 3-D error of one triangulated point (RMS, mm) that the length's spread implies: the length
  // error is the difference of two points' errors along the wand, so √(3/2) × its std.
  double point_error_mm = 0;
  bool converged = false;  // the last solve ended by Ceres' convergence tests
  int iterations = 0;
  double solve_seconds = 0;
  std::string solver_summary;
  std::string ToText() const;
  // Quality figures, verdict and reasons into rig.quality, rig.quality_text and
  // rig.camera_quality.
  void StoreQuality();
};

// Initial poses from pairwise essential matrices chained over the camera graph's maximum spanning
// tree (edge weight: shared samples), rooted at camera 0, whose pose becomes the identity. Fills
// `reasons` (and returns false) when a camera never saw the wand or the graph falls apart.
bool InitializeWandRig(const Rig& intrinsics, const std::vector<WandSample>& samples,
                       const WandCalibrationOptions& options, Rig* out,
                       std::vector<std::string>* reasons);

struct WandBundleStats {
  double rms_px = 0;
  int observations = 0;         // marker views used
  int outliers = 0;             // views dropped as not fitting
  double outlier_limit_px = 0;  // the last limit they were dropped by
  int unused = 0;               // views of samples left with fewer than two
  int iterations = 0;           // over all passes
  int passes = 0;               // solves run
  double seconds = 0;
  std::string summary;  // one line per pass: iterations, cost, how Ceres ended and why
  // The last solve ended by Ceres' convergence tests (not by the iteration limit, not a failure).
  bool converged = false;
  double last_relative_decrease = 0;  // of the cost, at the last solve's final steps
  // Ceres refused or failed a solve: why (its message); the poses are those before that solve.
  bool failed = false;
  std::string message;  // Ceres' own words on how the last solve ended
};

// Bundle adjustment of `rig` (in place) on the samples; camera 0 stays fixed. `view_sq_px`, when
// given, receives every view's sum of squared marker errors (px²), −1 for a view dropped as an
// outlier, −2 for a view left unused because its sample kept fewer than two ([sample][view]).
// Each solve is a fresh Ceres problem of the views still in use.
WandBundleStats BundleAdjustWand(Rig* rig, const std::vector<WandSample>& samples,
                                 const WandCalibrationOptions& options,
                                 std::vector<std::vector<double>>* view_sq_px = nullptr);

// The whole calibration: checks, initialisation, bundle adjustment, evaluation and verdict.
// `initial` supplies each camera's intrinsics; its poses are ignored.
WandCalibrationResult CalibrateWand(const Rig& initial, const std::vector<WandSample>& samples,
                                    const WandCalibrationOptions& options);

// Linear triangulation (DLT on undistorted normalised coordinates) of one point from several
// cameras of a rig, refined by a few Gauss-Newton steps on the pixel error. Nothing when fewer than
// two views or a degenerate geometry.
std::optional<Eigen::Vector3d> TriangulatePoint(const Rig& rig, const std::vector<int>& cameras,
                                                const std::vector<Eigen::Vector2d>& pixels);

}  // namespace yubi
