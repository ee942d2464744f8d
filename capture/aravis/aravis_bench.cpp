#include <arv.h>
#include <benchmark/benchmark.h>
#include <net/if.h>

#include <cstring>
#include <thread>

#include "capture/aravis/aravis_camera.h"
#include "util/testing/network.h"

namespace yubi {
namespace {

// The GigE Vision fake camera over real GVCP/GVSP on loopback: the rate AravisCamera delivers at
// 640×480 Mono8. Runs only inside a private network namespace:
//   unshare -n sh -c 'ip link set lo up; build/bin/yubi-bench --benchmark_filter=GigE'
void BM_GigEFakeCameraLoopback(benchmark::State& state) {
  if (!testing::OnlyLoopback()) {
    state.SkipWithError("needs a private network namespace (unshare -n); skipped");
    return;
  }
  for (auto _ : state) {
    ArvGvFakeCamera* fake = arv_gv_fake_camera_new("127.0.0.1", "BENCH01");
    AravisCamera cam("gige", "127.0.0.1");
    CameraSettings s;
    s.width = 640;
    s.height = 480;
    s.fps = state.range(0);
    s.buffer_count = 16;
    if (!cam.Open() || !cam.Configure(s) || !cam.Start()) {
      state.SkipWithError("could not open the fake camera");
      g_object_unref(fake);
      return;
    }
    Frame f;
    int frames = 0, incomplete = 0;
    const int64_t t0 = MonotonicNs();
    while (MonotonicNs() - t0 < 5000000000LL) {
      const GrabStatus g = cam.Grab(200, &f);
      frames += g == GrabStatus::kFrame;
      incomplete += g == GrabStatus::kIncomplete;
    }
    const double wall = (MonotonicNs() - t0) * 1e-9;
    if (const Status st = cam.Stop(); !st) state.SkipWithError(st.message.c_str());
    cam.Close();
    g_object_unref(fake);
    state.counters["fps"] = frames / wall;
    state.counters["incomplete"] = incomplete;
    state.counters["MB_per_s"] = frames * 640.0 * 480 / wall / 1e6;
  }
}
BENCHMARK(BM_GigEFakeCameraLoopback)->Arg(100)->Arg(1000)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace yubi
