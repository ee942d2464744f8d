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
  // Row order of CoefficientMatrix: coord · 6 + slot (x of J2..J8, then y, then z).
  std::array<CoordinateStats, kNumOutputs> stats;
};

// Compares any model's estimates with the measured joints J2, J3, J4, J5, J7, J8, coordinate by
// coordinate in the world frame (what users see; for a world-frame model the same as the
// regression's own frame), over the frames that have the model's inputs and all six measured
// joints.
Evaluation Evaluate(const RegressionModel& model, const std::vector<LabelledMarkers>& frames);

struct FitOptions {
  ModelFrame frame = ModelFrame::kWorld;
  AngleConvention angles = AngleConvention::kAtan2;
  // Fraction in [0, 0.9] of the usable frames kept out of the fit and evaluated separately: the
  // LAST round(holdout · N) usable frames in input (time) order. A contiguous block at the end, not
  // a random sample, because neighbouring frames of a motion are nearly identical: a random split
  // would score the model on frames it has all but seen.
  double holdout = 0.0;
  // The fit needs at least this many frames per coefficient (13 coefficients per coordinate).
  int min_frames_per_coefficient = 3;
};

struct FitResult {
  RegressionModel model;
  int64_t frames_total = 0;            // frames given
  int64_t frames_usable = 0;           // frames with every marker the fit needs
  std::vector<size_t> fit_frames;      // indices into the input, fitted
  std::vector<size_t> holdout_frames;  // indices into the input, held out
  Evaluation fitted;                   // the model on its fitted frames
  Evaluation held_out;                 // on the held-out frames (frames == 0 without a hold-out)
  // Per angle input (txy1, txz1, tyz1, txy9, txz9, tyz9), over the usable frames in order:
  // crossings of the ±180° cut in the raw angles (harmless: the model wraps around
  // angle_center_deg) and jumps of more than 180° that remain after that wrapping (harmful: the
  // angle spans the whole circle and no linear model can follow it).
  std::array<int64_t, kNumAngles> cut_crossings{};
  std::array<int64_t, kNumAngles> wrapped_jumps{};
  std::vector<std::string> warnings;  // for the user: wrapped jumps, near-collinear inputs, ...
};

// The markers the fit needs in every frame it uses: the model's inputs (InputMarkers) and the
// measured outputs J2, J3, J4, J5, J7, J8.
std::bitset<kNumJoints> FitMarkers(ModelFrame frame);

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
// naming the inputs that do not vary independently; appends a warning for a nearly collinear one.
CoefficientMatrix SolveLeastSquares(const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets,
                                    std::vector<std::string>* warnings);

// Table 2 as JSON: {"frames": n, "skipped": k, "coords": [{"joint": 2, "name": "index_dip",
// "coord": "x", "R": ..., "R2": ..., "rmse_mm": ...}, ...]} in table 2's order (joint, then x, y,
// z); NaN becomes null.
nlohmann::json EvaluationToJson(const Evaluation& e);

}  // namespace yubi
