#pragma once

#include <nlohmann/json.hpp>

#include <array>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "model/model.h"
#include "tracking/markers_csv.h"

namespace yubi {

// How well estimates follow measurements for one joint coordinate (the paper's table 2).
struct CoordinateStats {
  // Pearson correlation between measured and estimated values: the multiple correlation coefficient
  // when the estimate is the least-squares fit itself.
  double r = std::numeric_limits<double>::quiet_NaN();
  // Coefficient of determination 1 − SS_res / SS_tot (SS_tot about the measured mean). Equals r²
  // for a least-squares fit with a constant evaluated on its own frames; below r² (even negative)
  // on other frames or for another model.
  double r2 = std::numeric_limits<double>::quiet_NaN();
  double rmse_mm = std::numeric_limits<double>::quiet_NaN();
};

// R, R² and RMSE of two equally long series. r and r2 are NaN for fewer than 2 values or a constant
// measured series (no variance to explain); r also for a constant estimate.
CoordinateStats CompareSeries(const std::vector<double>& measured,
                              const std::vector<double>& estimated);

struct Evaluation {
  int64_t frames = 0;   // frames compared
  int64_t skipped = 0;  // frames lacking the model's input markers or a measured output joint
  ModelFrame frame = ModelFrame::kWorld;  // the model's frame
  // Row order of CoefficientMatrix: coord · 6 + slot (x of J2..J8, then y, then z). World frame:
  // what users see. For a hand-frame model the J4 and J5 estimates are built on their own measured
  // positions (FrameMarkerOutputs), so their rows here flatter the model.
  std::array<CoordinateStats, kNumOutputs> stats;
  // The same in the model frame, measured and estimated joints both mapped by the frame's measured
  // model_from_world: for the wrist and hand frames the finger movement alone, without the wrist's
  // translation (and the hand's rotation). Equal to `stats` for a world-frame model. Rows in
  // defines_frame are left NaN.
  std::array<CoordinateStats, kNumOutputs> model_stats;
  // FrameDefinedOutputs(frame): outputs constant by construction in the model frame (hand: J4 y, z
  // and J5 z); there is nothing to score, and tables say "defines the frame".
  std::bitset<kNumOutputs> defines_frame;
};

// Compares any model's estimates with the measured joints J2, J3, J4, J5, J7, J8, coordinate by
// coordinate in the world frame (`stats`) and in the model's frame (`model_stats`), over the frames
// that have the model's inputs and all six measured joints.
Evaluation Evaluate(const RegressionModel& model, const std::vector<LabelledMarkers>& frames);

// Where a markers file's frames fall into separately recorded segments (e.g. several recordings
// joined into one file): a new segment starts where the frame number does not increase (a reset),
// jumps by more than `max_gap_periods` frames, or the timestamp goes back or jumps by more than
// `max_gap_periods` frame periods (the median interval per frame number). Returns the first index
// of every segment, ascending, starting with 0 (empty for no frames). max_gap_periods <= 0: one
// segment.
std::vector<size_t> FindSegments(const std::vector<MarkerFrame>& frames,
                                 double max_gap_periods = 10.0);

struct FitOptions {
  ModelFrame frame = ModelFrame::kWorld;
  AngleConvention angles = AngleConvention::kAtan2;
  // 1: the paper's linear model; 2..kMaxDegree adds the products of the fingertip positions up to
  // that degree (RegressionModel::degree).
  int degree = 1;
  // Fraction in [0, 0.9] of the usable frames kept out of the fit and evaluated separately: in each
  // segment (segment_starts), the LAST round(holdout · n) of its n usable frames in input (time)
  // order. A contiguous block at the end, not a random sample, because neighbouring frames of a
  // motion are nearly identical: a random split would score the model on frames it has all but
  // seen. Per segment, so that with several joined recordings every motion is both fitted and
  // tested.
  double holdout = 0.0;
  // First input index of each recorded segment, ascending (FindSegments); 0 is implied. Empty: the
  // frames are one segment.
  std::vector<size_t> segment_starts;
  // The fit needs at least this many frames per coefficient (13 coefficients per coordinate, and
  // one more per polynomial term).
  int min_frames_per_coefficient = 3;

  std::string Check() const;  // names the first bad field, or "" (util/check.h)
};

// One segment of the input and how its usable frames were split.
struct SegmentSplit {
  size_t begin = 0;  // input indices [begin, end)
  size_t end = 0;
  int64_t usable = 0;
  int64_t fit = 0;
  int64_t held_out = 0;
};

struct FitResult {
  RegressionModel model;
  int64_t frames_total = 0;            // frames given
  int64_t frames_usable = 0;           // frames with every marker the fit needs
  std::vector<size_t> fit_frames;      // indices into the input, fitted
  std::vector<size_t> holdout_frames;  // indices into the input, held out
  std::vector<SegmentSplit> segments;  // in input order; one without segment_starts
  Evaluation fitted;                   // the model on its fitted frames
  Evaluation held_out;                 // on the held-out frames (frames == 0 without a hold-out)
  // Per angle input (txy1, txz1, tyz1, txy9, txz9, tyz9), over the usable frames of each segment
  // in order: crossings of the ±180° cut in the raw angles (harmless: the model wraps around
  // angle_center_deg) and jumps of more than 180° that remain after that wrapping (harmful: the
  // angle spans the whole circle and no linear model can follow it). All 0 for unit_vector.
  std::array<int64_t, kNumAngles> cut_crossings{};
  std::array<int64_t, kNumAngles> wrapped_jumps{};
  std::vector<std::string> warnings;  // for the user: wrapped jumps, near-collinear inputs, ...
};

// The markers the fit needs in every frame it uses: the model's inputs (InputMarkers) and the
// measured outputs J2, J3, J4, J5, J7, J8.
std::bitset<kNumJoints> FitMarkers(ModelFrame frame);
std::bitset<kNumJoints> FitMarkers(ModelFrame frame, AngleConvention angles);

// Ordinary least squares of the 18 joint coordinates (model frame) on the 12 features and a
// constant, solved by column-pivoting Householder QR of the (column-scaled) design matrix — not the
// normal equations, whose squared condition number loses digits with mm-and-degree inputs. Frames
// missing a needed marker (or with degenerate geometry) are skipped. Throws InputError with a clear
// message when too few frames remain (naming the markers most often missing) or when the design is
// rank-deficient (naming the inputs that do not vary independently). Fills model.fit_info.
FitResult Fit(const std::vector<LabelledMarkers>& frames, const FitOptions& options);

// The least-squares core of Fit: coefficients (18 × 13) of targets (n × 18, model frame) on inputs
// (n × 12, angles already wrapped) and a constant, by column-pivoting QR of the design matrix with
// columns scaled to unit RMS. Throws InputError for fewer than 13 rows or a rank-deficient design,
// naming first the inputs that never change, then those that are linear combinations of others
// (`names` are the inputs' names in messages); appends a warning for a nearly collinear one.
// Inputs not in `used` stay out of the design and get coefficient 0 (angle_convention none).
// `extra` (n × m, named `extra_names`): more columns solved with the inputs, the polynomial terms
// of a model of degree > 1; their coefficients (18 × m) go to *extra_coefficients.
CoefficientMatrix SolveLeastSquares(
    const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets,
    std::vector<std::string>* warnings,
    const std::array<const char*, kNumInputs>& names = kInputNames,
    const std::bitset<kNumInputs>& used = std::bitset<kNumInputs>().set(),
    const Eigen::MatrixXd& extra = Eigen::MatrixXd(),
    const std::vector<std::string>& extra_names = {},
    Eigen::MatrixXd* extra_coefficients = nullptr);

// Table 2 as JSON, in table 2's order (joint, then x, y, z); NaN becomes null:
//   {"frames": n, "skipped": k, "frame": "hand",
//    "coords": [{"joint": 2, "name": "index_dip", "coord": "x", "R": ..., "R2": ...,
//                "rmse_mm": ..., "frame_marker": false}, ...],            # world frame
//    "model_frame": {"frame": "hand",
//                    "coords": [{..., "defines_frame": false}, ...]}}     # null for world models
// frame_marker: the joint defines the model frame (hand: J4, J5), so its world estimate is built on
// its own measurement. defines_frame: constant by construction in the model frame; R, R2 and
// rmse_mm are null.
nlohmann::json EvaluationToJson(const Evaluation& e);

}  // namespace yubi
