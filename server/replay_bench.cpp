#include <benchmark/benchmark.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <vector>

#include "server/frame_source.h"
#include "sim/synth.h"

namespace yubi {
namespace {

namespace fs = std::filesystem;

// The recordings' folders, removed when the benchmark ends.
struct Folders {
  std::vector<fs::path> dirs;
  ~Folders() {
    std::error_code ec;
    for (const fs::path& d : dirs) fs::remove_all(d, ec);
  }
};

// A synthetic FFV1 recording of the demo rig's first `cameras` cameras (1280×1024, the free hand
// motion with stray reflections), 60 frame sets at 120 Hz; made once a process.
const std::string& Recording(int cameras) {
  static Folders folders;
  static std::map<int, std::string> made;
  auto it = made.find(cameras);
  if (it != made.end()) return it->second;
  const fs::path dir =
      fs::temp_directory_path() /
      ("yubi_replay_bench_" + std::to_string(getpid()) + "_" + std::to_string(cameras));
  fs::create_directories(dir);
  folders.dirs.push_back(dir);
  Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  rig.cameras.resize(cameras);
  rig.Save((dir / "rig.yaml").string());
  std::ofstream(dir / "config.yaml") << "format: yubi.config/1\nrig: rig.yaml\nfps: 120\n"
                                     << "synthetic: {motion: free, stray_reflections: "
                                        "{static_per_camera: 2, moving: 1}}\n";
  const Config config = Config::Load((dir / "config.yaml").string());
  SyntheticWorld world(config.CameraRig(), config.synthetic, config.fps);
  SynthOptions so;
  so.seconds = 0.5;
  so.overwrite = true;
  WriteSyntheticRecording(world, (dir / "rec").string(), so);
  return made[cameras] = (dir / "config.yaml").string();
}

// A recording's video replayed through detection and frame-set sync as fast as it goes (yubi serve
// --source DIR --fast, without tracking and the stream): frame sets per second, every camera
// decoding on its own thread and each image's FFV1 slices on `decode_threads`.
void BM_ReplayFfv1Video(benchmark::State& state) {
  const int cameras = static_cast<int>(state.range(0));
  const int threads = static_cast<int>(state.range(1));
  const std::string& cfg = Recording(cameras);
  const Config config = Config::Load(cfg);
  int64_t sets = 0, incomplete = 0;
  for (auto _ : state) {
    FrameSetSourceOptions o;
    o.recording = (fs::path(cfg).parent_path() / "rec").string();
    o.paced = false;
    o.decode_threads = threads;
    auto source = OpenFrameSetSource(config, o);
    if (!source->Start().empty()) state.SkipWithError("a camera did not start");
    std::vector<FrameSet> out;
    while (!source->finished()) {
      out.clear();
      source->Poll(20000000, &out);
      for (const FrameSet& s : out) {
        ++sets;
        incomplete += !s.complete();
      }
    }
    source->Stop();
  }
  state.counters["sets_s"] =
      benchmark::Counter(static_cast<double>(sets), benchmark::Counter::kIsRate);
  state.counters["incomplete_sets"] = static_cast<double>(incomplete);
}
BENCHMARK(BM_ReplayFfv1Video)
    ->ArgNames({"cameras", "decode_threads"})
    ->Args({1, 1})
    ->Args({1, 2})
    ->Args({6, 1})
    ->Args({6, 2})
    ->Iterations(3)
    ->Unit(benchmark::kMillisecond)
    ->UseRealTime();

}  // namespace
}  // namespace yubi
