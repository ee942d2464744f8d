#pragma once

#include <array>
#include <bitset>
#include <string>
#include <vector>

#include "model/fit.h"
#include "model/joints.h"
#include "model/model.h"
#include "tracking/markers_csv.h"

namespace yubi {

// One person's model from a range-of-motion capture of the full nine-marker set: the regression
// model fitted to that person's own joints (hand frame, unit-vector directions by default), with a
// fallback that fills the joints while a distal marker (J2, J8) is hidden, or for the reduced
// marker set (fingertip positions and their directions from the finger bases on the hand), and a
// verdict on how well it holds on frames it was not fitted to.
struct SubjectModelOptions {
  ModelFrame frame = ModelFrame::kHand;
  AngleConvention angles = AngleConvention::kUnitVector;
  double holdout = 0.3;                // the last 30 % of each segment are held out and scored
  std::vector<size_t> segment_starts;  // as FitOptions
  // A capture shorter than this (usable frames, by their timestamps) is refused: a range of motion
  // takes seconds, and a short one leaves joints unexercised.
  double min_seconds = 3.0;
  // Too still: refused when the fingertips J1 and J9 move less than this (RMS about their mean in
  // the model frame, mm) — the fit would learn nothing about the fingers.
  double min_tip_motion_mm = 5.0;
  // A joint coordinate that moves less than this (SD in the model frame, mm) was hardly exercised:
  // its figures are not to be trusted for motions that move it.
  double exercised_mm = 3.0;
  // The verdict's bounds on the held-out figures of the exercised coordinates.
  double good_rmse_mm = 3.0;
  double good_r = 0.9;
  bool fallback = true;  // fit the fallback too
  // The fallback's inputs: the fingertips' positions and their directions from the finger bases
  // on the hand (J4→J1, J5→J9), which a frame without J2 or J8 still has, as has the reduced
  // marker set; kNone: positions only.
  AngleConvention fallback_angles = AngleConvention::kBaseUnitVector;
  // The models' degrees (RegressionModel::degree). The main model has the distal directions, which
  // place the finger's links almost linearly: the paper's linear model. The fallback has only the
  // fingertips' places, from which the links follow along a curve, which a higher degree follows
  // better where the capture went but extrapolates worse beyond it. 0 (the default): the degree 1
  // to 3 whose fallback does best on the held-out frames (the RMS over J2, J3, J7, J8 in the model
  // frame); 1 without held-out frames. Chosen on the held-out frames, its held-out figures are a
  // little optimistic.
  int degree = 1;
  int fallback_degree = 0;

  std::string Check() const;  // names the first bad field, or "" (util/check.h)
};

struct SubjectCoordinate {
  int joint = 0;  // 2, 3, 4, 5, 7, 8
  char coord = 'x';
  double sd_mm = 0;  // spread of the measured coordinate in the model frame over the usable frames
  bool defines_frame = false;  // constant by construction (hand frame: J4 y, z and J5 z)
  bool exercised = true;       // sd_mm >= exercised_mm (or defines the frame)
  CoordinateStats held_out;    // model frame, on the held-out frames
};

struct SubjectModelResult {
  FitResult fit;           // the main model (with fit.model.fallback set when fitted)
  FitResult fallback_fit;  // the fallback; frames_total 0 when not fitted
  // With fallback_degree 0: the held-out RMS (mm, J2 J3 J7 J8, model frame) of the fallback fitted
  // at degree 1, 2 and 3 (NaN: the capture could not support it, its fit refused), the one chosen
  // being fallback_fit; without held-out frames only degree 1, +inf; empty with a fixed degree.
  std::vector<double> fallback_degree_rmse_mm;
  double seconds = 0;                                 // span of the usable frames
  double tip_motion_mm = 0;                           // RMS motion of J1 and J9 in the model frame
  std::array<SubjectCoordinate, kNumOutputs> coords;  // table 2 order: joint, then x, y, z
  // Flexion RMSE (deg, model/joints.h; index MP, PIP, DIP, thumb CM, MP, IP) on the held-out
  // frames with J2, J3, J7, J8 from the model and the rest measured, against the measured angles:
  // the main model's, and the fallback's alone (what the reduced marker set streams); NaN without
  // a fallback.
  std::array<double, kNumFlexions> flexion_rmse_deg{};
  std::array<double, kNumFlexions> fallback_flexion_rmse_deg{};
  bool good = false;                  // every exercised coordinate meets the bounds
  std::vector<std::string> warnings;  // for the user: unexercised coordinates, weak figures, fit's
  std::string verdict;                // one line
};

// Fits a subject's model. Throws InputError with a clear message when the capture lacks a marker
// the fit needs in every frame, is too short (min_seconds) or too still (min_tip_motion_mm), or
// the fit itself fails (Fit's errors).
SubjectModelResult FitSubjectModel(const std::vector<MarkerFrame>& frames,
                                   const SubjectModelOptions& options = {});

}  // namespace yubi
