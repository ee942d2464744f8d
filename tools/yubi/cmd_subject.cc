// yubi calibrate subject: one person's segment lengths and regression model from a range-of-motion
// capture of the full nine-marker set.
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "model/fit.h"
#include "model/subject.h"
#include "server/config.h"
#include "tools/yubi/commands.h"
#include "tracking/labeler.h"
#include "tracking/marker_set.h"
#include "tracking/reconstruction.h"
#include "tracking/subject_calibration.h"
#include "tracking/workspace.h"

namespace yubi::tools {
namespace {

struct SubjectArgs {
  std::string recording;
  std::string markers;
  std::string out;
  std::string model_out;
  std::string config = YUBI_DEFAULT_CONFIG;
  std::string marker_set;
  std::string name;
  std::string rig;
  std::string reduced_set;
  std::string reduced_out;
  double workspace_radius = 8.0;
  std::string frame = "hand";
  std::string angles = "unit_vector";
  double holdout = 0.3;
  bool from_blobs = false;
  bool from_regions = false;
  bool no_fallback = false;
  int degree = 1;
  int fallback_degree = 0;
  bool allow_incomplete = false;
};

// The model file beside the subject file: s07.yaml → s07.model.yaml.
std::string DefaultModelPath(const std::string& subject_path) {
  std::filesystem::path p(subject_path);
  return (p.parent_path() / (p.stem().string() + ".model.yaml")).string();
}

// The markers a subject's model is fitted from: the paper's nine.
void RequireFullSet(const MarkerSet& set, const std::string& path) {
  std::string missing;
  for (int j = 0; j < kNumJoints; ++j)
    if (set.Find(JointLabel(j)) < 0)
      missing += (missing.empty() ? "" : ", ") + std::string(JointLabel(j));
  if (!missing.empty())
    throw InputError(path + ": marker set '" + set.name + "' has no " + missing +
                     ": a subject is calibrated with the full nine-marker set (J1 to J9)");
}

void PrintTable2(const SubjectModelResult& r) {
  const Evaluation& ho = r.fit.held_out.frames > 0 ? r.fit.held_out : r.fit.fitted;
  std::printf(
      "\n# table 2: %s frames (%lld), %s frame: R, R2, RMSE (mm), SD of the "
      "measured coordinate (mm)\n",
      r.fit.held_out.frames > 0 ? "held-out" : "fitted (none held out)",
      static_cast<long long>(ho.frames), ModelFrameName(r.fit.model.frame));
  std::printf("joint,name,coord,R,R2,rmse_mm,sd_mm,note\n");
  for (const SubjectCoordinate& c : r.coords) {
    const int slot = OutputSlot(c.joint);
    std::printf("%d,%s,%c,", c.joint, OutputJointName(slot), c.coord);
    if (c.defines_frame) {
      std::printf(",,,%.2f,defines the frame\n", c.sd_mm);
      continue;
    }
    std::printf("%.3f,%.3f,%.3f,%.2f,%s\n", c.held_out.r, c.held_out.r2, c.held_out.rmse_mm,
                c.sd_mm, c.exercised ? "" : "hardly exercised");
  }
  const bool fallback = r.fit.model.fallback != nullptr && r.fallback_fit.held_out.frames > 0;
  if (fallback) {
    // What the reduced marker set streams: the fallback alone, on the same held-out frames.
    const Evaluation& fb = r.fallback_fit.held_out;
    if (!r.fallback_degree_rmse_mm.empty()) {
      std::printf(
          "\n# the fallback's degree, chosen on the held-out frames: RMS (mm) of J2, J3, "
          "J7, J8 at degree");
      for (size_t d = 0; d < r.fallback_degree_rmse_mm.size(); ++d) {
        if (std::isnan(r.fallback_degree_rmse_mm[d])) {
          std::printf("%s %zu: not fitted (the capture cannot support it)", d ? "," : "", d + 1);
        } else {
          std::printf("%s %zu: %.3f", d ? "," : "", d + 1, r.fallback_degree_rmse_mm[d]);
        }
      }
      std::printf("\n");
    }
    std::printf(
        "\n# the fallback (the reduced set's model, degree %d), held-out frames (%lld), %s "
        "frame: RMSE (mm)\njoint,name,x,y,z\n",
        r.fit.model.fallback->degree, static_cast<long long>(fb.frames),
        ModelFrameName(r.fit.model.frame));
    for (int s = 0; s < kNumOutputJoints; ++s) {
      std::printf("%d,%s", kOutputJoints[s], OutputJointName(s));
      for (int c = 0; c < 3; ++c) {
        const int row = OutputRow(c, s);
        if (fb.defines_frame.test(row)) {
          std::printf(",");
        } else {
          std::printf(",%.3f", fb.model_stats[row].rmse_mm);
        }
      }
      std::printf("\n");
    }
  }
  std::printf("\n# flexion RMSE (deg), %s frames, J2 J3 J7 J8 from the model\nmodel",
              r.fit.held_out.frames > 0 ? "held-out" : "fitted");
  for (int f = 0; f < kNumFlexions; ++f) std::printf(",%s", FlexionName(f));
  std::printf("\nmain");
  for (double v : r.flexion_rmse_deg) std::printf(",%.2f", v);
  if (fallback) {
    std::printf("\nfallback");
    for (double v : r.fallback_flexion_rmse_deg) std::printf(",%.2f", v);
  }
  std::printf("\n");
}

void RunSubject(const SubjectArgs& a) {
  if (a.recording.empty() == a.markers.empty())
    throw InputError("calibrate subject: give the capture as --recording DIR or --markers F.csv");
  SubjectModelOptions so;
  if (!ParseModelFrame(a.frame, &so.frame))
    throw InputError("--frame: unknown model frame '" + a.frame +
                     "' (expected one of: " + ModelFrameNames() + ")");
  if (!ParseAngleConvention(a.angles, &so.angles))
    throw InputError("--angles: unknown angle convention '" + a.angles +
                     "' (expected one of: " + AngleConventionNames() + ")");
  if (!(a.holdout > 0.0 && a.holdout <= 0.9))
    throw InputError("--holdout: expected a fraction in (0, 0.9], got " +
                     ShortestDouble(a.holdout));
  so.holdout = a.holdout;
  so.fallback = !a.no_fallback;
  so.degree = a.degree;
  so.fallback_degree = a.fallback_degree;

  const Config config = Config::Load(a.config);
  const std::string set_path = a.marker_set.empty() ? config.marker_set_path : a.marker_set;
  if (set_path.empty())
    throw InputError("calibrate subject: give the nominal marker set (--marker-set)");
  const MarkerSet nominal = MarkerSet::Load(set_path);
  RequireFullSet(nominal, set_path);
  const std::string capture = a.recording.empty() ? a.markers : a.recording;

  // The capture as unlabelled points per frame (for the lengths) and, once the subject's set is
  // known, as labelled markers (for the model).
  std::vector<std::vector<Point3D>> frames;
  std::vector<int64_t> frame_numbers, timestamps;
  std::vector<MarkerFrame> csv_frames;
  if (!a.recording.empty()) {
    RecordingReader::Options open_options;
    open_options.allow_incomplete = a.allow_incomplete;
    const RecordingReader rec = RecordingReader::Open(a.recording, open_options);
    const Rig rig = RigForRecording(rec, a.rig);
    Reconstructor reconstructor(rig, config.reconstruction);
    std::vector<Point3D> points;
    RecordingObservationOptions oo;
    oo.source = ReplaySource(rec, a.from_blobs, a.from_regions);
    oo.detector = config.detection;
    oo.progress = "calibrate subject";
    ForEachRecordingFrameSet(
        rec, rig, oo,
        [&](int64_t f, int64_t ts, const std::vector<const std::vector<Observation>*>& obs) {
          reconstructor.Reconstruct(obs, &points);
          frames.push_back(points);
          frame_numbers.push_back(f);
          timestamps.push_back(ts);
        });
  } else {
    csv_frames = ReadMarkersCsv(a.markers);
    for (const MarkerFrame& f : csv_frames) {
      std::vector<Point3D> points;
      for (const MarkerPoint& p : f.points) {
        if (p.filled) continue;
        Point3D q;
        q.position = p.position;
        points.push_back(q);
      }
      frames.push_back(std::move(points));
      frame_numbers.push_back(f.frame);
      timestamps.push_back(f.timestamp_ns);
    }
    // The file's labels must be the marker set's: a capture of another set cannot be fitted.
    std::bitset<kNumJoints> seen;
    for (const MarkerFrame& f : csv_frames) seen |= ToLabelled(f).valid;
    if (!seen.all()) {
      std::bitset<kNumJoints> absent = ~seen;
      throw InputError(a.markers + ": the capture never has " + MarkerList(absent) +
                       ": a subject is calibrated from the full nine-marker set (J1 to J9)");
    }
  }
  if (frames.empty()) throw InputError(capture + ": the capture has no frames");

  SubjectCalibrationOptions o;
  o.subject_name = a.name;
  SubjectCalibrationReport report;
  const MarkerSet subject = CalibrateSubject(frames, nominal, o, &report);

  // Labelled markers: a recording is labelled with the subject's own lengths; a markers CSV is
  // already labelled.
  std::vector<MarkerFrame> labelled;
  if (!a.recording.empty()) {
    MarkerTracker tracker(subject);
    LabelledFrame lf;
    labelled.reserve(frames.size());
    for (size_t i = 0; i < frames.size(); ++i) {
      tracker.Update(frame_numbers[i], frames[i], &lf);
      MarkerFrame mf;
      mf.frame = frame_numbers[i];
      mf.timestamp_ns = timestamps[i];
      for (size_t k = 0; k < frames[i].size(); ++k) {
        const int label = lf.point_labels[k];
        if (label < 0) continue;
        MarkerPoint p;
        p.label = subject.markers[static_cast<size_t>(label)].label;
        p.position = frames[i][k].position;
        mf.points.push_back(p);
      }
      labelled.push_back(std::move(mf));
    }
  } else {
    labelled = std::move(csv_frames);
  }
  const std::vector<size_t> starts = FindSegments(labelled);
  if (starts.size() > 1) so.segment_starts.assign(starts.begin() + 1, starts.end());
  SubjectModelResult r;
  try {
    r = FitSubjectModel(labelled, so);
  } catch (const InputError& e) {
    throw InputError(capture + ": " + e.what());
  }

  // The subject's reduced set: the nominal one with where each fingertip can be, seen from the
  // back of the hand, as this capture shows it.
  MarkerSet reduced;
  if (!a.reduced_out.empty()) {
    try {
      reduced =
          WithLearntWorkspaces(MarkerSet::Load(a.reduced_set), labelled, 3.0, a.workspace_radius);
    } catch (const InputError& e) {
      throw InputError(capture + " with " + a.reduced_set + ": " + e.what());
    }
    reduced.has_subject = true;
    reduced.subject = subject.subject;
  }

  const std::string model_path = a.model_out.empty() ? DefaultModelPath(a.out) : a.model_out;
  RegressionModel& model = r.fit.model;
  model.description = "subject " + (a.name.empty() ? std::string("(unnamed)") : a.name) +
                      ", fitted by yubi calibrate subject to " + capture + " (" +
                      model.description + ")";
  model.fit_info.node()["capture"] = capture;
  model.fit_info.node()["marker_set"] = nominal.name;
  model.fit_info.node()["verdict"] = r.verdict;
  subject.Save(a.out);
  model.Save(model_path);
  if (!a.reduced_out.empty()) reduced.Save(a.reduced_out);

  std::printf("subject %s: %lld of %lld frames used, size %.3f of the nominal hand\n",
              a.name.empty() ? "(unnamed)" : a.name.c_str(),
              static_cast<long long>(report.frames_used), static_cast<long long>(report.frames),
              report.scale);
  std::printf("segment,samples,learnt,median_mm,sd_mm,min_seen_mm,max_seen_mm\n");
  for (const auto& s : report.segments)
    std::printf("%s-%s,%lld,%s,%.2f,%.2f,%.2f,%.2f\n", s.from.c_str(), s.to.c_str(),
                static_cast<long long>(s.samples), s.learnt ? "yes" : "no (nominal kept)",
                s.median_mm, s.sd_mm, s.min_seen_mm, s.max_seen_mm);
  std::printf(
      "\n# model: %s frame, %s inputs, %lld usable frames (%.1f s), %zu fitted, %zu held "
      "out%s\n",
      ModelFrameName(model.frame), AngleConventionName(model.angle_convention),
      static_cast<long long>(r.fit.frames_usable), r.seconds, r.fit.fit_frames.size(),
      r.fit.holdout_frames.size(),
      model.fallback ? "; a fallback for frames without J2 or J8 (and the reduced set): "
                       "fingertip positions and directions from the hand"
                     : "");
  PrintTable2(r);
  for (const std::string& w : r.warnings)
    std::fprintf(stderr, "yubi calibrate subject: warning: %s\n", w.c_str());
  std::printf("\nverdict: %s\n", r.verdict.c_str());
  std::printf("wrote %s (segment lengths) and %s (model)\n", a.out.c_str(), model_path.c_str());
  if (!a.reduced_out.empty()) {
    std::printf("wrote %s (reduced set '%s'; workspaces:", a.reduced_out.c_str(),
                reduced.name.c_str());
    for (const MarkerSet::Workspace& w : reduced.workspaces)
      std::printf(" %s %zu points,", reduced.label(w.marker).c_str(), w.points.size());
    std::printf(" radius %.1f mm)\n", a.workspace_radius);
  }
}

}  // namespace

void AddCalibrateSubjectCommand(CLI::App* calibrate) {
  auto args = std::make_shared<SubjectArgs>();
  CLI::App* cmd = calibrate->add_subcommand(
      "subject",
      "Learn one person's segment lengths and regression model from a range-of-motion capture of "
      "the full nine-marker set");
  auto* rec = cmd->add_option("--recording", args->recording,
                              "Recording of the subject moving every finger joint");
  auto* csv = cmd->add_option("--markers", args->markers,
                              "Or: a labelled markers CSV of such a capture (yubi track output)")
                  ->check(CLI::ExistingFile);
  rec->excludes(csv);
  cmd->add_option("--out", args->out, "Marker set file to write for this subject (its lengths)")
      ->required();
  cmd->add_option("--model-out", args->model_out,
                  "Model file to write (default: beside --out, NAME.model.yaml)");
  cmd->add_option("--config", args->config,
                  "Session config (detection, reconstruction, marker set)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--marker-set", args->marker_set, "Nominal marker set (default: the config's)")
      ->check(CLI::ExistingFile);
  auto* reduced_set = cmd->add_option("--reduced-set", args->reduced_set,
                                      "A reduced marker set (fingertips and the back of the hand) "
                                      "to write for this subject too, with --reduced-out")
                          ->check(CLI::ExistingFile);
  auto* reduced_out =
      cmd->add_option("--reduced-out", args->reduced_out,
                      "Write the reduced set with where this subject's fingertips can be, seen "
                      "from the back of the hand (its workspaces)");
  reduced_out->needs(reduced_set);
  reduced_set->needs(reduced_out);
  cmd->add_option("--workspace-radius", args->workspace_radius,
                  "How far (mm) from where a fingertip was seen the labeller still gives its label")
      ->check(CLI::Range(0.1, 100.0))
      ->capture_default_str();
  cmd->add_option("--name", args->name, "The subject's name or id, kept in the files");
  cmd->add_option("--rig", args->rig, "Rig (default: the recording's)")->check(CLI::ExistingFile);
  cmd->add_option("--frame", args->frame, "Model frame: hand | wrist | world")
      ->capture_default_str();
  cmd->add_option("--angles", args->angles,
                  "Fingertip direction inputs: unit_vector | atan2 | atan2_swapped | none")
      ->capture_default_str();
  cmd->add_option("--holdout", args->holdout,
                  "Fraction of each segment's last frames kept out of the fit and scored")
      ->capture_default_str();
  cmd->add_option("--degree", args->degree,
                  "The main model's degree: 1, the paper's linear model, to 4 (yubi fit --degree)")
      ->check(CLI::Range(1, kMaxDegree))
      ->capture_default_str();
  cmd->add_option("--fallback-degree", args->fallback_degree,
                  "The fallback's degree, 1 to 4: its fingertip positions place the finger's links "
                  "along a curve; 0: the degree 1 to 3 that does best on the held-out frames")
      ->check(CLI::Range(0, kMaxDegree))
      ->capture_default_str();
  cmd->add_flag("--no-fallback", args->no_fallback,
                "Do not fit the fallback (fingertip positions and directions from the hand, used "
                "while J2 or J8 is hidden and for the reduced marker set)");
  auto* blobs = cmd->add_flag("--from-blobs", args->from_blobs,
                              "Use the recorded 2-D observations, not the video");
  cmd->add_flag("--from-regions", args->from_regions,
                "Detect on the recorded marker regions (the config's detection), not the video")
      ->excludes(blobs);
  cmd->add_flag("--allow-incomplete", args->allow_incomplete,
                "Read a recording whose writer did not finish (a crash): what it holds");
  cmd->callback([args] { RunSubject(*args); });
}

}  // namespace yubi::tools
