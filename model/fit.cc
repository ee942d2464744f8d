#include "model/fit.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "util/check.h"
#include "util/error.h"
#include "util/stats.h"

namespace yubi {
namespace {

constexpr double kDegPerRad = 180.0 / M_PI;

// A frame with every marker the fit needs.
struct Sample {
  size_t index = 0;  // into the input frames
  InputVector raw;   // model-frame inputs, angles raw in (−180, 180]
  Eigen::Isometry3d model_from_world;
};

std::string Percent(double fraction) {
  std::ostringstream os;
  os << fraction * 100 << " %";
  return os.str();
}

std::string JoinMarkers(const std::bitset<kNumJoints>& b) {
  std::string out;
  for (int j = 0; j < kNumJoints; ++j)
    if (b.test(j)) out += (out.empty() ? "" : ", ") + std::string(JointLabel(j));
  return out;
}

// "J3 (index PIP) in 80 frames, J1 (index tip) in 12 frames", most often missing first.
std::string MissingSummary(const std::array<int64_t, kNumJoints>& missing) {
  std::array<int, kNumJoints> order;
  for (int j = 0; j < kNumJoints; ++j) order[j] = j;
  std::stable_sort(order.begin(), order.end(),
                   [&](int a, int b) { return missing[a] > missing[b]; });
  std::string out;
  for (int j : order) {
    if (missing[j] == 0) continue;
    out += (out.empty() ? "" : ", ") + std::string(JointDescription(j)) + " in " +
           std::to_string(missing[j]) + (missing[j] == 1 ? " frame" : " frames");
  }
  return out;
}

// A figure for the model file's fit section, rounded so the file stays readable.
YAML::Node Figure(double v) {
  if (!std::isfinite(v)) return YAML::Node(".nan");
  return YAML::Node(ShortestDouble(std::round(v * 1e6) / 1e6));
}

// {R: {x: {2: .., 3: .., ...}, y: ..., z: ...}, R2: ...}; a row that defines the frame says so.
void AddStatsTables(const std::array<CoordinateStats, kNumOutputs>& stats,
                    const std::bitset<kNumOutputs>& defines_frame, YAML::Node* node) {
  for (const char* what : {"R", "R2"}) {
    YAML::Node table(YAML::NodeType::Map);
    for (int c = 0; c < 3; ++c) {
      YAML::Node row(YAML::NodeType::Map);
      for (int s = 0; s < kNumOutputJoints; ++s) {
        const int r = OutputRow(c, s);
        const CoordinateStats& st = stats[r];
        row[kOutputJoints[s]] = defines_frame.test(r) ? YAML::Node("defines the frame")
                                                      : Figure(what[1] == '2' ? st.r2 : st.r);
      }
      table[std::string(1, CoordName(c))] = row;
    }
    (*node)[what] = table;
  }
}

YAML::Node EvaluationNode(const Evaluation& e) {
  YAML::Node node(YAML::NodeType::Map);
  node["frames"] = e.frames;
  AddStatsTables(e.stats, std::bitset<kNumOutputs>(), &node);
  if (e.frame != ModelFrame::kWorld) {
    YAML::Node model_frame(YAML::NodeType::Map);
    model_frame["frame"] = ModelFrameName(e.frame);
    AddStatsTables(e.model_stats, e.defines_frame, &model_frame);
    node["model_frame"] = model_frame;
  }
  return node;
}

// "x1, z9" or "the constant".
std::string JoinColumns(const std::vector<int>& cols, const std::vector<const char*>& names) {
  std::string out;
  for (int col : cols)
    out += (out.empty() ? "" : ", ") + std::string(static_cast<size_t>(col) >= names.size()
                                                       ? "the constant"
                                                       : names[static_cast<size_t>(col)]);
  return out;
}

std::vector<LabelledMarkers> Subset(const std::vector<LabelledMarkers>& frames,
                                    const std::vector<size_t>& index) {
  std::vector<LabelledMarkers> out;
  out.reserve(index.size());
  for (size_t i : index) out.push_back(frames[i]);
  return out;
}

AngleUnwrapper::Angles AnglesOf(const InputVector& inputs) {
  AngleUnwrapper::Angles a;
  for (int i = 0; i < kNumAngles; ++i) a[i] = inputs[kAngleInputs[i]];
  return a;
}

}  // namespace

CoordinateStats CompareSeries(const std::vector<double>& measured,
                              const std::vector<double>& estimated) {
  if (measured.size() != estimated.size())
    throw std::invalid_argument("CompareSeries: series of different lengths");
  CoordinateStats st;
  const size_t n = measured.size();
  if (n == 0) return st;
  double mean_m = 0, mean_e = 0;
  for (size_t i = 0; i < n; ++i) {
    mean_m += measured[i];
    mean_e += estimated[i];
  }
  mean_m /= static_cast<double>(n);
  mean_e /= static_cast<double>(n);
  double ss_tot = 0, ss_est = 0, ss_res = 0, cross = 0;
  for (size_t i = 0; i < n; ++i) {
    const double dm = measured[i] - mean_m;
    const double de = estimated[i] - mean_e;
    const double res = measured[i] - estimated[i];
    ss_tot += dm * dm;
    ss_est += de * de;
    cross += dm * de;
    ss_res += res * res;
  }
  st.rmse_mm = std::sqrt(ss_res / static_cast<double>(n));
  // A series whose spread is below 1e-10 mm is constant up to rounding: nothing to explain.
  const double tiny = static_cast<double>(n) * 1e-20;
  if (n >= 2 && ss_tot > tiny) {
    st.r2 = 1.0 - ss_res / ss_tot;
    if (ss_est > tiny) st.r = cross / std::sqrt(ss_tot * ss_est);
  }
  return st;
}

Evaluation Evaluate(const RegressionModel& model, const std::vector<LabelledMarkers>& frames) {
  Evaluation e;
  e.frame = model.frame;
  e.defines_frame = FrameDefinedOutputs(model.frame);
  const bool world = model.frame == ModelFrame::kWorld;
  // World-frame series and, for the wrist and hand frames, model-frame ones.
  std::array<std::vector<double>, kNumOutputs> measured, estimated, measured_m, estimated_m;
  for (auto* series : {&measured, &estimated, &measured_m, &estimated_m})
    for (auto& v : *series) v.reserve(frames.size());
  JointEstimate est;
  for (const LabelledMarkers& m : frames) {
    bool outputs = true;
    for (int joint : kOutputJoints) outputs = outputs && m.Has(joint - 1);
    if (!outputs) {
      ++e.skipped;
      continue;
    }
    model.Apply(m, &est);
    if (!est.ok) {
      ++e.skipped;
      continue;
    }
    // The same transform Apply used (it succeeded, so this does too).
    Eigen::Isometry3d model_from_world = Eigen::Isometry3d::Identity();
    if (!world && !ComputeModelFromWorld(model.frame, m, &model_from_world, nullptr)) {
      ++e.skipped;
      continue;
    }
    ++e.frames;
    for (int s = 0; s < kNumOutputJoints; ++s) {
      const Eigen::Vector3d& meas = m.pos[kOutputJoints[s] - 1];
      for (int c = 0; c < 3; ++c) {
        measured[OutputRow(c, s)].push_back(meas[c]);
        estimated[OutputRow(c, s)].push_back(est.joints[s][c]);
      }
      if (world) continue;
      const Eigen::Vector3d meas_m = model_from_world * meas;
      const Eigen::Vector3d est_m = model_from_world * est.joints[s];
      for (int c = 0; c < 3; ++c) {
        measured_m[OutputRow(c, s)].push_back(meas_m[c]);
        estimated_m[OutputRow(c, s)].push_back(est_m[c]);
      }
    }
  }
  for (int r = 0; r < kNumOutputs; ++r) {
    e.stats[r] = CompareSeries(measured[r], estimated[r]);
    if (world) {
      e.model_stats[r] = e.stats[r];
    } else if (!e.defines_frame.test(r)) {
      e.model_stats[r] = CompareSeries(measured_m[r], estimated_m[r]);
    }
  }
  return e;
}

std::vector<size_t> FindSegments(const std::vector<MarkerFrame>& frames, double max_gap_periods) {
  std::vector<size_t> starts;
  if (frames.empty()) return starts;
  starts.push_back(0);
  if (!(max_gap_periods > 0.0)) return starts;
  // The usual step of the frame number (1, or more for a file of every n-th frame) and the usual
  // time per frame number: medians, so that the few steps across segments do not matter.
  std::vector<double> steps, periods;
  for (size_t i = 1; i < frames.size(); ++i) {
    const int64_t df = frames[i].frame - frames[i - 1].frame;
    const int64_t dt = frames[i].timestamp_ns - frames[i - 1].timestamp_ns;
    if (df <= 0) continue;
    steps.push_back(static_cast<double>(df));
    if (dt > 0) periods.push_back(static_cast<double>(dt) / static_cast<double>(df));
  }
  const double step = std::max(Median(steps), 1.0);
  const double period_ns = Median(periods);  // 0: the timestamps say nothing
  for (size_t i = 1; i < frames.size(); ++i) {
    const int64_t df = frames[i].frame - frames[i - 1].frame;
    const int64_t dt = frames[i].timestamp_ns - frames[i - 1].timestamp_ns;
    bool split = df <= 0 || static_cast<double>(df) > max_gap_periods * step;
    if (period_ns > 0.0)
      split = split || dt < 0 || static_cast<double>(dt) > max_gap_periods * step * period_ns;
    if (split) starts.push_back(i);
  }
  return starts;
}

std::bitset<kNumJoints> FitMarkers(ModelFrame frame) {
  return FitMarkers(frame, AngleConvention::kAtan2);
}

std::bitset<kNumJoints> FitMarkers(ModelFrame frame, AngleConvention angles) {
  std::bitset<kNumJoints> b = InputMarkers(frame, angles);
  for (int joint : kOutputJoints) b.set(joint - 1);
  return b;
}

namespace {

// The least squares of SolveLeastSquares over the m columns of `inputs` (named `names`) and a
// constant: returns (m + 1) × 18 coefficients, the constant last.
Eigen::MatrixXd SolveColumns(const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets,
                             std::vector<std::string>* warnings,
                             const std::vector<const char*>& names) {
  const int m = static_cast<int>(inputs.cols());
  const int m1 = m + 1;
  const Eigen::Index n = inputs.rows();
  if (n < m1)
    throw InputError("cannot fit: " + std::to_string(n) + " frames for " + std::to_string(m1) +
                     " coefficients");
  Eigen::MatrixXd x(n, m1);
  x.leftCols(m) = inputs;
  x.col(m).setOnes();
  // Columns scaled to unit RMS so that the rank decision compares like with like (positions in mm
  // and angles in degrees, both ~100, unit-vector components ~1, and the constant 1); the
  // coefficients are unscaled afterwards.
  Eigen::VectorXd scale(m1);
  std::vector<int> zero;
  for (int k = 0; k < m1; ++k) {
    scale[k] = std::sqrt(x.col(k).squaredNorm() / static_cast<double>(n));
    if (!(scale[k] > 0.0)) zero.push_back(k);  // never the constant (all ones)
  }
  if (!zero.empty()) {
    throw InputError("cannot fit: " + std::string(zero.size() == 1 ? "input " : "inputs ") +
                     JoinColumns(zero, names) +
                     (zero.size() == 1 ? " is zero in every frame, so its coefficient is"
                                       : " are zero in every frame, so their coefficients are") +
                     " undetermined");
  }
  const Eigen::MatrixXd xs = x * scale.cwiseInverse().asDiagonal();

  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr;
  qr.setThreshold(1e-10);
  qr.compute(xs);
  auto column_name = [&](int k) {
    return JoinColumns({static_cast<int>(qr.colsPermutation().indices()[k])}, names);
  };
  const int rank = static_cast<int>(qr.rank());
  if (rank < m1) {
    // First the inputs that never change (each indistinguishable from the constant term; which of
    // the two the QR calls dependent is arbitrary), then, with those left out, the inputs that are
    // combinations of others.
    std::vector<int> constant, kept;
    for (int k = 0; k < m; ++k) {
      const double spread = xs.col(k).maxCoeff() - xs.col(k).minCoeff();  // unit-RMS column
      (spread <= 1e-9 ? constant : kept).push_back(k);
    }
    kept.push_back(m);
    std::vector<int> dependent;
    if (constant.empty()) {
      for (int k = rank; k < m1; ++k)
        dependent.push_back(static_cast<int>(qr.colsPermutation().indices()[k]));
    } else {
      Eigen::MatrixXd reduced(n, static_cast<Eigen::Index>(kept.size()));
      for (size_t i = 0; i < kept.size(); ++i)
        reduced.col(static_cast<Eigen::Index>(i)) = xs.col(kept[i]);
      Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr2;
      qr2.setThreshold(1e-10);
      qr2.compute(reduced);
      for (Eigen::Index k = qr2.rank(); k < reduced.cols(); ++k)
        dependent.push_back(kept[static_cast<size_t>(qr2.colsPermutation().indices()[k])]);
    }
    std::string detail;
    if (!constant.empty()) {
      detail += JoinColumns(constant, names) +
                (constant.size() == 1 ? " never changes" : " never change") +
                " (a constant input cannot be told apart from the constant term)";
    }
    if (!dependent.empty()) {
      detail += (detail.empty() ? "" : "; ") + JoinColumns(dependent, names) +
                (dependent.size() == 1 ? " is" : " are") +
                " a linear combination of the other inputs";
    }
    throw InputError("cannot fit: the design matrix is rank-deficient (rank " +
                     std::to_string(rank) + " of " + std::to_string(m1) + ") over these " +
                     std::to_string(n) + " frames: " + detail +
                     "; the motion must vary every input independently");
  }
  const double pivot_ratio = std::abs(qr.matrixR()(m1 - 1, m1 - 1)) / qr.maxPivot();
  if (pivot_ratio < 1e-6 && warnings) {
    warnings->push_back("the inputs are nearly collinear (pivot ratio " +
                        ShortestDouble(pivot_ratio) + "): " + column_name(m1 - 1) +
                        " is almost a combination of the others; its coefficients are unstable");
  }
  return scale.cwiseInverse().asDiagonal() * qr.solve(targets);  // (m + 1) × 18
}

}  // namespace

CoefficientMatrix SolveLeastSquares(const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets,
                                    std::vector<std::string>* warnings,
                                    const std::array<const char*, kNumInputs>& names,
                                    const std::bitset<kNumInputs>& used,
                                    const Eigen::MatrixXd& extra,
                                    const std::vector<std::string>& extra_names,
                                    Eigen::MatrixXd* extra_coefficients) {
  const Eigen::Index n = inputs.rows();
  if (inputs.cols() != kNumInputs || targets.cols() != kNumOutputs || targets.rows() != n)
    throw std::invalid_argument("SolveLeastSquares: inputs must be n x 12 and targets n x 18");
  // Only the used columns enter the design; the others' coefficients are 0.
  std::vector<int> cols;
  std::vector<const char*> col_names;
  for (int k = 0; k < kNumInputs; ++k) {
    if (!used.test(k)) continue;
    cols.push_back(k);
    col_names.push_back(names[static_cast<size_t>(k)]);
  }
  // The extra columns (polynomial terms) follow them, then the constant.
  const Eigen::Index n_extra = extra.cols();
  if (n_extra > 0 &&
      (extra.rows() != n || static_cast<Eigen::Index>(extra_names.size()) != n_extra))
    throw std::invalid_argument("SolveLeastSquares: extra must be n x (its names)");
  for (const std::string& name : extra_names) col_names.push_back(name.c_str());
  const Eigen::Index n_used = static_cast<Eigen::Index>(cols.size());
  Eigen::MatrixXd x(n, n_used + n_extra);
  for (size_t i = 0; i < cols.size(); ++i)
    x.col(static_cast<Eigen::Index>(i)) = inputs.col(cols[i]);
  if (n_extra > 0) x.rightCols(n_extra) = extra;
  const Eigen::MatrixXd b = SolveColumns(x, targets, warnings, col_names);
  CoefficientMatrix out = CoefficientMatrix::Zero();
  for (size_t i = 0; i < cols.size(); ++i)
    out.col(cols[i]) = b.row(static_cast<Eigen::Index>(i)).transpose();
  out.col(kNumInputs) = b.row(b.rows() - 1).transpose();
  if (extra_coefficients) *extra_coefficients = b.middleRows(n_used, n_extra).transpose();
  return out;
}

std::string FitOptions::Check() const {
  std::string p = check::First(
      {check::Range("degree", degree, 1, kMaxDegree), check::Range("holdout", holdout, 0, 0.9),
       check::Range("min_frames_per_coefficient", min_frames_per_coefficient, 1, 1000000)});
  if (p.empty() && !std::is_sorted(segment_starts.begin(), segment_starts.end()))
    p = "segment_starts must be ascending";
  return p;
}

FitResult Fit(const std::vector<LabelledMarkers>& frames, const FitOptions& options) {
  if (const std::string p = options.Check(); !p.empty()) throw InputError("fit: " + p);
  if (frames.empty()) throw InputError("no frames to fit");
  for (size_t i = 0; i < options.segment_starts.size(); ++i) {
    const size_t start = options.segment_starts[i];
    if (start >= frames.size() || (i > 0 && start <= options.segment_starts[i - 1]))
      throw std::invalid_argument("Fit: segment_starts must be ascending indices into the frames");
  }

  FitResult res;
  res.frames_total = static_cast<int64_t>(frames.size());
  const std::bitset<kNumJoints> need = FitMarkers(options.frame, options.angles);
  const FeatureOptions feature_options{options.frame, options.angles};
  const auto& names = InputNames(options.angles);
  const bool angular = IsAngular(options.angles);

  // 1. The usable frames.
  std::array<int64_t, kNumJoints> missing{};
  int64_t degenerate = 0;
  const char* degenerate_why = "";
  std::vector<Sample> samples;
  samples.reserve(frames.size());
  for (size_t i = 0; i < frames.size(); ++i) {
    const LabelledMarkers& m = frames[i];
    bool all = true;
    for (int j = 0; j < kNumJoints; ++j) {
      if (need.test(j) && !m.Has(j)) {
        ++missing[j];
        all = false;
      }
    }
    if (!all) continue;
    Features f;
    const char* why = "";
    if (!ComputeFeatures(feature_options, m, &f, &why)) {
      ++degenerate;
      degenerate_why = why;
      continue;
    }
    samples.push_back(Sample{i, f.inputs, f.model_from_world});
  }
  res.frames_usable = static_cast<int64_t>(samples.size());

  // 2. The split: in each segment, the last round(holdout · n) of its n usable frames are held out.
  // Samples are in input order, so each segment's samples are a contiguous run of them.
  const size_t n_usable = samples.size();
  std::vector<size_t> bounds = {0};
  for (size_t start : options.segment_starts)
    if (start > 0) bounds.push_back(start);
  bounds.push_back(frames.size());
  std::vector<bool> held(n_usable, false);
  // Sample runs [seg_lo[s], seg_lo[s + 1]) per segment.
  std::vector<size_t> seg_lo;
  size_t n_hold = 0;
  {
    size_t r = 0;
    for (size_t s = 0; s + 1 < bounds.size(); ++s) {
      SegmentSplit seg;
      seg.begin = bounds[s];
      seg.end = bounds[s + 1];
      const size_t lo = r;
      while (r < n_usable && samples[r].index < seg.end) ++r;
      seg_lo.push_back(lo);
      const size_t n = r - lo;
      const size_t h = static_cast<size_t>(std::llround(options.holdout * static_cast<double>(n)));
      for (size_t k = r - h; k < r; ++k) held[k] = true;
      seg.usable = static_cast<int64_t>(n);
      seg.held_out = static_cast<int64_t>(h);
      seg.fit = static_cast<int64_t>(n - h);
      n_hold += h;
      res.segments.push_back(seg);
    }
    seg_lo.push_back(n_usable);
  }
  const size_t n_fit = n_usable - n_hold;
  const int n_coefficients = kNumCoefficients + NumPolynomialTerms(options.degree);
  const size_t n_needed =
      static_cast<size_t>(options.min_frames_per_coefficient) * static_cast<size_t>(n_coefficients);
  std::string skipped_detail = MissingSummary(missing);
  if (degenerate > 0) {
    skipped_detail += (skipped_detail.empty() ? "" : "; ") + std::to_string(degenerate) +
                      " with degenerate geometry (" + degenerate_why + ")";
  }
  if (n_fit < n_needed) {
    std::ostringstream os;
    if (n_usable == 0) {
      os << "no frame has every marker the fit needs (" << JoinMarkers(need) << " for the "
         << ModelFrameName(options.frame) << " frame)";
    } else if (n_usable == frames.size()) {
      os << "too few frames: " << n_usable << (n_usable == 1 ? " frame" : " frames")
         << ", all with every marker the fit needs";
      if (n_hold > 0) os << ", " << n_fit << " after holding out " << Percent(options.holdout);
    } else {
      os << "only " << n_usable << " of " << frames.size()
         << " frames have every marker the fit needs (" << JoinMarkers(need) << ")";
      if (n_hold > 0) os << ", " << n_fit << " after holding out " << Percent(options.holdout);
    }
    os << "; the fit needs at least " << n_needed << " (" << options.min_frames_per_coefficient
       << " per coefficient, " << n_coefficients << " coefficients)";
    if (!skipped_detail.empty()) os << ". Missing: " << skipped_detail;
    throw InputError(os.str());
  }
  if (n_usable < frames.size()) {
    res.warnings.push_back(std::to_string(frames.size() - n_usable) + " of " +
                           std::to_string(frames.size()) +
                           " frames skipped, missing: " + skipped_detail);
  }
  std::vector<size_t> fit_rows;  // into samples
  fit_rows.reserve(n_fit);
  for (size_t r = 0; r < n_usable; ++r) {
    (held[r] ? res.holdout_frames : res.fit_frames).push_back(samples[r].index);
    if (!held[r]) fit_rows.push_back(r);
  }
  if (n_hold > 0 && n_hold < static_cast<size_t>(kNumCoefficients))
    res.warnings.push_back("only " + std::to_string(n_hold) +
                           " held-out frames: their R and R2 are rough");
  if (options.holdout > 0.0 && res.segments.size() > 1) {
    for (size_t s = 0; s < res.segments.size(); ++s) {
      const SegmentSplit& seg = res.segments[s];
      if (seg.usable > 0 && (seg.held_out == 0 || seg.fit == 0))
        res.warnings.push_back("segment " + std::to_string(s + 1) + " (input indices " +
                               std::to_string(seg.begin) + " to " + std::to_string(seg.end - 1) +
                               ") has only " + std::to_string(seg.usable) +
                               (seg.usable == 1 ? " usable frame: " : " usable frames: ") +
                               (seg.held_out == 0 ? "none" : "all") + " held out");
    }
  }

  RegressionModel& model = res.model;
  model.frame = options.frame;
  model.angle_convention = options.angles;
  if (angular) {
    // 3. Angle centres: the circular mean of each angle over the fitted frames, rounded to 0.001°
    // for a readable file. Wrapping around it keeps a motion near ±180° continuous.
    for (int a = 0; a < kNumAngles; ++a) {
      double s = 0, c = 0;
      for (size_t r : fit_rows) {
        const double rad = samples[r].raw[kAngleInputs[a]] / kDegPerRad;
        s += std::sin(rad);
        c += std::cos(rad);
      }
      if (std::hypot(s, c) < 1e-6 * static_cast<double>(n_fit)) {
        model.angle_center_deg[a] = 0.0;
        res.warnings.push_back(std::string("angle ") + names[kAngleInputs[a]] +
                               " points every way equally; it has no usable centre");
      } else {
        model.angle_center_deg[a] = std::round(std::atan2(s, c) * kDegPerRad * 1000.0) / 1000.0;
      }
    }
  }

  // 4. The inputs as the model sees them (angles wrapped); cut crossings before and after the
  // wrapping, over the usable frames of each segment in time order (a jump between two segments is
  // not a motion).
  std::vector<InputVector> wrapped(n_usable);
  for (size_t r = 0; r < n_usable; ++r) {
    wrapped[r] = samples[r].raw;
    model.WrapAngles(&wrapped[r]);
  }
  if (angular) {
    for (size_t s = 0; s + 1 < seg_lo.size(); ++s) {
      AngleUnwrapper raw_unwrapper, wrapped_unwrapper;
      for (size_t r = seg_lo[s]; r < seg_lo[s + 1]; ++r) {
        raw_unwrapper.Unwrap(AnglesOf(samples[r].raw));
        wrapped_unwrapper.Unwrap(AnglesOf(wrapped[r]));
      }
      for (int a = 0; a < kNumAngles; ++a) {
        res.cut_crossings[a] += raw_unwrapper.crossings(a);
        res.wrapped_jumps[a] += wrapped_unwrapper.crossings(a);
      }
    }
    for (int a = 0; a < kNumAngles; ++a) {
      const std::string name = names[kAngleInputs[a]];
      if (res.wrapped_jumps[a] > 0) {
        res.warnings.push_back(
            "angle " + name + " spans the whole circle (" + std::to_string(res.wrapped_jumps[a]) +
            " jumps of more than 180 deg remain after centring it at " +
            ShortestDouble(model.angle_center_deg[a]) +
            " deg); the linear model cannot follow it. Every plane angle has this singularity (it "
            "is undefined where the direction is along the plane's normal): fit with the "
            "unit_vector convention (yubi fit --angles unit_vector), whose inputs are the "
            "direction's components and have no cut");
      } else if (res.cut_crossings[a] > 0) {
        res.warnings.push_back("angle " + name + " crosses the +-180 deg cut in " +
                               std::to_string(res.cut_crossings[a]) +
                               " frames; the model wraps it around " +
                               ShortestDouble(model.angle_center_deg[a]) + " deg instead");
      }
    }
  }

  // 5. The inputs and the 18 targets of the fitted frames, all in the model frame.
  Eigen::MatrixXd inputs(static_cast<Eigen::Index>(n_fit), kNumInputs);
  Eigen::MatrixXd targets(static_cast<Eigen::Index>(n_fit), kNumOutputs);
  for (size_t i = 0; i < n_fit; ++i) {
    const size_t r = fit_rows[i];
    inputs.row(static_cast<Eigen::Index>(i)) = wrapped[r].transpose();
    const LabelledMarkers& m = frames[samples[r].index];
    for (int s = 0; s < kNumOutputJoints; ++s) {
      const Eigen::Vector3d p = samples[r].model_from_world * m.pos[kOutputJoints[s] - 1];
      for (int c = 0; c < 3; ++c) targets(static_cast<Eigen::Index>(i), OutputRow(c, s)) = p[c];
    }
  }
  model.degree = options.degree;
  // The polynomial terms of the fitted frames (none at degree 1), solved with the inputs.
  const int n_terms = NumPolynomialTerms(options.degree);
  Eigen::MatrixXd terms(static_cast<Eigen::Index>(n_fit), n_terms);
  PolynomialVector t;
  for (size_t i = 0; i < n_fit && n_terms > 0; ++i) {
    PolynomialTerms(options.degree, wrapped[fit_rows[i]], &t);
    terms.row(static_cast<Eigen::Index>(i)) = t.transpose();
  }
  model.degree = options.degree;
  Eigen::MatrixXd polynomial;
  model.coefficients =
      SolveLeastSquares(inputs, targets, &res.warnings, names, UsedInputs(options.angles), terms,
                        PolynomialTermNames(options.degree), &polynomial);
  model.polynomial = polynomial;

  // 6. Scores on the fitted and held-out frames.
  res.fitted = Evaluate(model, Subset(frames, res.fit_frames));
  if (!res.holdout_frames.empty())
    res.held_out = Evaluate(model, Subset(frames, res.holdout_frames));

  std::ostringstream desc;
  desc << "least-squares fit of " << n_fit << " frames, " << ModelFrameName(options.frame)
       << " frame, " << AngleConventionName(options.angles) << " inputs";
  if (options.degree > 1) desc << ", degree " << options.degree;
  model.description = desc.str();
  YAML::Node info(YAML::NodeType::Map);
  info["method"] = "ordinary least squares, column-pivoting QR";
  info["frames_total"] = res.frames_total;
  info["frames_usable"] = res.frames_usable;
  info["frames_fit"] = static_cast<int64_t>(n_fit);
  info["frames_holdout"] = static_cast<int64_t>(n_hold);
  info["holdout_fraction"] = ShortestDouble(options.holdout);
  info["holdout_rule"] = "last frames of each segment in time order";
  info["segments"] = static_cast<int64_t>(res.segments.size());
  info["fitted"] = EvaluationNode(res.fitted);
  if (n_hold > 0) info["held_out"] = EvaluationNode(res.held_out);
  model.fit_info = YamlTree(info);
  return res;
}

nlohmann::json EvaluationToJson(const Evaluation& e) {
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  const std::bitset<kNumOutputJoints> frame_markers = FrameMarkerOutputs(e.frame);
  auto coords = [&](const std::array<CoordinateStats, kNumOutputs>& stats, bool model_frame) {
    nlohmann::json out = nlohmann::json::array();
    for (int s = 0; s < kNumOutputJoints; ++s) {
      for (int c = 0; c < 3; ++c) {
        const int r = OutputRow(c, s);
        const bool defines = model_frame && e.defines_frame.test(r);
        const CoordinateStats& st = stats[r];
        nlohmann::json row = {{"joint", kOutputJoints[s]},
                              {"name", OutputJointName(s)},
                              {"coord", std::string(1, CoordName(c))},
                              {"R", defines ? nlohmann::json() : number(st.r)},
                              {"R2", defines ? nlohmann::json() : number(st.r2)},
                              {"rmse_mm", defines ? nlohmann::json() : number(st.rmse_mm)}};
        if (model_frame) {
          row["defines_frame"] = defines;
        } else {
          row["frame_marker"] = frame_markers.test(s);
        }
        out.push_back(row);
      }
    }
    return out;
  };
  nlohmann::json model_frame;  // null for a world-frame model
  if (e.frame != ModelFrame::kWorld)
    model_frame = {{"frame", ModelFrameName(e.frame)}, {"coords", coords(e.model_stats, true)}};
  return {{"frames", e.frames},
          {"skipped", e.skipped},
          {"frame", ModelFrameName(e.frame)},
          {"coords", coords(e.stats, false)},
          {"model_frame", model_frame}};
}

}  // namespace yubi
