#include "model/fit.h"

#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <sstream>
#include <stdexcept>

#include "util/error.h"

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

YAML::Node EvaluationNode(const Evaluation& e) {
  YAML::Node node(YAML::NodeType::Map);
  node["frames"] = e.frames;
  for (const char* what : {"R", "R2"}) {
    YAML::Node table(YAML::NodeType::Map);
    for (int c = 0; c < 3; ++c) {
      YAML::Node row(YAML::NodeType::Map);
      for (int s = 0; s < kNumOutputJoints; ++s) {
        const CoordinateStats& st = e.stats[OutputRow(c, s)];
        row[kOutputJoints[s]] = Figure(what[1] == '2' ? st.r2 : st.r);
      }
      table[std::string(1, CoordName(c))] = row;
    }
    node[what] = table;
  }
  return node;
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
  std::array<std::vector<double>, kNumOutputs> measured, estimated;
  for (auto& v : measured) v.reserve(frames.size());
  for (auto& v : estimated) v.reserve(frames.size());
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
    ++e.frames;
    for (int s = 0; s < kNumOutputJoints; ++s) {
      for (int c = 0; c < 3; ++c) {
        measured[OutputRow(c, s)].push_back(m.pos[kOutputJoints[s] - 1][c]);
        estimated[OutputRow(c, s)].push_back(est.joints[s][c]);
      }
    }
  }
  for (int r = 0; r < kNumOutputs; ++r) e.stats[r] = CompareSeries(measured[r], estimated[r]);
  return e;
}

std::bitset<kNumJoints> FitMarkers(ModelFrame frame) {
  std::bitset<kNumJoints> b = InputMarkers(frame);
  for (int joint : kOutputJoints) b.set(joint - 1);
  return b;
}

CoefficientMatrix SolveLeastSquares(const Eigen::MatrixXd& inputs, const Eigen::MatrixXd& targets,
                                    std::vector<std::string>* warnings) {
  const Eigen::Index n = inputs.rows();
  if (inputs.cols() != kNumInputs || targets.cols() != kNumOutputs || targets.rows() != n)
    throw std::invalid_argument("SolveLeastSquares: inputs must be n x 12 and targets n x 18");
  if (n < kNumCoefficients)
    throw InputError("cannot fit: " + std::to_string(n) + " frames for " +
                     std::to_string(kNumCoefficients) + " coefficients");
  Eigen::MatrixXd x(n, kNumCoefficients);
  x.leftCols(kNumInputs) = inputs;
  x.col(kNumInputs).setOnes();
  // Columns scaled to unit RMS so that the rank decision compares like with like (positions in mm
  // and angles in degrees, both ~100, and the constant 1); the coefficients are unscaled
  // afterwards.
  Eigen::VectorXd scale(kNumCoefficients);
  for (int k = 0; k < kNumCoefficients; ++k) {
    scale[k] = std::sqrt(x.col(k).squaredNorm() / static_cast<double>(n));
    if (!(scale[k] > 0.0))
      throw InputError(std::string("cannot fit: input ") + kInputNames[k] +
                       " is zero in every frame, so its coefficient is undetermined");
  }
  const Eigen::MatrixXd xs = x * scale.cwiseInverse().asDiagonal();

  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr;
  qr.setThreshold(1e-10);
  qr.compute(xs);
  auto column_name = [&](int k) {
    const int col = qr.colsPermutation().indices()[k];
    return std::string(col == kNumInputs ? "the constant" : kInputNames[col]);
  };
  const int rank = static_cast<int>(qr.rank());
  if (rank < kNumCoefficients) {
    std::string names;
    for (int k = rank; k < kNumCoefficients; ++k)
      names += (names.empty() ? "" : ", ") + column_name(k);
    throw InputError("cannot fit: the design matrix is rank-deficient (rank " +
                     std::to_string(rank) + " of " + std::to_string(kNumCoefficients) +
                     "): " + names +
                     " is constant or a linear combination of the other inputs over these " +
                     std::to_string(n) + " frames; the motion must vary every input");
  }
  const double pivot_ratio =
      std::abs(qr.matrixR()(kNumCoefficients - 1, kNumCoefficients - 1)) / qr.maxPivot();
  if (pivot_ratio < 1e-6 && warnings) {
    warnings->push_back("the inputs are nearly collinear (pivot ratio " +
                        ShortestDouble(pivot_ratio) + "): " + column_name(kNumCoefficients - 1) +
                        " is almost a combination of the others; its coefficients are unstable");
  }
  const Eigen::MatrixXd b = scale.cwiseInverse().asDiagonal() * qr.solve(targets);  // 13 × 18
  return b.transpose();
}

FitResult Fit(const std::vector<LabelledMarkers>& frames, const FitOptions& options) {
  if (!(options.holdout >= 0.0 && options.holdout <= 0.9))
    throw InputError("holdout must be a fraction in [0, 0.9], got " +
                     ShortestDouble(options.holdout));
  if (options.min_frames_per_coefficient < 1)
    throw InputError("min_frames_per_coefficient must be at least 1");
  if (frames.empty()) throw InputError("no frames to fit");

  FitResult res;
  res.frames_total = static_cast<int64_t>(frames.size());
  const std::bitset<kNumJoints> need = FitMarkers(options.frame);
  const FeatureOptions feature_options{options.frame, options.angles};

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

  // 2. The split: the last round(holdout · N) usable frames are held out.
  const size_t n_usable = samples.size();
  const size_t n_hold = static_cast<size_t>(std::llround(options.holdout * n_usable));
  const size_t n_fit = n_usable - n_hold;
  const size_t n_needed =
      static_cast<size_t>(options.min_frames_per_coefficient) * kNumCoefficients;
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
    } else {
      os << "only " << n_usable << " of " << frames.size()
         << " frames have every marker the fit needs (" << JoinMarkers(need) << ")";
      if (n_hold > 0) os << ", " << n_fit << " after holding out " << Percent(options.holdout);
    }
    os << "; the fit needs at least " << n_needed << " (" << options.min_frames_per_coefficient
       << " per coefficient, " << kNumCoefficients << " coefficients)";
    if (!skipped_detail.empty()) os << ". Missing: " << skipped_detail;
    throw InputError(os.str());
  }
  if (n_usable < frames.size()) {
    res.warnings.push_back(std::to_string(frames.size() - n_usable) + " of " +
                           std::to_string(frames.size()) +
                           " frames skipped, missing: " + skipped_detail);
  }
  for (size_t r = 0; r < n_usable; ++r)
    (r < n_fit ? res.fit_frames : res.holdout_frames).push_back(samples[r].index);
  if (n_hold > 0 && n_hold < static_cast<size_t>(kNumCoefficients))
    res.warnings.push_back("only " + std::to_string(n_hold) +
                           " held-out frames: their R and R2 are rough");

  // 3. Angle centres: the circular mean of each angle over the fitted frames, rounded to 0.001° for
  // a readable file. Wrapping around it keeps a motion near ±180° continuous.
  RegressionModel& model = res.model;
  model.frame = options.frame;
  model.angle_convention = options.angles;
  for (int a = 0; a < kNumAngles; ++a) {
    double s = 0, c = 0;
    for (size_t r = 0; r < n_fit; ++r) {
      const double rad = samples[r].raw[kAngleInputs[a]] / kDegPerRad;
      s += std::sin(rad);
      c += std::cos(rad);
    }
    if (std::hypot(s, c) < 1e-6 * static_cast<double>(n_fit)) {
      model.angle_center_deg[a] = 0.0;
      res.warnings.push_back(std::string("angle ") + kInputNames[kAngleInputs[a]] +
                             " points every way equally; it has no usable centre");
    } else {
      model.angle_center_deg[a] = std::round(std::atan2(s, c) * kDegPerRad * 1000.0) / 1000.0;
    }
  }

  // 4. Cut crossings, before and after wrapping, over all usable frames in time order.
  AngleUnwrapper raw_unwrapper, wrapped_unwrapper;
  std::vector<InputVector> wrapped(n_usable);
  for (size_t r = 0; r < n_usable; ++r) {
    wrapped[r] = samples[r].raw;
    model.WrapAngles(&wrapped[r]);
    raw_unwrapper.Unwrap(AnglesOf(samples[r].raw));
    wrapped_unwrapper.Unwrap(AnglesOf(wrapped[r]));
  }
  for (int a = 0; a < kNumAngles; ++a) {
    res.cut_crossings[a] = raw_unwrapper.crossings(a);
    res.wrapped_jumps[a] = wrapped_unwrapper.crossings(a);
    const std::string name = kInputNames[kAngleInputs[a]];
    if (res.wrapped_jumps[a] > 0) {
      res.warnings.push_back("angle " + name + " spans the whole circle (" +
                             std::to_string(res.wrapped_jumps[a]) +
                             " jumps of more than 180 deg remain after centring it at " +
                             ShortestDouble(model.angle_center_deg[a]) +
                             " deg); the linear model cannot follow it: try another angle "
                             "convention or model frame");
    } else if (res.cut_crossings[a] > 0) {
      res.warnings.push_back("angle " + name + " crosses the +-180 deg cut in " +
                             std::to_string(res.cut_crossings[a]) +
                             " frames; the model wraps it around " +
                             ShortestDouble(model.angle_center_deg[a]) + " deg instead");
    }
  }

  // 5. The inputs (angles wrapped) and the 18 targets, all in the model frame.
  Eigen::MatrixXd inputs(n_fit, kNumInputs);
  Eigen::MatrixXd targets(n_fit, kNumOutputs);
  for (size_t r = 0; r < n_fit; ++r) {
    inputs.row(r) = wrapped[r].transpose();
    const LabelledMarkers& m = frames[samples[r].index];
    for (int s = 0; s < kNumOutputJoints; ++s) {
      const Eigen::Vector3d p = samples[r].model_from_world * m.pos[kOutputJoints[s] - 1];
      for (int c = 0; c < 3; ++c) targets(r, OutputRow(c, s)) = p[c];
    }
  }
  model.coefficients = SolveLeastSquares(inputs, targets, &res.warnings);

  // 6. Scores on the fitted and held-out frames.
  res.fitted = Evaluate(model, Subset(frames, res.fit_frames));
  if (!res.holdout_frames.empty())
    res.held_out = Evaluate(model, Subset(frames, res.holdout_frames));

  std::ostringstream desc;
  desc << "least-squares fit of " << n_fit << " frames, " << ModelFrameName(options.frame)
       << " frame";
  model.description = desc.str();
  YAML::Node info(YAML::NodeType::Map);
  info["method"] = "ordinary least squares, column-pivoting QR";
  info["frames_total"] = res.frames_total;
  info["frames_usable"] = res.frames_usable;
  info["frames_fit"] = static_cast<int64_t>(n_fit);
  info["frames_holdout"] = static_cast<int64_t>(n_hold);
  info["holdout_fraction"] = ShortestDouble(options.holdout);
  info["holdout_rule"] = "last frames in time order";
  info["fitted"] = EvaluationNode(res.fitted);
  if (n_hold > 0) info["held_out"] = EvaluationNode(res.held_out);
  model.fit_info = YamlTree(info);
  return res;
}

nlohmann::json EvaluationToJson(const Evaluation& e) {
  auto number = [](double v) { return std::isfinite(v) ? nlohmann::json(v) : nlohmann::json(); };
  nlohmann::json coords = nlohmann::json::array();
  for (int s = 0; s < kNumOutputJoints; ++s) {
    for (int c = 0; c < 3; ++c) {
      const CoordinateStats& st = e.stats[OutputRow(c, s)];
      coords.push_back({{"joint", kOutputJoints[s]},
                        {"name", OutputJointName(s)},
                        {"coord", std::string(1, CoordName(c))},
                        {"R", number(st.r)},
                        {"R2", number(st.r2)},
                        {"rmse_mm", number(st.rmse_mm)}});
    }
  }
  return {{"frames", e.frames}, {"skipped", e.skipped}, {"coords", coords}};
}

}  // namespace yubi
