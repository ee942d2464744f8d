// yubi calibrate intrinsics | wand | ground: calibration, each writing a rig file and printing a
// quality report; `yubi calibrate subject` (cmd_subject.cc) is registered here too.
#include <algorithm>
#include <cctype>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/videoio.hpp>

#include "calibration/ground.h"
#include "calibration/intrinsics.h"
#include "calibration/wand.h"
#include "server/config.h"
#include "tools/yubi/commands.h"
#include "tracking/calibration_input.h"
#include "util/error.h"
#include "util/progress.h"

namespace yubi::tools {
namespace {

namespace fs = std::filesystem;

std::vector<double> ParseNumbers(const std::string& text, const std::string& option) {
  std::vector<double> out;
  std::string item;
  std::stringstream ss(text);
  while (std::getline(ss, item, ',')) {
    try {
      size_t used = 0;
      out.push_back(std::stod(item, &used));
      if (used != item.size()) throw std::invalid_argument(item);
    } catch (const std::exception&) {
      throw InputError(option + ": '" + item + "' is not a number");
    }
  }
  return out;
}

ObservationSource ParseSource(const std::string& s) {
  if (s == "blobs") return ObservationSource::kBlobs;
  if (s == "video") return ObservationSource::kVideo;
  if (s == "truth") return ObservationSource::kTruth;
  if (s == "regions") return ObservationSource::kRegions;
  return ObservationSource::kAuto;
}

// A bad verdict writes no rig: the caller sees the reasons and a non-zero exit.
[[noreturn]] void FailNoRig(const std::string& what, const std::string& out) {
  throw std::runtime_error(what + " calibration is bad (reasons above); " + out + " not written");
}

// ---------------------------------------------------------------------------------------------
// intrinsics

struct IntrinsicsArgs {
  std::string video;
  std::string images;
  std::string board = "9x6";
  double square = 0;
  bool charuco = false;
  double marker = 0;
  std::string dictionary = "DICT_5X5_100";
  std::string camera;
  std::string rig;
  std::string out;
  int every = 5;
  double max_edge_width = 4.0;
  bool sb = false;
};

void RunIntrinsics(const IntrinsicsArgs& a) {
  if (a.video.empty() == a.images.empty())
    throw InputError("calibrate intrinsics: give exactly one of --video and --images");
  BoardSpec board;
  board.kind = a.charuco ? BoardSpec::Kind::kCharuco : BoardSpec::Kind::kCheckerboard;
  const size_t x = a.board.find_first_of("xX");
  try {
    if (x == std::string::npos) throw std::invalid_argument(a.board);
    board.cols = std::stoi(a.board.substr(0, x));
    board.rows = std::stoi(a.board.substr(x + 1));
  } catch (const std::exception&) {
    throw InputError("--board: expected WxH (e.g. 9x6), got '" + a.board + "'");
  }
  board.square_mm = a.square;
  board.marker_mm = a.marker;
  board.dictionary = a.dictionary;
  const std::string problem = board.Check();
  if (!problem.empty()) throw InputError("--board: " + problem);
  IntrinsicsOptions options;
  options.max_edge_width_px = a.max_edge_width;
  options.use_sb = a.sb;
  IntrinsicsCalibrator cal(board, options);

  int images = 0;
  auto add = [&](const cv::Mat& grey, const std::string& name) {
    ++images;
    cal.AddImage(grey.data, grey.cols, grey.rows, static_cast<int>(grey.step), name);
  };
  if (!a.images.empty()) {
    if (!fs::is_directory(a.images)) throw InputError(a.images + ": not a folder");
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(a.images)) {
      std::string ext = e.path().extension().string();
      std::transform(ext.begin(), ext.end(), ext.begin(), ::tolower);
      if (ext == ".png" || ext == ".jpg" || ext == ".jpeg" || ext == ".bmp" || ext == ".tif" ||
          ext == ".tiff" || ext == ".pgm")
        files.push_back(e.path());
    }
    std::sort(files.begin(), files.end());
    if (files.empty()) throw InputError(a.images + ": no images (.png, .jpg, .bmp, .tif, .pgm)");
    Progress progress("intrinsics", static_cast<int64_t>(files.size()));
    for (size_t i = 0; i < files.size(); ++i) {
      const cv::Mat grey = cv::imread(files[i].string(), cv::IMREAD_GRAYSCALE);
      if (grey.empty()) throw InputError(files[i].string() + ": cannot be read as an image");
      add(grey, files[i].filename().string());
      progress.Update(static_cast<int64_t>(i + 1));
    }
    progress.Finish();
  } else {
    cv::VideoCapture cap(a.video);
    if (!cap.isOpened()) throw InputError(a.video + ": cannot be opened as a video");
    const auto total = static_cast<int64_t>(cap.get(cv::CAP_PROP_FRAME_COUNT));
    Progress progress("intrinsics", std::max<int64_t>(1, total));
    cv::Mat frame, grey;
    for (int64_t k = 0; cap.read(frame); ++k) {
      progress.Update(k + 1);
      if (k % a.every != 0) continue;
      if (frame.channels() == 1) {
        grey = frame;
      } else {
        cv::cvtColor(frame, grey, cv::COLOR_BGR2GRAY);
      }
      add(grey, "frame " + std::to_string(k));
    }
    progress.Finish();
  }
  const IntrinsicsResult r = cal.Calibrate(a.camera);
  std::printf("%d images: %d accepted, %d without a board, %d blurred, %d near duplicates\n",
              images, cal.accepted(), cal.rejected_no_board(), cal.rejected_blurred(),
              cal.rejected_duplicate());
  std::printf("%s", r.ToText().c_str());
  if (r.verdict == Verdict::kBad) FailNoRig("intrinsic", a.out);
  Rig rig;
  if (!a.rig.empty()) rig = Rig::Load(a.rig);
  const bool existed = rig.Find(a.camera) >= 0;
  UpdateRigIntrinsics(&rig, r);
  rig.Save(a.out);
  std::printf(
      "wrote %s: camera %s %s%s\n", a.out.c_str(), a.camera.c_str(),
      existed ? "updated (its pose kept: calibrate the wand again)" : "added (pose identity)",
      r.verdict == Verdict::kMarginal ? " — marginal, see above" : "");
}

// ---------------------------------------------------------------------------------------------
// wand

struct WandArgs {
  bool allow_incomplete = false;
  std::string recording;
  std::string rig;
  std::string out;
  std::string config;
  bool refine_intrinsics = false;
  std::string wand = "0,120,300";
  std::string source = "auto";
  int step = 1;
  int max_samples = 6000;
  double truth_noise = 0;
  int threads = 2;
  bool verbose = false;
};

void RunWand(const WandArgs& a) {
  RecordingReader::Options open_options;
  open_options.allow_incomplete = a.allow_incomplete;
  const RecordingReader rec = RecordingReader::Open(a.recording, open_options);
  const Rig rig = RigOfRecordingCameras(Rig::Load(a.rig), rec.info(), a.rig);
  WandCalibrationOptions o;
  const std::vector<double> w = ParseNumbers(a.wand, "--wand-positions");
  if (w.size() != 3) throw InputError("--wand-positions: expected three positions, e.g. 0,120,300");
  o.wand.positions_mm = {w[0], w[1], w[2]};
  if (const std::string p = o.wand.Check(); !p.empty()) throw InputError("--wand-positions: " + p);
  o.refine_intrinsics = a.refine_intrinsics;
  o.max_samples = a.max_samples;
  o.threads = a.threads;
  o.verbose = a.verbose;
  RecordingObservationOptions ro;
  ro.source = ParseSource(a.source);
  ro.frame_step = a.step;
  ro.threads = a.threads;
  ro.truth_noise_px = a.truth_noise;
  if (!a.config.empty()) {
    const Config c = Config::Load(a.config);
    ro.detector = c.detection;
    if (c.sync_set) SetTimeAlignmentFromSync(c.sync, &ro);
  }
  const WandFinderOptions finder;
  const WandCollection wc = CollectWandSamples(rec, rig, o.wand, finder, ro);
  std::printf("%lld frame sets (%s): the wand seen by two or more cameras in %zu\n",
              static_cast<long long>(wc.frames), ObservationSourceName(wc.source),
              wc.samples.size());
  const std::vector<std::string> problems = wc.Problems(rig, o.wand, finder);
  for (const std::string& p : problems) std::printf("  ! %s\n", p.c_str());
  WandCalibrationResult r = CalibrateWand(rig, wc.samples, o);
  if (r.verdict == Verdict::kBad) {
    // What the finder saw is the likelier cause: say it first.
    r.reasons.insert(r.reasons.begin(), problems.begin(), problems.end());
  }
  std::printf("%s", r.ToText().c_str());
  // Only a result that cannot be used is refused; anything else is written with its verdict and
  // reasons in the rig's quality section.
  if (r.verdict == Verdict::kBad) FailNoRig("wand", a.out);
  r.rig.Save(a.out);
  std::printf("wrote %s (%s, %s; world: %s's frame; set the floor with yubi calibrate ground)%s\n",
              a.out.c_str(), VerdictName(r.verdict), r.rating.c_str(),
              r.rig.cameras[0].name.c_str(),
              r.verdict == Verdict::kMarginal ? " — marginal, see above" : "");
}

// ---------------------------------------------------------------------------------------------
// ground

struct GroundArgs {
  bool allow_incomplete = false;
  std::string recording;
  std::string rig;
  std::string out;
  std::string config;
  std::string lframe;
  std::string source = "auto";
  int frames = 120;
  int threads = 2;
};

void RunGround(const GroundArgs& a) {
  RecordingReader::Options open_options;
  open_options.allow_incomplete = a.allow_incomplete;
  const RecordingReader rec = RecordingReader::Open(a.recording, open_options);
  const Rig full = Rig::Load(a.rig);
  const Rig rig = RigOfRecordingCameras(full, rec.info(), a.rig);
  GroundOptions o;
  if (!a.lframe.empty()) {
    o.lframe.markers.clear();
    std::string item;
    std::stringstream ss(a.lframe);
    while (std::getline(ss, item, ';')) {
      const std::vector<double> v = ParseNumbers(item, "--lframe");
      if (v.size() != 3)
        throw InputError("--lframe: each marker needs x,y,z (mm), got '" + item + "'");
      o.lframe.markers.emplace_back(v[0], v[1], v[2]);
    }
  }
  if (const std::string p = o.Check(); !p.empty()) throw InputError("--lframe: " + p);
  RecordingObservationOptions ro;
  ro.source = ParseSource(a.source);
  ro.max_frames = a.frames;
  ro.threads = a.threads;
  ReconstructionOptions recon;
  if (!a.config.empty()) {
    const Config c = Config::Load(a.config);
    ro.detector = c.detection;
    recon = c.reconstruction;
    if (c.sync_set) SetTimeAlignmentFromSync(c.sync, &ro);
  }
  ObservationSource used;
  const auto points = ReconstructRecordingPoints(rec, rig, recon, ro, &used);
  std::printf("%zu frame sets (%s)\n", points.size(), ObservationSourceName(used));
  GroundResult g = SetGroundFromLFrame(rig, points, o);
  std::printf("%s", g.ToText().c_str());
  if (g.verdict == Verdict::kBad) FailNoRig("ground", a.out);
  // Keep every camera of the input rig, and its quality figures, in the new world.
  Rig out = TransformRig(full, g.new_from_old);
  out.quality = full.quality;
  for (const auto& [k, v] : g.rig.quality) out.quality[k] = v;
  out.Save(a.out);
  std::printf("wrote %s (world: the L-frame's, Y up)%s\n", a.out.c_str(),
              g.verdict == Verdict::kMarginal ? " — marginal, see above" : "");
}

}  // namespace

void AddCalibrateCommand(CLI::App& app) {
  CLI::App* cal = app.add_subcommand(
      "calibrate",
      "Calibration: intrinsics, wand (camera poses), ground (world frame), subject, mask");
  cal->require_subcommand(1);

  {
    auto a = std::make_shared<IntrinsicsArgs>();
    CLI::App* cmd = cal->add_subcommand(
        "intrinsics", "One camera's focal lengths, principal point and distortion from a board");
    cmd->add_option("--video", a->video, "Video of the board (any format OpenCV reads)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--images", a->images, "Folder of board images")->check(CLI::ExistingDirectory);
    cmd->add_option("--board", a->board,
                    "WxH: inner corners of a checkerboard (e.g. 9x6), squares of a ChArUco board")
        ->required();
    cmd->add_option("--square", a->square, "Square side (mm)")
        ->required()
        ->check(CLI::PositiveNumber);
    cmd->add_flag("--charuco", a->charuco,
                  "The board is a ChArUco board (partial views count; black on white or "
                  "inverted, found either way)");
    cmd->add_option("--marker", a->marker, "ChArUco marker side (mm)")->check(CLI::PositiveNumber);
    cmd->add_option("--dictionary", a->dictionary, "ChArUco dictionary (e.g. DICT_5X5_100)");
    cmd->add_option("--camera", a->camera, "Name of the camera in the rig")->required();
    cmd->add_option("--rig", a->rig, "Rig to update (default: a new rig)")
        ->check(CLI::ExistingFile);
    cmd->add_option("--out", a->out, "Rig file to write")->required();
    cmd->add_option("--every", a->every, "With --video: use every n-th frame")
        ->check(CLI::Range(1, 1000));
    cmd->add_option("--max-edge-width", a->max_edge_width,
                    "Views whose edges are wider than this (10-90 %, px) are blurred")
        ->check(CLI::PositiveNumber);
    cmd->add_flag("--sb", a->sb, "Use OpenCV's findChessboardCornersSB (checkerboard)");
    cmd->callback([a] { RunIntrinsics(*a); });
  }
  {
    auto a = std::make_shared<WandArgs>();
    CLI::App* cmd = cal->add_subcommand(
        "wand",
        "Every camera's pose (and optionally focal length and distortion) from a wand wave");
    cmd->add_option("--recording", a->recording, "Recording of the wand wave")
        ->required()
        ->check(CLI::ExistingDirectory);
    cmd->add_option("--rig", a->rig, "Rig with every camera's intrinsics (poses ignored)")
        ->required()
        ->check(CLI::ExistingFile);
    cmd->add_option("--out", a->out, "Rig file to write")->required();
    cmd->add_flag("--refine-intrinsics", a->refine_intrinsics,
                  "Also refine focal lengths and k1, k2, k3 (needs the wand all over the images)");
    cmd->add_option("--wand-positions", a->wand,
                    "Marker positions along the wand, mm (default 0,120,300)");
    cmd->add_option("--source", a->source,
                    "2-D observations: auto | blobs | video | regions (the marker regions, "
                    "detected again) | truth")
        ->check(CLI::IsMember({"auto", "blobs", "video", "regions", "truth"}));
    cmd->add_option("--config", a->config, "Session config for the blob detector's options")
        ->check(CLI::ExistingFile);
    cmd->add_option("--step", a->step, "Use every n-th frame set")->check(CLI::Range(1, 1000));
    cmd->add_option("--max-samples", a->max_samples, "Thin the wand samples to at most this many")
        ->check(CLI::Range(200, 1000000));
    cmd->add_option("--truth-noise", a->truth_noise,
                    "With --source truth: Gaussian noise added to the projections (px)")
        ->check(CLI::Range(0.0, 10.0));
    cmd->add_option("--threads", a->threads, "Threads")->check(CLI::Range(1, 64));
    cmd->add_flag("--verbose", a->verbose, "Ceres' progress and full report of every solve");
    cmd->add_flag("--allow-incomplete", a->allow_incomplete,
                  "Read a recording whose writer did not finish (a crash): what it holds");
    cmd->callback([a] { RunWand(*a); });
  }
  {
    auto a = std::make_shared<GroundArgs>();
    CLI::App* cmd = cal->add_subcommand(
        "ground", "Set the world frame (origin, Y up) from an L-frame on the floor");
    cmd->add_option("--recording", a->recording, "Recording of the L-frame")
        ->required()
        ->check(CLI::ExistingDirectory);
    cmd->add_option("--rig", a->rig, "Wand-calibrated rig")->required()->check(CLI::ExistingFile);
    cmd->add_option("--out", a->out, "Rig file to write")->required();
    cmd->add_option("--lframe", a->lframe,
                    "Marker positions in the world, mm, 'x,y,z;x,y,z;...' (default "
                    "0,0,0;150,0,0;400,0,0;0,0,250)");
    cmd->add_option("--source", a->source,
                    "2-D observations: auto | blobs | video | regions (the marker regions, "
                    "detected again) | truth")
        ->check(CLI::IsMember({"auto", "blobs", "video", "regions", "truth"}));
    cmd->add_option("--config", a->config,
                    "Session config for detection and reconstruction options")
        ->check(CLI::ExistingFile);
    cmd->add_option("--frames", a->frames, "Frame sets to average")->check(CLI::Range(1, 100000));
    cmd->add_option("--threads", a->threads, "Threads")->check(CLI::Range(1, 64));
    cmd->add_flag("--allow-incomplete", a->allow_incomplete,
                  "Read a recording whose writer did not finish (a crash): what it holds");
    cmd->callback([a] { RunGround(*a); });
  }
  AddCalibrateSubjectCommand(cal);  // cmd_subject.cc
  AddCalibrateMaskCommand(cal);     // cmd_detect.cc
}

}  // namespace yubi::tools
