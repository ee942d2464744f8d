#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <thread>

#include "capture/acquisition.h"
#include "sim/synthetic_camera.h"

namespace yubi {
namespace {

double CpuSeconds() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec * 1e-6 + u.ru_stime.tv_sec +
         u.ru_stime.tv_usec * 1e-6;
}

// Six synthetic cameras at 1280×1024 and 240 Hz on their own threads, frames pre-rendered, for 10
// s, with a no-op callback (arg 0) or a callback that reads every pixel (arg 1). A consumer thread
// takes the results as the reconstruction thread would.
void BM_AcquisitionSixCameras240Hz(benchmark::State& state) {
  const bool scan = state.range(0) == 1;
  SimOptions o;
  o.motion.kind = MotionKind::kFree;
  auto world = std::make_shared<SyntheticWorld>(
      Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml"), o, 240);
  for (auto _ : state) {
    ResultQueue queue(6, 64);
    std::vector<std::unique_ptr<AcquisitionThread>> threads;
    const int64_t epoch = MonotonicNs() + 500000000LL;
    for (int c = 0; c < 6; ++c) {
      SyntheticCameraOptions so;
      so.prerender = 16;
      so.epoch_ns = epoch;
      auto cam = std::make_unique<SyntheticCamera>(world, c, so);
      cam->set_index(c);
      FrameProcessor proc = nullptr;
      if (scan)
        proc = [](const Frame& f, CameraResult* r) {
          uint32_t sum = 0;
          for (int y = 0; y < f.height; ++y) {
            const uint8_t* row = f.pixels + static_cast<size_t>(y) * f.stride;
            for (int x = 0; x < f.width; ++x) sum += row[x] > 40;
          }
          r->blobs.resize(sum > 0 ? 1 : 0);
        };
      threads.push_back(
          std::make_unique<AcquisitionThread>(std::move(cam), proc, &queue, AcquisitionOptions()));
    }
    for (auto& t : threads) {
      if (const Status st = t->Start(); !st) state.SkipWithError(st.message.c_str());
    }
    std::atomic<bool> stop{false};
    uint64_t consumed = 0;
    std::thread consumer([&] {
      std::vector<CameraResult> got;
      while (!stop) {
        got.clear();
        consumed += queue.PopAll(20000000, &got);
      }
    });
    std::this_thread::sleep_until(std::chrono::steady_clock::now() +
                                  std::chrono::milliseconds(600));
    std::vector<uint64_t> f0;
    for (auto& t : threads) f0.push_back(t->stats().frames);
    const double cpu0 = CpuSeconds();
    const int64_t t0 = MonotonicNs();
    std::this_thread::sleep_for(std::chrono::seconds(10));
    const double wall = (MonotonicNs() - t0) * 1e-9;
    const double cpu = CpuSeconds() - cpu0;
    uint64_t frames = 0, dropped = 0, busy = 0;
    double min_fps = 1e9;
    for (size_t c = 0; c < threads.size(); ++c) {
      const CameraStats s = threads[c]->stats();
      frames += s.frames - f0[c];
      dropped += s.dropped;
      busy += s.busy_ns;
      min_fps = std::min(min_fps, (s.frames - f0[c]) / wall);
    }
    stop = true;
    consumer.join();
    for (auto& t : threads) t->Stop();
    state.counters["fps_per_camera_min"] = min_fps;
    state.counters["dropped"] = static_cast<double>(dropped);
    state.counters["cpu_cores"] = cpu / wall;
    state.counters["cpu_us_per_frame"] = cpu * 1e6 / frames;
  }
}
BENCHMARK(BM_AcquisitionSixCameras240Hz)->Arg(0)->Arg(1)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace yubi
