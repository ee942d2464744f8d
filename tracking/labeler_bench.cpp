#include <benchmark/benchmark.h>

#include <algorithm>
#include <random>
#include <string>
#include <vector>

#include "sim/world.h"
#include "tracking/labeler.h"

namespace yubi {
namespace {

// 60 s at 120 Hz of a motion, as reconstruction would give it: each marker seen by two or more
// cameras at its true position plus 0.05 mm noise, the moving stray, and on 3 % of the frames one
// or two reflections near the hand; shuffled. `extra` random points in the volume are added to
// every frame. `worn`: the hand's markers worn (empty: all nine).
std::vector<std::vector<Point3D>> MakeFrames(MotionKind kind, int extra,
                                             const std::vector<std::string>& worn = {}) {
  SimOptions o;
  o.motion.kind = kind;
  o.motion.moving_strays = 1;
  const Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  const SyntheticWorld world(rig, o, 120);
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0, 0.05);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<std::vector<Point3D>> frames(60 * 120);
  for (size_t f = 0; f < frames.size(); ++f) {
    const FrameTruth t = world.Truth(static_cast<int64_t>(f));
    auto& pts = frames[f];
    for (size_t m = 0; m < t.scene.markers.size(); ++m) {
      if (t.VisibleCameras(m, rig).size() < 2) continue;
      const std::string& label = t.scene.markers[m].label;
      if (!worn.empty() && label[0] == 'J' &&
          std::find(worn.begin(), worn.end(), label) == worn.end())
        continue;
      Point3D p;
      p.position =
          t.scene.markers[m].position + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      pts.push_back(p);
    }
    const int near = u01(rng) < 0.03 ? 1 + (u01(rng) < 0.5) : 0;
    for (int i = 0; i < near; ++i) {
      Point3D p;
      p.position = t.scene.markers[5].position +
                   Eigen::Vector3d(u01(rng) - 0.3, u01(rng) - 0.5, u01(rng) - 0.5) * 160;
      pts.push_back(p);
    }
    for (int i = 0; i < extra; ++i) {
      Point3D p;
      p.position = {500 * u01(rng) - 250, 300 * u01(rng), 500 * u01(rng) - 250};
      pts.push_back(p);
    }
    std::shuffle(pts.begin(), pts.end(), rng);
  }
  return frames;
}

// The benchmark loop: one frame tracked per iteration. The sequence repeats: the jump back to its
// start is one more hand to find from scratch. Counts the labels measured per frame.
void TrackFrames(benchmark::State& state, const std::vector<std::vector<Point3D>>& frames,
                 MarkerTracker* tracker) {
  LabelledFrame out;
  int64_t frame = 0, labelled = 0;
  for (auto _ : state) {
    tracker->Update(frame, frames[frame % frames.size()], &out);
    labelled += out.measured();
    ++frame;
  }
  state.counters["labels/frame"] = double(labelled) / state.iterations();
}

// Labelling and tracking the nine markers, frame after frame (the real-time path). Arg: motion
// 0 grasp, 1 index rotation, 2 free; second arg: extra random points per frame.
void BM_TrackTwoFingerHand(benchmark::State& state) {
  const MotionKind kinds[] = {MotionKind::kGrasp, MotionKind::kIndexRotation, MotionKind::kFree};
  const auto frames = MakeFrames(kinds[state.range(0)], static_cast<int>(state.range(1)));
  const MarkerSet set =
      MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/markersets/two_finger.yaml");
  MarkerTracker tracker(set);
  TrackFrames(state, frames, &tracker);
  state.counters["initialisations"] = double(tracker.stats().initialisations);
}
BENCHMARK(BM_TrackTwoFingerHand)
    ->Args({0, 0})
    ->Args({1, 0})
    ->Args({2, 0})
    ->Args({2, 191})
    ->Unit(benchmark::kMicrosecond);

// The reduced set (the fingertips and the back of the hand) of the demo subject, with its
// fingertips' workspaces, in free motion: the real-time path with the workspace checks. Arg:
// extra random points per frame.
void BM_TrackReducedSet(benchmark::State& state) {
  const auto frames = MakeFrames(MotionKind::kFree, static_cast<int>(state.range(0)),
                                 {"J1", "J4", "J5", "J6", "J9"});
  const MarkerSet set =
      MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/subjects/default.reduced.yaml");
  MarkerTracker tracker(set);
  TrackFrames(state, frames, &tracker);
}
BENCHMARK(BM_TrackReducedSet)->Arg(0)->Arg(191)->Unit(benchmark::kMicrosecond);

// The first labelling of one frame from scratch (all scales of the nominal set), as after losing
// the hand. Arg: extra random points.
void BM_FirstLabelling(benchmark::State& state) {
  const auto frames = MakeFrames(MotionKind::kFree, static_cast<int>(state.range(0)));
  const MarkerSet set =
      MarkerSet::Load(std::string(YUBI_SOURCE_DIR) + "/configs/markersets/two_finger.yaml");
  MarkerTracker tracker(set);
  LabelledFrame out;
  size_t i = 0;
  int64_t checks = 0;
  for (auto _ : state) {
    tracker.Reset();
    const int64_t before = tracker.stats().length_checks;
    tracker.Update(0, frames[(i++ * 37) % frames.size()], &out);
    checks += tracker.stats().length_checks - before;
  }
  state.counters["checks/frame"] = double(checks) / state.iterations();
  state.counters["found"] = double(tracker.stats().initialisations) / state.iterations();
}
BENCHMARK(BM_FirstLabelling)->Arg(0)->Arg(191)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace yubi
