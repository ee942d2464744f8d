// yubi fit: fits the paper's regression model to a markers CSV and prints tables 1 and 2.
#include <bitset>
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/fit.h"
#include "model/model.h"
#include "tools/yubi/commands.h"
#include "tracking/marker_files.h"
#include "tracking/markers_csv.h"
#include "util/error.h"

namespace yubi::tools {
namespace {

struct FitArgs {
  std::string markers;
  std::string out;
  std::string frame = "world";
  std::string angles = "atan2";
  int degree = 1;
  double holdout = 0.0;
  double segment_gap = 10.0;
  bool json = false;
};

// Table 1's layout: one row per coordinate and joint, columns k1..k13 (k4..k6 and k10..k12 are the
// direction inputs of the model's convention, named in the header comment).
void PrintCoefficients(const RegressionModel& m) {
  const auto& names = InputNames(m.angle_convention);
  std::printf("# inputs:");
  for (int k = 0; k < kNumInputs; ++k) std::printf(" k%d=%s", k + 1, names[k]);
  std::printf(" k13=constant\n");
  std::printf("coord,joint");
  for (int k = 1; k <= kNumCoefficients; ++k) std::printf(",k%d", k);
  std::printf("\n");
  for (int c = 0; c < 3; ++c) {
    for (int s = 0; s < kNumOutputJoints; ++s) {
      std::printf("%c,%d", CoordName(c), kOutputJoints[s]);
      for (int k = 0; k < kNumCoefficients; ++k)
        std::printf(",%.4f", m.coefficients(OutputRow(c, s), k));
      std::printf("\n");
    }
  }
}

// Table 2's layout: joint, name, coordinate, R, R², then the RMSE and a note. In the model frame
// the outputs that the frame's definition fixes have no figures, only the note "defines the
// frame"; in the world frame the joints that define the frame are noted "frame marker".
void PrintStats(const Evaluation& e, bool model_frame) {
  const std::bitset<kNumOutputJoints> frame_markers = FrameMarkerOutputs(e.frame);
  const auto& stats = model_frame ? e.model_stats : e.stats;
  std::printf("joint,name,coord,R,R2,rmse_mm,note\n");
  for (int s = 0; s < kNumOutputJoints; ++s) {
    for (int c = 0; c < 3; ++c) {
      const int r = OutputRow(c, s);
      const CoordinateStats& st = stats[r];
      std::printf("%d,%s,%c,", kOutputJoints[s], OutputJointName(s), CoordName(c));
      if (model_frame && e.defines_frame.test(r)) {
        std::printf(",,,defines the frame\n");
        continue;
      }
      std::printf("%.3f,%.3f,%.3f,%s\n", st.r, st.r2, st.rmse_mm,
                  !model_frame && frame_markers.test(s) ? "frame marker" : "");
    }
  }
}

// Both tables 2 of one set of frames: the world frame, then (wrist, hand) the model frame.
void PrintEvaluation(const Evaluation& e, const char* which) {
  std::printf("\n# table 2: R, R2 and RMSE (mm), %s frames (%lld), world frame\n", which,
              static_cast<long long>(e.frames));
  if (FrameMarkerOutputs(e.frame).any())
    std::printf(
        "# frame marker: J4 and J5 define the hand frame, so their world-frame estimates are "
        "built on their measured positions and these rows flatter the model\n");
  PrintStats(e, false);
  if (e.frame == ModelFrame::kWorld) return;
  std::printf(
      "\n# table 2: R, R2 and RMSE (mm), %s frames (%lld), %s frame (the finger movement "
      "alone)\n",
      which, static_cast<long long>(e.frames), ModelFrameName(e.frame));
  if (e.defines_frame.any())
    std::printf(
        "# defines the frame: constant by construction (J4 on the x axis, J5 in the xy plane), "
        "nothing to score\n");
  PrintStats(e, true);
}

nlohmann::json CoefficientsJson(const RegressionModel& m) {
  nlohmann::json out = nlohmann::json::object();
  const char* keys[3] = {"a", "b", "c"};
  for (int c = 0; c < 3; ++c) {
    nlohmann::json table = nlohmann::json::object();
    for (int s = 0; s < kNumOutputJoints; ++s) {
      std::vector<double> k(kNumCoefficients);
      for (int i = 0; i < kNumCoefficients; ++i) k[i] = m.coefficients(OutputRow(c, s), i);
      table[std::to_string(kOutputJoints[s])] = k;
    }
    out[keys[c]] = table;
  }
  return out;
}

void RunFit(const FitArgs& args) {
  FitOptions options;
  if (!ParseModelFrame(args.frame, &options.frame))
    throw InputError("--frame: unknown model frame '" + args.frame +
                     "' (expected one of: " + ModelFrameNames() + ")");
  if (!ParseAngleConvention(args.angles, &options.angles))
    throw InputError("--angles: unknown angle convention '" + args.angles +
                     "' (expected one of: " + AngleConventionNames() + ")");
  if (!(args.holdout >= 0.0 && args.holdout <= 0.9))
    throw InputError("--holdout: expected a fraction in [0, 0.9], got " +
                     ShortestDouble(args.holdout));
  if (!(args.segment_gap >= 0.0 && std::isfinite(args.segment_gap)))
    throw InputError("--segment-gap: expected a number of frame periods >= 0, got " +
                     ShortestDouble(args.segment_gap));
  options.holdout = args.holdout;
  options.degree = args.degree;

  const std::vector<MarkerFrame> frames = ReadMarkersFile(args.markers);
  std::vector<LabelledMarkers> labelled;
  labelled.reserve(frames.size());
  for (const MarkerFrame& f : frames) labelled.push_back(ToLabelled(f));
  // Joined recordings: hold out the end of each one, not only of the last.
  const std::vector<size_t> starts = FindSegments(frames, args.segment_gap);
  if (starts.size() > 1) options.segment_starts.assign(starts.begin() + 1, starts.end());

  FitResult res;
  try {
    res = Fit(labelled, options);
  } catch (const InputError& e) {
    // Fit knows frames, not files: say which file the frames came from.
    throw InputError(args.markers + ": " + e.what());
  }
  RegressionModel& model = res.model;
  model.description = "fitted by yubi fit to " + args.markers + " (" + model.description + ")";
  model.fit_info.node()["markers"] = args.markers;
  model.Save(args.out);

  const bool angular = IsAngular(model.angle_convention);
  const auto& names = InputNames(model.angle_convention);
  auto first_frame = [&](const SegmentSplit& seg) { return frames[seg.begin].frame; };
  auto last_frame = [&](const SegmentSplit& seg) { return frames[seg.end - 1].frame; };
  if (args.json) {
    nlohmann::json crossings, centers;  // null without angles
    if (angular) {
      crossings = nlohmann::json::object();
      centers = nlohmann::json::object();
      for (int a = 0; a < kNumAngles; ++a) {
        const std::string name = names[kAngleInputs[a]];
        crossings[name] = {{"raw", res.cut_crossings[a]}, {"after_wrap", res.wrapped_jumps[a]}};
        centers[name] = model.angle_center_deg[a];
      }
    }
    nlohmann::json segments = nlohmann::json::array();
    for (const SegmentSplit& seg : res.segments) {
      segments.push_back({{"first_frame", first_frame(seg)},
                          {"last_frame", last_frame(seg)},
                          {"frames", seg.end - seg.begin},
                          {"usable", seg.usable},
                          {"fit", seg.fit},
                          {"holdout", seg.held_out}});
    }
    const nlohmann::json out = {
        {"schema", "yubi.fit/1"},
        {"markers", args.markers},
        {"model", args.out},
        {"frame", ModelFrameName(model.frame)},
        {"angle_convention", AngleConventionName(model.angle_convention)},
        {"inputs", std::vector<std::string>(names.begin(), names.end())},
        {"frames",
         {{"total", res.frames_total},
          {"usable", res.frames_usable},
          {"fit", res.fit_frames.size()},
          {"holdout", res.holdout_frames.size()},
          {"holdout_fraction", args.holdout},
          {"holdout_rule", "last frames of each segment"}}},
        {"segments", segments},
        {"angle_center_deg", centers},
        {"coefficients", CoefficientsJson(model)},
        {"degree", model.degree},
        {"polynomial_terms", PolynomialTermNames(model.degree)},
        {"fitted", EvaluationToJson(res.fitted)},
        {"held_out",
         res.holdout_frames.empty() ? nlohmann::json() : EvaluationToJson(res.held_out)},
        {"angle_cut_crossings", crossings},
        {"warnings", res.warnings},
    };
    std::printf("%s\n", out.dump().c_str());
    return;
  }

  for (const std::string& w : res.warnings)
    std::fprintf(stderr, "yubi fit: warning: %s\n", w.c_str());
  std::printf("# yubi fit: %s -> %s (frame %s, angles %s)\n", args.markers.c_str(),
              args.out.c_str(), ModelFrameName(model.frame),
              AngleConventionName(model.angle_convention));
  std::printf("# frames: %lld total, %lld usable, %zu fitted, %zu held out",
              static_cast<long long>(res.frames_total), static_cast<long long>(res.frames_usable),
              res.fit_frames.size(), res.holdout_frames.size());
  if (!res.holdout_frames.empty()) {
    if (res.segments.size() > 1) {
      std::printf(" (the last %g %% of each of %zu segments)", args.holdout * 100,
                  res.segments.size());
    } else {
      std::printf(" (the last %g %%)", args.holdout * 100);
    }
  }
  std::printf("\n");
  if (res.segments.size() > 1) {
    for (size_t s = 0; s < res.segments.size(); ++s) {
      const SegmentSplit& seg = res.segments[s];
      std::printf("# segment %zu: frames %lld to %lld, %lld usable, %lld fitted, %lld held out\n",
                  s + 1, static_cast<long long>(first_frame(seg)),
                  static_cast<long long>(last_frame(seg)), static_cast<long long>(seg.usable),
                  static_cast<long long>(seg.fit), static_cast<long long>(seg.held_out));
    }
  }
  std::printf("\n# table 1: partial regression coefficients (x uses a, y b, z c)\n");
  PrintCoefficients(model);
  if (model.degree > 1)
    std::printf("# and %d polynomial terms of degree 2 to %d (in %s)\n",
                NumPolynomialTerms(model.degree), model.degree, args.out.c_str());
  PrintEvaluation(res.fitted, "fitted");
  if (!res.holdout_frames.empty()) PrintEvaluation(res.held_out, "held-out");
}

}  // namespace

void AddFitCommand(CLI::App& app) {
  auto args = std::make_shared<FitArgs>();
  CLI::App* cmd = app.add_subcommand(
      "fit",
      "Fit the regression model (paper eq. 1-3) to a markers CSV, write the model YAML and print "
      "the "
      "coefficients (table 1 layout) and R / R2 per joint coordinate (table 2 layout)");
  cmd->add_option("--markers", args->markers,
                  "markers file: yubi's CSV (yubi track output), .c3d, .trc or .tsv")
      ->required();
  cmd->add_option("--out", args->out, "model YAML to write")->required();
  cmd->add_option("--frame", args->frame, "model frame: world | wrist | hand")
      ->capture_default_str();
  cmd->add_option("--holdout", args->holdout,
                  "fraction of the usable frames kept out of the fit and scored separately, 0 to "
                  "0.9: the last ones in time of each segment (see --segment-gap)")
      ->capture_default_str();
  cmd->add_option("--segment-gap", args->segment_gap,
                  "a frame-number reset, or a gap in frame numbers or timestamps of more than this "
                  "many frame periods, starts a new segment (joined recordings) for --holdout; 0: "
                  "the file is one segment")
      ->capture_default_str();
  cmd->add_option("--angles", args->angles,
                  "fingertip direction inputs: atan2 (the paper's plane angles) | atan2_swapped | "
                  "unit_vector (the unit distal direction's dx, dy, dz: no cut, no singularity) | "
                  "none (the tip positions alone, for a marker set without J2 and J8)")
      ->capture_default_str();
  cmd->add_option("--degree", args->degree,
                  "1: the paper's linear model; 2 to 4: also the products of each fingertip's "
                  "position coordinates up to that degree (a curved map, for the tip positions "
                  "without the distal directions)")
      ->check(CLI::Range(1, kMaxDegree))
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "print one JSON object instead of the tables");
  cmd->callback([args] { RunFit(*args); });
}

}  // namespace yubi::tools
