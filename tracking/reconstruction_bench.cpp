#include <benchmark/benchmark.h>

#include "sim/world.h"
#include "tracking/blob_detector.h"
#include "tracking/reconstruction.h"

namespace yubi {
namespace {

// Six-camera frame sets of the demo: nine markers, one moving stray and two static reflections
// per camera (about three stray blobs per camera), detected from rendered images.
void BM_ReconstructSixCameraFrameSet(benchmark::State& state) {
  SimOptions o;
  o.motion.kind = MotionKind::kFree;
  o.motion.moving_strays = 1;
  o.render.static_strays_per_camera = 2;
  const Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  const SyntheticWorld world(rig, o, 120);
  BlobDetector det;
  std::vector<uint8_t> img(1280 * 1024);
  std::vector<std::vector<std::vector<Observation>>> sets(64,
                                                          std::vector<std::vector<Observation>>(6));
  for (int f = 0; f < 64; ++f) {
    const FrameTruth t = world.Truth(f * 11);
    for (int c = 0; c < 6; ++c) {
      world.Render(c, t, img.data(), 1280);
      det.Detect(img.data(), 1280, 1024, 1280, &sets[f][c]);
    }
  }
  ReconstructionOptions ro;
  ro.static_frames = 0;  // frames are not consecutive here
  Reconstructor rec(rig, ro);
  std::vector<Point3D> points;
  std::vector<const std::vector<Observation>*> ptrs(6);
  size_t i = 0, n_points = 0, n_blobs = 0;
  for (auto _ : state) {
    auto& set = sets[i++ % sets.size()];
    for (int c = 0; c < 6; ++c) {
      ptrs[c] = &set[c];
      n_blobs += set[c].size();
    }
    rec.Reconstruct(ptrs, &points);
    n_points += points.size();
  }
  state.counters["points/set"] = double(n_points) / state.iterations();
  state.counters["blobs/set"] = double(n_blobs) / state.iterations();
}
BENCHMARK(BM_ReconstructSixCameraFrameSet)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace yubi
