#include <benchmark/benchmark.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <random>

#include "tracking/labeler.h"
#include "tracking/marker_files.h"
#include "tracking/marker_set_learn.h"

namespace yubi {
namespace {

// The real Qualisys glove capture (100 Hz, 13 hand markers) when it is there: YUBI_REALDATA, else
// the folder configured at build time.
std::string GlovePath() {
  const char* env = std::getenv("YUBI_REALDATA");
  const std::string dir = env && *env ? env : YUBI_REALDATA_DIR;
  const std::string p = dir + "/qualisys_glove/recording_part1.tsv";
  return std::filesystem::exists(p) ? p : "";
}

// Labelling and tracking the glove's 13 hand markers with a set learnt on its first 2000 frames,
// frame after frame over the last 1000: unlabelled, shuffled points with 0.3 mm noise and 2 random
// ghost points per frame (the acceptance data of tracking/offline_labelling_test.cpp).
void BM_TrackGlove(benchmark::State& state) {
  const std::string path = GlovePath();
  if (path.empty()) {
    state.SkipWithError("real data qualisys_glove/recording_part1.tsv is absent");
    return;
  }
  const MarkerRecording rec = ReadMarkerRecording(path);
  const std::vector<std::string> hand = {
      "hand_top",   "hand_left",     "hand_right",  "thumb_tip",   "thumb_middle",
      "little_tip", "little_middle", "ring_tip",    "ring_middle", "middle_middle",
      "middle_tip", "index_tip",     "index_middle"};
  const std::vector<MarkerFrame> train(rec.frames.begin(), rec.frames.begin() + 2000);
  const MarkerSet set = LearnMarkerSet(train, hand);
  std::mt19937_64 rng(15);
  std::normal_distribution<double> noise(0, 0.3);
  std::uniform_real_distribution<double> u01(0, 1);
  std::vector<std::vector<Point3D>> frames;
  for (size_t f = 2000; f < rec.frames.size(); ++f) {
    std::vector<Point3D> pts;
    Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e9), hi = -lo;
    for (const MarkerPoint& p : rec.frames[f].points) {
      if (std::find(hand.begin(), hand.end(), p.label) == hand.end() || p.filled) continue;
      Point3D q;
      q.position = p.position + Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
      lo = lo.cwiseMin(p.position);
      hi = hi.cwiseMax(p.position);
      pts.push_back(q);
    }
    for (int i = 0; i < 2 && !pts.empty(); ++i) {
      Point3D g;
      for (int a = 0; a < 3; ++a) g.position[a] = lo[a] - 30 + u01(rng) * (hi[a] - lo[a] + 60);
      pts.push_back(g);
    }
    std::shuffle(pts.begin(), pts.end(), rng);
    frames.push_back(std::move(pts));
  }
  MarkerTracker tracker(set);
  LabelledFrame out;
  int64_t frame = 0, labelled = 0;
  for (auto _ : state) {
    // The sequence repeats: the jump back to its start is one more hand to find from scratch.
    tracker.Update(frame, frames[frame % frames.size()], &out);
    labelled += out.measured();
    ++frame;
  }
  state.counters["labels/frame"] = double(labelled) / state.iterations();
  state.counters["initialisations"] = double(tracker.stats().initialisations);
}
BENCHMARK(BM_TrackGlove)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace yubi
