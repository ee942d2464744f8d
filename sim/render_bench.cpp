#include <benchmark/benchmark.h>

#include "sim/world.h"

namespace yubi {
namespace {

// Rendering one 1280×1024 camera image of the demo: nine markers, noise, two static reflections.
void BM_RenderFrame1280x1024(benchmark::State& state) {
  SimOptions o;
  o.motion.kind = MotionKind::kFree;
  o.render.static_strays_per_camera = 2;
  const SyntheticWorld world(Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml"), o,
                             120);
  std::vector<FrameTruth> truths;
  for (int f = 0; f < 64; ++f) truths.push_back(world.Truth(f * 13));
  std::vector<uint8_t> img(1280 * 1024);
  int64_t i = 0;
  for (auto _ : state) {
    world.Render(0, truths[i++ % truths.size()], img.data(), 1280);
    benchmark::DoNotOptimize(img.data());
  }
  state.counters["frames/s"] =
      benchmark::Counter(static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}
BENCHMARK(BM_RenderFrame1280x1024)->Unit(benchmark::kMicrosecond);

// The per-frame ground truth of the six-camera demo (motion, projection, occlusion).
void BM_FrameTruthSixCameras(benchmark::State& state) {
  SimOptions o;
  o.motion.kind = MotionKind::kFree;
  const SyntheticWorld world(Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml"), o,
                             120);
  int64_t f = 0;
  for (auto _ : state) benchmark::DoNotOptimize(world.Truth(f++));
}
BENCHMARK(BM_FrameTruthSixCameras)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace yubi
