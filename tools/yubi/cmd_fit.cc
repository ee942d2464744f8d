// yubi fit: fits the paper's regression model to a markers CSV and prints tables 1 and 2.
#include <cmath>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "model/fit.h"
#include "model/model.h"
#include "tools/yubi/commands.h"
#include "tracking/markers_csv.h"
#include "util/error.h"

namespace yubi::tools {
namespace {

struct FitArgs {
  std::string markers;
  std::string out;
  std::string frame = "world";
  std::string angles = "atan2";
  double holdout = 0.0;
  bool json = false;
};

// Table 1's layout: one row per coordinate and joint, columns k1..k13.
void PrintCoefficients(const RegressionModel& m) {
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

// Table 2's layout: joint, name, coordinate, R, R².
void PrintStats(const Evaluation& e) {
  std::printf("joint,name,coord,R,R2\n");
  for (int s = 0; s < kNumOutputJoints; ++s) {
    for (int c = 0; c < 3; ++c) {
      const CoordinateStats& st = e.stats[OutputRow(c, s)];
      std::printf("%d,%s,%c,%.3f,%.3f\n", kOutputJoints[s], OutputJointName(s), CoordName(c), st.r,
                  st.r2);
    }
  }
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
  options.holdout = args.holdout;

  const std::vector<MarkerFrame> frames = ReadMarkersCsv(args.markers);
  std::vector<LabelledMarkers> labelled;
  labelled.reserve(frames.size());
  for (const MarkerFrame& f : frames) labelled.push_back(ToLabelled(f));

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

  if (args.json) {
    nlohmann::json crossings = nlohmann::json::object();
    nlohmann::json centers = nlohmann::json::object();
    for (int a = 0; a < kNumAngles; ++a) {
      const std::string name = kInputNames[kAngleInputs[a]];
      crossings[name] = {{"raw", res.cut_crossings[a]}, {"after_wrap", res.wrapped_jumps[a]}};
      centers[name] = model.angle_center_deg[a];
    }
    const nlohmann::json out = {
        {"schema", "yubi.fit/1"},
        {"markers", args.markers},
        {"model", args.out},
        {"frame", ModelFrameName(model.frame)},
        {"angle_convention", AngleConventionName(model.angle_convention)},
        {"frames",
         {{"total", res.frames_total},
          {"usable", res.frames_usable},
          {"fit", res.fit_frames.size()},
          {"holdout", res.holdout_frames.size()},
          {"holdout_fraction", args.holdout}}},
        {"angle_center_deg", centers},
        {"coefficients", CoefficientsJson(model)},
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
  if (!res.holdout_frames.empty()) std::printf(" (the last %g %%)", args.holdout * 100);
  std::printf("\n\n# table 1: partial regression coefficients (x uses a, y b, z c)\n");
  PrintCoefficients(model);
  std::printf("\n# table 2: R and R2, fitted frames (%lld)\n",
              static_cast<long long>(res.fitted.frames));
  PrintStats(res.fitted);
  if (!res.holdout_frames.empty()) {
    std::printf("\n# table 2: R and R2, held-out frames (%lld)\n",
                static_cast<long long>(res.held_out.frames));
    PrintStats(res.held_out);
  }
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
                  "markers CSV (frame,timestamp_ns,label,x,y,z,...; yubi track output)")
      ->required();
  cmd->add_option("--out", args->out, "model YAML to write")->required();
  cmd->add_option("--frame", args->frame, "model frame: world | wrist | hand")
      ->capture_default_str();
  cmd->add_option("--holdout", args->holdout,
                  "fraction of the usable frames (the last ones in time) kept out of the fit and "
                  "scored separately, 0 to 0.9")
      ->capture_default_str();
  cmd->add_option("--angles", args->angles, "fingertip angle convention: atan2 | atan2_swapped")
      ->capture_default_str();
  cmd->add_flag("--json", args->json, "print one JSON object instead of the tables");
  cmd->callback([args] { RunFit(*args); });
}

}  // namespace yubi::tools
