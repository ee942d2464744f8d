// yubi track: an offline, deterministic run of the pipeline over a recording.
// yubi eval: scores a markers file against the recording's ground truth.
#include <cstdio>
#include <filesystem>
#include <memory>

#include "capture/recording.h"
#include "model/joints.h"
#include "model/model.h"
#include "server/config.h"
#include "tools/yubi/commands.h"
#include "tracking/c3d_writer.h"
#include "tracking/evaluation.h"
#include "tracking/frame_tracker.h"
#include "tracking/marker_files.h"
#include "tracking/recording_observations.h"

namespace yubi::tools {
namespace {

struct TrackArgs {
  std::string recording;
  std::string out;
  std::string rig;
  std::string config;
  bool from_blobs = false;
  bool from_regions = false;
  int threads = 2;
  bool allow_incomplete = false;
};

void RunTrack(const TrackArgs& a) {
  RecordingReader::Options ro;
  ro.allow_incomplete = a.allow_incomplete;
  const RecordingReader rec = RecordingReader::Open(a.recording, ro);
  const SessionInfo& info = rec.info();
  BlobDetectorOptions det_opt;
  FrameTrackerOptions ft;
  std::unique_ptr<RegressionModel> model;  // fills hidden joint markers, as the live service does
  if (!a.config.empty()) {
    const Config c = Config::Load(a.config);
    det_opt = c.detection;
    ft.reconstruction = c.reconstruction;
    ft.marker_set_path = c.marker_set_path;
    if (!c.model_path.empty() && !c.marker_set_path.empty())
      model = std::make_unique<RegressionModel>(RegressionModel::Load(c.model_path));
  }
  const Rig rig = RigForRecording(rec, a.rig);
  const std::string ext = std::filesystem::path(a.out).extension().string();
  if (ext != ".csv" && ext != ".c3d")
    throw InputError(a.out + ": the output must be a .csv (markers) or .c3d file");
  FrameTracker tracker(rig, ft);
  std::unique_ptr<MarkersCsvWriter> csv;
  if (ext == ".csv") csv = std::make_unique<MarkersCsvWriter>(a.out);
  std::vector<MarkerFrame> frames_out;
  MarkerFrame mf;
  HandJoints hand;
  RecordingObservationOptions oo;
  oo.source = ReplaySource(rec, a.from_blobs, a.from_regions);
  oo.detector = det_opt;
  oo.threads = a.threads;
  oo.progress = "track";
  ForEachRecordingFrameSet(
      rec, rig, oo,
      [&](int64_t f, int64_t ts, const std::vector<const std::vector<Observation>*>& ptrs) {
        tracker.Process(f, ts, ptrs, &mf);
        if (model) EstimateHandJoints(model.get(), &mf, &hand);
        if (csv) {
          csv->Write(mf);
        } else {
          frames_out.push_back(mf);
        }
      });
  if (csv) {
    csv->Close();
  } else {
    C3dWriteOptions o;
    o.frame_rate = info.fps;
    // A trajectory per label of the marker set, described "label (name)"; without a set (points
    // unlabelled), the paper's nine.
    if (!ft.marker_set_path.empty()) {
      for (const MarkerSet::Marker& m : MarkerSet::Load(ft.marker_set_path).markers) {
        o.labels.push_back(m.label);
        o.descriptions.push_back(m.name.empty() ? m.label : m.label + " (" + m.name + ")");
      }
    } else {
      for (int i = 0; i < kNumJoints; ++i) {
        o.labels.push_back(JointLabel(i));
        o.descriptions.push_back(JointDescription(i));
      }
    }
    std::vector<std::vector<C3dPoint>> data;
    // Filled points (the model's) are kept, with the residual of a point not measured.
    for (const MarkerFrame& m : frames_out) data.push_back(MarkerPointsForC3d(m, o.labels));
    WriteC3d(a.out, o, data);
  }
  std::printf("wrote %s: %lld frames%s\n", a.out.c_str(), static_cast<long long>(rec.frame_count()),
              tracker.labelling() ? "" : " (points unlabelled: no marker set given)");
}

struct EvalArgs {
  std::string recording;
  std::string markers;
  bool json = false;
  double match_mm = 5;
  bool allow_incomplete = false;
};

void RunEval(const EvalArgs& a) {
  RecordingReader::Options ro;
  ro.check_videos = false;
  ro.allow_incomplete = a.allow_incomplete;
  const RecordingReader rec = RecordingReader::Open(a.recording, ro);
  if (!rec.has_truth())
    throw InputError(a.recording + ": the recording has no ground_truth.csv to score against");
  const auto truth = rec.ReadTruth();
  const std::vector<MarkerFrame> frames = ReadMarkersFile(a.markers);
  std::vector<std::vector<TrackedPoint>> points(truth.size());
  for (const MarkerFrame& f : frames) {
    if (f.frame < 0 || static_cast<size_t>(f.frame) >= points.size())
      throw InputError(a.markers + ": frame " + std::to_string(f.frame) +
                       " is not a frame of the recording (0.." + std::to_string(truth.size() - 1) +
                       ")");
    for (const MarkerPoint& p : f.points)
      points[f.frame].push_back({p.label, p.position, p.cameras, p.filled});
  }
  EvaluationOptions eo;
  eo.match_mm = a.match_mm;
  const MarkerEvaluation e = EvaluateMarkers(points, truth, eo);
  std::printf("%s\n", a.json ? e.ToJson().c_str() : e.ToText().c_str());
}

}  // namespace

void AddTrackCommand(CLI::App& app) {
  auto args = std::make_shared<TrackArgs>();
  CLI::App* cmd =
      app.add_subcommand("track", "Run detection, reconstruction and labelling over a recording");
  cmd->add_option("--recording", args->recording, "Recording folder")->required();
  cmd->add_option("--out", args->out, "Markers CSV (.csv) or C3D (.c3d) to write")->required();
  cmd->add_option("--rig", args->rig, "Rig file (default: the recording's)")
      ->check(CLI::ExistingFile);
  cmd->add_option("--config", args->config,
                  "Session config for detection, reconstruction and marker set")
      ->check(CLI::ExistingFile)
      ->default_val(std::string(YUBI_DEFAULT_CONFIG));
  auto* blobs = cmd->add_flag("--from-blobs", args->from_blobs,
                              "Use the recorded 2-D observations, not the video");
  cmd->add_flag("--from-regions", args->from_regions,
                "Detect on the recorded marker regions (the config's detection), not the video")
      ->excludes(blobs);
  cmd->add_option("--threads", args->threads, "Decoding and detection threads")
      ->check(CLI::Range(1, 64));
  cmd->add_flag("--allow-incomplete", args->allow_incomplete,
                "Read a recording whose writer did not finish (a crash): what it holds");
  cmd->callback([args] { RunTrack(*args); });
}

void AddEvalCommand(CLI::App& app) {
  auto args = std::make_shared<EvalArgs>();
  CLI::App* cmd = app.add_subcommand("eval", "Score markers against a recording's ground truth");
  cmd->add_option("--recording", args->recording, "Recording folder with ground_truth.csv")
      ->required();
  cmd->add_option("--markers", args->markers,
                  "Markers file (yubi track's .csv or .c3d; .trc, .tsv)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_flag("--json", args->json, "Print JSON");
  cmd->add_flag("--allow-incomplete", args->allow_incomplete,
                "Read a recording whose writer did not finish (a crash): what it holds");
  cmd->add_option("--match-mm", args->match_mm,
                  "A point this close to a true marker is that marker")
      ->check(CLI::Range(0.01, 1000.0));
  cmd->callback([args] { RunEval(*args); });
}

}  // namespace yubi::tools
