// The wand bundle adjustment at its intended size: six cameras, 3000 wand samples (25 s at 120 Hz,
// each seen by ~6 cameras: ~18000 views, 108000 residuals), from the essential-matrix start.
#include <benchmark/benchmark.h>

#include <random>

#include "calibration/wand.h"
#include "sim/world.h"

namespace yubi {
namespace {

struct WandProblem {
  Rig start;
  std::vector<WandSample> samples;
};

Rig IntrinsicsOnly(Rig rig) {
  for (PinholeCamera& c : rig.cameras) {
    c.rotation.setIdentity();
    c.translation.setZero();
  }
  return rig;
}

// The true projections of a simulated wand wave plus 0.03 px of noise, through the wand finder.
const WandProblem& Problem() {
  static const WandProblem p = [] {
    const Rig truth = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
    SimOptions sim;
    sim.motion.kind = MotionKind::kWand;
    sim.motion.seed = 7;
    const SyntheticWorld world(truth, sim, 120);
    std::mt19937_64 rng(3);
    std::normal_distribution<double> noise(0, 0.03);
    WandProblem out;
    for (int f = 0; f < 3000; ++f) {
      const FrameTruth t = world.Truth(f);
      WandSample s;
      s.frame = f;
      for (size_t c = 0; c < truth.cameras.size(); ++c) {
        std::vector<Eigen::Vector2d> blobs;
        for (size_t m = 0; m < t.scene.markers.size(); ++m)
          if (t.views[c][m].visible)
            blobs.push_back(t.views[c][m].uv + Eigen::Vector2d(noise(rng), noise(rng)));
        const auto w = FindWand(blobs, truth.cameras[c], WandGeometry(), WandFinderOptions());
        if (w) s.views.push_back({static_cast<int>(c), *w});
      }
      if (s.views.size() >= 2) out.samples.push_back(std::move(s));
    }
    std::vector<std::string> reasons;
    InitializeWandRig(IntrinsicsOnly(truth), out.samples, WandCalibrationOptions(), &out.start,
                      &reasons);
    return out;
  }();
  return p;
}

void BM_WandBundleAdjustment(benchmark::State& state) {
  const WandProblem& p = Problem();
  WandCalibrationOptions o;
  o.threads = static_cast<int>(state.range(0));
  WandBundleStats stats;
  for (auto _ : state) {
    Rig rig = p.start;
    stats = BundleAdjustWand(&rig, p.samples, o);
    benchmark::DoNotOptimize(rig.cameras[1].translation);
  }
  state.counters["samples"] = static_cast<double>(p.samples.size());
  state.counters["views"] = stats.observations / 3.0;
  state.counters["iterations"] = stats.iterations;
  state.counters["rms_px"] = stats.rms_px;
}
BENCHMARK(BM_WandBundleAdjustment)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->Iterations(3);

void BM_WandInitialization(benchmark::State& state) {
  const WandProblem& p = Problem();
  const Rig start = IntrinsicsOnly(p.start);
  for (auto _ : state) {
    Rig rig;
    std::vector<std::string> reasons;
    benchmark::DoNotOptimize(
        InitializeWandRig(start, p.samples, WandCalibrationOptions(), &rig, &reasons));
  }
}
BENCHMARK(BM_WandInitialization)->Unit(benchmark::kMillisecond)->Iterations(3);

}  // namespace
}  // namespace yubi
