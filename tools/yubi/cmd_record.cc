// yubi record: captures the configured cameras into a recording.
#include <algorithm>
#include <csignal>
#include <cstdio>
#include <memory>

#include "server/pipeline.h"
#include "server/recorder.h"
#include "tools/yubi/commands.h"
#include "util/progress.h"

namespace yubi::tools {
namespace {

volatile std::sig_atomic_t g_stop = 0;
void OnSignal(int) { g_stop = 1; }

struct RecordArgs {
  std::string config;
  double seconds = 0;
  std::string out;
  std::string video = "ffv1";
  int video_every = 0;
  bool force = false;
};

void RunRecord(const RecordArgs& a) {
  const Config config = Config::Load(a.config);
  CameraSources sources;
  bool any_synthetic = false;
  for (const auto& c : config.cameras) any_synthetic = any_synthetic || c.backend == "synthetic";
  if (any_synthetic) {
    sources.world =
        std::make_shared<SyntheticWorld>(config.CameraRig(), config.synthetic, config.fps);
    sources.synthetic_paced = config.synthetic_paced;
  }
  const bool video = a.video != "none";
  CapturePipelineOptions po;
  po.keep_images = video;
  po.image_every = std::make_shared<std::atomic<int>>(0);
  po.region_margin = std::make_shared<std::atomic<int>>(0);
  CapturePipeline pipeline(config, sources, po);

  LiveRecorderOptions ro;
  ro.video = video;
  ro.codec = a.video == "raw" ? VideoCodec::kRaw : VideoCodec::kFfv1;
  ro.markers = false;
  ro.overwrite = a.force;
  ro.kind = "record";
  ro.config_path = a.config;
  ro.video_every = a.video_every;
  ro.image_every = po.image_every;
  ro.region_margin = po.region_margin;
  ro.regions_margin_px = std::max(4, config.detection.margin);
  LiveRecorder recorder(a.out, pipeline.rig(), config.fps, config.marker_set_name, ro);

  const auto failures = pipeline.Start();
  for (const auto& f : failures)
    std::fprintf(stderr, "yubi record: camera failed: %s\n", f.c_str());
  if (static_cast<int>(failures.size()) == pipeline.cameras())
    throw InputError("no camera could be started");
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const int64_t end = MonotonicNs() + static_cast<int64_t>(a.seconds * 1e9);
  Progress progress("record " + a.out, static_cast<int64_t>(a.seconds * 1000));
  const int64_t start = MonotonicNs();
  std::vector<FrameSet> sets;
  // This thread only hands sets over: the recorder's threads write them, below the cameras'.
  while (!g_stop && MonotonicNs() < end && !pipeline.finished()) {
    sets.clear();
    pipeline.Poll(20000000, &sets);
    for (FrameSet& s : sets) recorder.Add(std::move(s), nullptr);
    if (const std::string e = recorder.error(); !e.empty()) break;
    progress.Update((MonotonicNs() - start) / 1000000);
  }
  progress.Finish();
  pipeline.Stop();
  recorder.Finish();
  if (const std::string e = recorder.error(); !e.empty())
    throw InputError(a.out + ": the recording stopped: " + e);
  std::printf("wrote %s: %s\n", a.out.c_str(), recorder.summary().ToText().c_str());
  // What the cameras themselves reported (frames that never reached the recorder show here).
  std::printf("capture:");
  for (const CameraStats& st : pipeline.stats())
    std::printf(" %s %llu frames, %llu dropped by the pipeline, %llu incomplete;", st.name.c_str(),
                static_cast<unsigned long long>(st.frames),
                static_cast<unsigned long long>(st.dropped),
                static_cast<unsigned long long>(st.incomplete));
  std::printf(" %llu frame sets dropped whole (the recording fell behind the cameras)\n",
              static_cast<unsigned long long>(pipeline.dropped_sets()));
}

}  // namespace

void AddRecordCommand(CLI::App& app) {
  auto args = std::make_shared<RecordArgs>();
  CLI::App* cmd = app.add_subcommand("record", "Capture the configured cameras into a recording");
  cmd->add_option("--config", args->config, "Session config (rig and cameras)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--seconds", args->seconds, "How long to record")
      ->required()
      ->check(CLI::Range(0.001, 86400.0));
  cmd->add_option("--out", args->out, "Output folder (must be new or empty)")->required();
  cmd->add_option("--video", args->video, "ffv1 (.mkv), raw (.avi) or none (2-D observations only)")
      ->check(CLI::IsMember({"ffv1", "raw", "none"}));
  cmd->add_option("--video-every", args->video_every,
                  "Keep every k-th frame of each camera in the video (default: as many as a "
                  "measured encode budget allows)")
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_flag("--force", args->force, "Write into a non-empty folder");
  cmd->callback([args] { RunRecord(*args); });
}

}  // namespace yubi::tools
