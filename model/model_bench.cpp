#include <benchmark/benchmark.h>

#include <string>

#include "model/model.h"

namespace yubi {
namespace {

// A plausible right hand, world frame (mm, Y up).
LabelledMarkers SampleHand() {
  LabelledMarkers m;
  m.Set(5, {0, 0, 0});       // J6 wrist
  m.Set(3, {10, 85, 5});     // J4 index MP
  m.Set(2, {12, 125, 15});   // J3
  m.Set(1, {13, 150, 25});   // J2
  m.Set(0, {14, 170, 35});   // J1 index tip
  m.Set(4, {-15, 20, 10});   // J5 thumb CM
  m.Set(6, {-40, 50, 20});   // J7
  m.Set(7, {-50, 80, 30});   // J8
  m.Set(8, {-55, 100, 40});  // J9 thumb tip
  return m;
}

// The real-time budget is 5 µs per frame for Apply.
void ApplyInFrame(benchmark::State& state, ModelFrame frame) {
  RegressionModel model =
      RegressionModel::Load(std::string(YUBI_SOURCE_DIR) + "/configs/models/noda-table1.yaml");
  model.frame = frame;
  LabelledMarkers m = SampleHand();
  JointEstimate est;
  for (auto _ : state) {
    model.Apply(m, &est);
    benchmark::DoNotOptimize(est);
    m.pos[0].x() += 1e-6;  // a new input each time, so nothing is hoisted out of the loop
  }
  if (!est.ok) state.SkipWithError(est.reason);
}

void BM_ModelApplyWorld(benchmark::State& state) { ApplyInFrame(state, ModelFrame::kWorld); }
BENCHMARK(BM_ModelApplyWorld);

void BM_ModelApplyHand(benchmark::State& state) { ApplyInFrame(state, ModelFrame::kHand); }
BENCHMARK(BM_ModelApplyHand);

// The demo subject's model on the reduced marker set (J1, J4, J5, J6, J9): the main model lacks
// J2 and J8, so its degree-3 fallback gives the joints.
void BM_ModelApplyReducedSet(benchmark::State& state) {
  const RegressionModel model =
      RegressionModel::Load(std::string(YUBI_SOURCE_DIR) + "/configs/subjects/default.model.yaml");
  LabelledMarkers m = SampleHand();
  for (int j : {1, 2, 6, 7}) m.valid.reset(static_cast<size_t>(j));  // J2, J3, J7, J8 not worn
  JointEstimate est;
  for (auto _ : state) {
    model.Apply(m, &est);
    benchmark::DoNotOptimize(est);
    m.pos[0].x() += 1e-6;
  }
  if (!est.ok || !est.fallback) state.SkipWithError("the fallback did not give the estimate");
  state.counters["degree"] = model.fallback ? model.fallback->degree : 0;
}
BENCHMARK(BM_ModelApplyReducedSet);

}  // namespace
}  // namespace yubi
