// yubi record: captures the configured cameras into a recording.
#include <csignal>
#include <cstdio>
#include <memory>

#include "server/pipeline.h"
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
  bool force = false;
};

void RunRecord(const RecordArgs& a) {
  const Config config = Config::Load(a.config);
  CameraSources sources;
  bool any_synthetic = false;
  for (const auto& c : config.cameras) any_synthetic = any_synthetic || c.backend == "synthetic";
  if (any_synthetic)
  {
    sources.world = std::make_shared<SyntheticWorld>(config.CameraRig(), config.synthetic, config.fps);
    sources.synthetic_paced = config.synthetic_paced;

  }
  CapturePipelineOptions po;
  po.keep_images = a.video != "none";
  CapturePipeline pipeline(config, sources, po);

  SessionInfo info;
  info.fps = config.fps;
  for (const auto& c : pipeline.rig().cameras) info.cameras.push_back({c.name, c.width, c.height, ""});
  info.rig = pipeline.rig();
  info.marker_set = config.marker_set_name;
  info.source["kind"] = "record";
  info.source["config"] = a.config;
  RecordingWriterOptions wo;
  wo.video = a.video != "none";
  wo.codec = a.video == "raw" ? VideoCodec::kRaw : VideoCodec::kFfv1;
  wo.overwrite = a.force;
  RecordingWriter writer(a.out, info, wo);

  const auto failures = pipeline.Start();
  for (const auto& f : failures) std::fprintf(stderr, "yubi record: camera failed: %s\n", f.c_str());
  if (static_cast<int>(failures.size()) == pipeline.cameras())
    throw InputError("no camera could be started");
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  const int64_t end = MonotonicNs() + static_cast<int64_t>(a.seconds * 1e9);
  Progress progress("record " + a.out, static_cast<int64_t>(a.seconds * 1000));
  const int64_t start = MonotonicNs();
  std::vector<FrameSet> sets;
  int64_t first = -1, written = 0, last = -1;
  const size_t n = pipeline.rig().cameras.size();
  while (!g_stop && MonotonicNs() < end && !pipeline.finished()) {
    sets.clear();
    pipeline.Poll(20000000, &sets);
    for (const FrameSet& s : sets) {
      if (first < 0) first = s.frame;
      const int64_t frame = s.frame - first;
      if (frame <= last) continue;
      last = frame;
      std::vector<RecordingWriter::CameraFrame> frames(n);
      for (size_t c = 0; c < n; ++c) {
        const auto& r = s.cameras[c];
        frames[c].dropped = !r || (wo.video && !r->image);
        frames[c].timestamp_ns =
            r ? (r->device_timestamp_ns >= 0 ? r->device_timestamp_ns : r->arrival_ns) : s.timestamp_ns;
        if (!frames[c].dropped && wo.video) {
          frames[c].image = r->image->data();
          frames[c].width = r->width;
          frames[c].height = r->height;
          frames[c].stride = r->width;
        }
      }
      writer.WriteFrameSet(frame, frames);
      for (size_t c = 0; c < n; ++c)
        if (s.cameras[c]) writer.WriteBlobs(frame, static_cast<int>(c), s.cameras[c]->blobs);
      ++written;
    }
    progress.Update((MonotonicNs() - start) / 1000000);
  }
  progress.Finish();
  pipeline.Stop();
  writer.Finish();
  std::printf("wrote %s: %lld frame sets from %zu cameras", a.out.c_str(),
              static_cast<long long>(written), n);
  for (const CameraStats& st : pipeline.stats())
    std::printf("; %s %llu frames, %llu dropped, %llu incomplete", st.name.c_str(),
                static_cast<unsigned long long>(st.frames), static_cast<unsigned long long>(st.dropped),
                static_cast<unsigned long long>(st.incomplete));
  std::printf("\n");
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
  cmd->add_flag("--force", args->force, "Write into a non-empty folder");
  cmd->callback([args] { RunRecord(*args); });
}

}  // namespace yubi::tools
