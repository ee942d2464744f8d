// yubi synth: writes a synthetic recording with ground truth.
#include <unistd.h>

#include <cstdio>
#include <memory>

#include "server/config.h"
#include "sim/synth.h"
#include "tools/yubi/commands.h"

namespace yubi::tools {
namespace {

struct SynthArgs {
  std::string config;
  std::string motion;
  double seconds = 0;
  std::string out;
  int64_t seed = -1;
  double fps = 0;
  bool no_video = false;
  std::string video = "ffv1";
  bool force = false;
  int threads = 2;
};

void RunSynth(const SynthArgs& a) {
  Config config = Config::Load(a.config);
  SimOptions sim = config.synthetic;
  if (!a.motion.empty()) sim.motion.kind = ParseMotion(a.motion);
  if (a.seed >= 0) sim.motion.seed = static_cast<uint64_t>(a.seed);
  const double fps = a.fps > 0 ? a.fps : config.fps;
  SyntheticWorld world(config.CameraRig(), sim, fps);
  SynthOptions opt;
  opt.seconds = a.seconds;
  opt.video = !a.no_video;
  opt.codec = a.video == "raw" ? VideoCodec::kRaw : VideoCodec::kFfv1;
  opt.overwrite = a.force;
  opt.threads = a.threads;
  if (!config.marker_set_name.empty()) opt.marker_set = config.marker_set_name;
  const SynthSummary s = WriteSyntheticRecording(world, a.out, opt);
  std::printf(
      "wrote %s: %lld frame sets of %zu cameras at %g Hz (%s, seed %llu), %lld dropped camera "
      "frames\n",
      a.out.c_str(), static_cast<long long>(s.frames), world.rig().cameras.size(), fps,
      MotionName(sim.motion.kind).c_str(), static_cast<unsigned long long>(sim.motion.seed),
      static_cast<long long>(s.dropped));
}

}  // namespace

void AddSynthCommand(CLI::App& app) {
  auto args = std::make_shared<SynthArgs>();
  CLI::App* cmd = app.add_subcommand("synth", "Write a synthetic recording with ground truth");
  cmd->add_option("--config", args->config, "Session config (rig, cameras, synthetic world)")
      ->required()
      ->check(CLI::ExistingFile);
  cmd->add_option("--motion", args->motion,
                  "grasp | index-rotation | free | static | wand | lframe (default: the config's)")
      ->check(CLI::IsMember({"grasp", "index-rotation", "free", "static", "wand", "lframe"}));
  cmd->add_option("--seconds", args->seconds, "Length of the recording")
      ->required()
      ->check(CLI::Range(0.001, 86400.0));
  cmd->add_option("--out", args->out, "Output folder (must be new or empty)")->required();
  cmd->add_option("--seed", args->seed, "Random seed (default: the config's)")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 62));
  cmd->add_option("--fps", args->fps, "Frame rate (default: the config's)")
      ->check(CLI::Range(1.0, 10000.0));
  cmd->add_flag("--no-video", args->no_video, "Write frames and ground truth only, no videos");
  cmd->add_option("--video", args->video, "Video codec: ffv1 (.mkv, small) or raw (.avi, fast)")
      ->check(CLI::IsMember({"ffv1", "raw"}));
  cmd->add_flag("--force", args->force, "Write into a non-empty folder");
  cmd->add_option("--threads", args->threads, "Rendering and encoding threads")
      ->check(CLI::Range(1, 64));
  cmd->callback([args] { RunSynth(*args); });
}

}  // namespace yubi::tools
