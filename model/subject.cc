#include "model/subject.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <sstream>

#include "util/check.h"
#include "util/error.h"

namespace yubi {
namespace {

std::string Fixed(double v, int digits) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.*f", digits, v);
  return buf;
}

// Flexion RMSE of `model` over frames[index]: J2, J3, J7, J8 from the model, the rest measured.
std::array<double, kNumFlexions> FlexionRmse(const RegressionModel& model,
                                             const std::vector<LabelledMarkers>& frames,
                                             const std::vector<size_t>& index) {
  std::array<double, kNumFlexions> sq{};
  std::array<int64_t, kNumFlexions> n{};
  JointEstimate est;
  for (size_t i : index) {
    const LabelledMarkers& m = frames[i];
    model.Apply(m, &est);
    if (!est.ok) continue;
    LabelledMarkers e = m;
    for (int joint : {2, 3, 7, 8}) e.Set(joint - 1, est.joint(joint));
    for (int f = 0; f < kNumFlexions; ++f) {
      const double d = FlexionDeg(e, f) - FlexionDeg(m, f);
      if (!std::isfinite(d)) continue;
      sq[static_cast<size_t>(f)] += d * d;
      ++n[static_cast<size_t>(f)];
    }
  }
  std::array<double, kNumFlexions> out;
  for (size_t f = 0; f < out.size(); ++f)
    out[f] = n[f] > 0 ? std::sqrt(sq[f] / static_cast<double>(n[f]))
                      : std::numeric_limits<double>::quiet_NaN();
  return out;
}

// RMS over the model-frame coordinates of J2, J3, J7, J8 (the joints that test a model).
double HeldOutJointRms(const Evaluation& e) {
  double sq = 0;
  int n = 0;
  for (int joint : {2, 3, 7, 8}) {
    for (int c = 0; c < 3; ++c) {
      const double r = e.model_stats[OutputRow(c, OutputSlot(joint))].rmse_mm;
      if (!std::isfinite(r)) continue;
      sq += r * r;
      ++n;
    }
  }
  return n > 0 ? std::sqrt(sq / n) : std::numeric_limits<double>::infinity();
}

}  // namespace

std::string SubjectModelOptions::Check() const {
  std::string p = check::First(
      {check::Range("holdout", holdout, 0, 0.9), check::Range("min_seconds", min_seconds, 0, 86400),
       check::Range("min_tip_motion_mm", min_tip_motion_mm, 0, 1000),
       check::Range("exercised_mm", exercised_mm, 0, 1000),
       check::Range("good_rmse_mm", good_rmse_mm, 0, 1000), check::Range("good_r", good_r, 0, 1),
       check::Range("degree", degree, 1, kMaxDegree),
       check::Range("fallback_degree", fallback_degree, 0, kMaxDegree)});
  if (p.empty() && !std::is_sorted(segment_starts.begin(), segment_starts.end()))
    p = "segment_starts must be ascending";
  return p;
}

SubjectModelResult FitSubjectModel(const std::vector<MarkerFrame>& frames,
                                   const SubjectModelOptions& options) {
  if (const std::string p = options.Check(); !p.empty()) throw InputError("subject model: " + p);
  if (frames.empty()) throw InputError("the capture has no frames");
  std::vector<LabelledMarkers> labelled;
  labelled.reserve(frames.size());
  for (const MarkerFrame& f : frames) labelled.push_back(ToLabelled(f));

  // A marker the fit needs that the capture never has: another marker set, not occlusion.
  const std::bitset<kNumJoints> need = FitMarkers(options.frame, options.angles);
  std::bitset<kNumJoints> seen;
  for (const LabelledMarkers& m : labelled) seen |= m.valid;
  const std::bitset<kNumJoints> absent = need & ~seen;
  if (absent.any())
    throw InputError("the capture never has " + MarkerList(absent) +
                     ": a subject's model is fitted from the full nine-marker set (J1 to J9)");

  SubjectModelResult res;
  // Span, motion and per-coordinate spread over the usable frames, in the model frame.
  const FeatureOptions fo{options.frame, options.angles};
  int64_t n = 0, t_first = 0, t_last = 0;
  std::array<double, kNumOutputs> sum{}, sum2{};
  Eigen::Vector3d tip_sum[2] = {Eigen::Vector3d::Zero(), Eigen::Vector3d::Zero()};
  double tip_sum2[2] = {0, 0};
  for (size_t i = 0; i < labelled.size(); ++i) {
    const LabelledMarkers& m = labelled[i];
    if ((need & ~m.valid).any()) continue;
    Features f;
    if (!ComputeFeatures(fo, m, &f, nullptr)) continue;
    if (n == 0) t_first = frames[i].timestamp_ns;
    t_last = frames[i].timestamp_ns;
    ++n;
    for (int s = 0; s < kNumOutputJoints; ++s) {
      const Eigen::Vector3d p = f.model_from_world * m.pos[kOutputJoints[s] - 1];
      for (int c = 0; c < 3; ++c) {
        sum[OutputRow(c, s)] += p[c];
        sum2[OutputRow(c, s)] += p[c] * p[c];
      }
    }
    for (int k = 0; k < 2; ++k) {
      const Eigen::Vector3d p = f.model_from_world * m.pos[k == 0 ? 0 : 8];
      tip_sum[k] += p;
      tip_sum2[k] += p.squaredNorm();
    }
  }
  res.seconds = static_cast<double>(t_last - t_first) * 1e-9;
  if (n < 2 || res.seconds < options.min_seconds) {
    throw InputError("the capture is too short: " + std::to_string(n) + " usable frames over " +
                     Fixed(res.seconds, 2) + " s with every marker the fit needs (" +
                     MarkerList(need) + "); a range of motion needs at least " +
                     Fixed(options.min_seconds, 1) +
                     " s: move every finger joint through its range while all nine markers are "
                     "seen");
  }
  const double dn = static_cast<double>(n);
  double tip_var = 0;
  for (int k = 0; k < 2; ++k)
    tip_var += std::max(0.0, tip_sum2[k] / dn - (tip_sum[k] / dn).squaredNorm());
  res.tip_motion_mm = std::sqrt(tip_var / 2);
  if (res.tip_motion_mm < options.min_tip_motion_mm) {
    throw InputError("the capture is too still: the fingertips J1 and J9 move " +
                     Fixed(res.tip_motion_mm, 2) + " mm RMS in the " +
                     ModelFrameName(options.frame) + " frame (at least " +
                     Fixed(options.min_tip_motion_mm, 1) +
                     " mm needed); move every finger joint through its range");
  }

  FitOptions fit_options;
  fit_options.frame = options.frame;
  fit_options.angles = options.angles;
  fit_options.degree = options.degree;
  fit_options.holdout = options.holdout;
  fit_options.segment_starts = options.segment_starts;
  res.fit = Fit(labelled, fit_options);
  for (const std::string& w : res.fit.warnings) res.warnings.push_back(w);
  if (options.fallback && options.angles != AngleConvention::kNone &&
      options.angles != options.fallback_angles) {
    FitOptions fb = fit_options;
    fb.angles = options.fallback_angles;
    if (options.fallback_degree > 0) {
      fb.degree = options.fallback_degree;
      res.fallback_fit = Fit(labelled, fb);
    } else {
      // Degree 1 first: it needs the fewest frames, and stays without held-out frames to judge
      // by. A higher degree the capture cannot support (too few frames, or a rank-deficient
      // design) is skipped.
      fb.degree = 1;
      res.fallback_fit = Fit(labelled, fb);
      double best = HeldOutJointRms(res.fallback_fit.held_out);
      res.fallback_degree_rmse_mm.push_back(best);
      for (int d = 2; d <= 3 && res.fallback_fit.held_out.frames > 0; ++d) {
        fb.degree = d;
        FitResult f;
        try {
          f = Fit(labelled, fb);
        } catch (const InputError&) {
          res.fallback_degree_rmse_mm.push_back(std::numeric_limits<double>::quiet_NaN());
          continue;
        }
        const double rms = HeldOutJointRms(f.held_out);
        res.fallback_degree_rmse_mm.push_back(rms);
        if (rms < best) {
          best = rms;
          res.fallback_fit = std::move(f);
        }
      }
    }
    RegressionModel f = res.fallback_fit.model;
    f.fit_info = YamlTree();  // the main model's fit section tells how both were made
    f.description = std::string(options.fallback_angles == AngleConvention::kNone
                                    ? "positions only"
                                    : "the fingertips' positions and directions from the hand") +
                    ", for frames without J2 or J8 (and the reduced marker set): " + f.description;
    res.fit.model.fallback = std::make_shared<RegressionModel>(std::move(f));
  }

  const Evaluation& ho = res.fit.held_out.frames > 0 ? res.fit.held_out : res.fit.fitted;
  const std::vector<size_t>& scored =
      res.fit.held_out.frames > 0 ? res.fit.holdout_frames : res.fit.fit_frames;
  const std::string scored_what = res.fit.held_out.frames > 0 ? "held-out" : "fitted-frame";
  RegressionModel main_alone = res.fit.model;
  main_alone.fallback.reset();
  res.flexion_rmse_deg = FlexionRmse(main_alone, labelled, scored);
  res.fallback_flexion_rmse_deg.fill(std::numeric_limits<double>::quiet_NaN());
  if (res.fit.model.fallback)
    res.fallback_flexion_rmse_deg = FlexionRmse(*res.fit.model.fallback, labelled, scored);
  const std::bitset<kNumOutputs> defines = FrameDefinedOutputs(options.frame);
  res.good = true;
  for (int s = 0; s < kNumOutputJoints; ++s) {
    for (int c = 0; c < 3; ++c) {
      const int r = OutputRow(c, s);
      SubjectCoordinate& sc = res.coords[static_cast<size_t>(s * 3 + c)];
      sc.joint = kOutputJoints[s];
      sc.coord = CoordName(c);
      const double mean = sum[r] / dn;
      sc.sd_mm = std::sqrt(std::max(0.0, sum2[r] / dn - mean * mean));
      sc.defines_frame = defines.test(r);
      sc.exercised = sc.defines_frame || sc.sd_mm >= options.exercised_mm;
      sc.held_out = ho.model_stats[r];
      if (sc.defines_frame) continue;
      const std::string name =
          "J" + std::to_string(sc.joint) + " " + sc.coord + " (" + OutputJointName(s) + ")";
      if (!sc.exercised) {
        res.warnings.push_back(name + " was hardly exercised: it moves " + Fixed(sc.sd_mm, 2) +
                               " mm (SD) in the " + ModelFrameName(options.frame) +
                               " frame; its figures say little about motions that move it");
        continue;
      }
      const bool ok = sc.held_out.rmse_mm <= options.good_rmse_mm &&
                      (std::isnan(sc.held_out.r) || sc.held_out.r >= options.good_r);
      if (!ok) {
        res.good = false;
        res.warnings.push_back(name + ": " + scored_what + " R " + Fixed(sc.held_out.r, 3) +
                               ", RMSE " + Fixed(sc.held_out.rmse_mm, 2) +
                               " mm (bounds: R >= " + Fixed(options.good_r, 2) +
                               ", RMSE <= " + Fixed(options.good_rmse_mm, 1) + " mm)");
      }
    }
  }
  double worst = 0;
  for (const SubjectCoordinate& sc : res.coords)
    if (!sc.defines_frame && sc.exercised) worst = std::max(worst, sc.held_out.rmse_mm);
  std::ostringstream v;
  v << (res.good ? "good" : "check") << ": " << scored_what << " RMSE at most " << Fixed(worst, 2)
    << " mm per exercised joint coordinate over " << ho.frames << " frames ("
    << Fixed(res.seconds, 1) << " s captured)";
  res.verdict = v.str();
  return res;
}

}  // namespace yubi
