#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include <Eigen/Geometry>

#include "server/service.h"

namespace yubi {
namespace {

double CpuSeconds() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec * 1e-6 + u.ru_stime.tv_sec +
         u.ru_stime.tv_usec * 1e-6;
}

// A rig of `cameras` cameras: the demo rig's six, and for 12 the same six turned 30° about the
// vertical axis through the volume.
std::string RigFile(const std::string& dir, int cameras) {
  const Rig demo = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  Rig rig = demo;
  rig.cameras.clear();
  for (int i = 0; i < cameras; ++i) {
    PinholeCamera c = demo.cameras[i % demo.cameras.size()];
    if (i >= static_cast<int>(demo.cameras.size())) {
      // x_cam = R · (turn⁻¹ · x) + t: the camera turned about Y.
      const Eigen::Matrix3d turn =
          Eigen::AngleAxisd(M_PI / 6 * (i / demo.cameras.size()), Eigen::Vector3d::UnitY())
              .toRotationMatrix();
      c.rotation = c.rotation * turn.transpose();
    }
    c.name = "cam" + std::to_string(i);
    rig.cameras.push_back(c);
  }
  const std::string path = dir + "/rig" + std::to_string(cameras) + ".yaml";
  rig.Save(path);
  return path;
}

// Offered load vs what the service delivers: `cameras` synthetic cameras at 1280×1024 and `fps`
// (frames pre-rendered, so that the load is the service's own work: detection, sync,
// reconstruction, labelling, the model, the stream), for YUBI_BENCH_OVERLOAD_SECONDS (default 10)
// seconds after a second of start-up. Arg 2: 1 drops whole sets when behind (the service's
// default), 0 does not (every set is handled however late).
void BM_ServiceOverload(benchmark::State& state) {
  const int cameras = static_cast<int>(state.range(0));
  const double fps = static_cast<double>(state.range(1));
  const bool shed = state.range(2) != 0;
  const double seconds = std::getenv("YUBI_BENCH_OVERLOAD_SECONDS")
                             ? std::atof(std::getenv("YUBI_BENCH_OVERLOAD_SECONDS"))
                             : 10.0;
  const std::string dir = std::filesystem::temp_directory_path() / "yubi_overload_bench";
  std::filesystem::create_directories(dir);
  const std::string cfg = dir + "/config.yaml";
  {
    std::ofstream out(cfg);
    out << "format: yubi.config/1\n"
        << "rig: " << RigFile(dir, cameras) << "\n"
        << "marker_set: " << YUBI_SOURCE_DIR << "/configs/markersets/two_finger.yaml\n"
        << "model: " << YUBI_SOURCE_DIR << "/configs/subjects/default.model.yaml\n"
        << "fps: " << fps << "\ncameras:\n";
    for (int i = 0; i < cameras; ++i) out << "  - {name: cam" << i << ", backend: synthetic}\n";
    out << "synthetic: {motion: free, subject: " << YUBI_SOURCE_DIR
        << "/configs/subjects/default.yaml, prerender: 16, "
           "stray_reflections: {static_per_camera: 2, moving: 1}}\n"
        << "server: {pub: 'inproc://overload-pub', ctl: 'inproc://overload-ctl'}\n";
  }
  for (auto _ : state) {
    ServiceOptions o;
    o.status_line = false;
    if (!shed) o.max_lag_ns = 0;
    Service service(Config::Load(cfg), o);
    ServiceStats a, b;
    double cpu_a = 0, cpu_b = 0;
    int64_t t_a = 0, t_b = 0;
    std::thread watcher([&] {
      std::this_thread::sleep_for(std::chrono::seconds(2));  // start-up and pre-rendering
      a = service.stats();
      cpu_a = CpuSeconds();
      t_a = MonotonicNs();
      std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
      b = service.stats();
      cpu_b = CpuSeconds();
      t_b = MonotonicNs();
      service.RequestStop();
    });
    service.Run();
    watcher.join();
    const double wall = (t_b - t_a) * 1e-9;
    state.counters["offered_sets_s"] = fps;
    state.counters["delivered_sets_s"] = (b.published - a.published) / wall;
    state.counters["dropped_sets_s"] = (b.dropped_sets - a.dropped_sets) / wall;
    state.counters["incomplete_sets_s"] = (b.incomplete_sets - a.incomplete_sets) / wall;
    state.counters["camera_frames_s"] = (b.camera_frames - a.camera_frames) / wall;
    state.counters["dropped_results_s"] = (b.dropped_results - a.dropped_results) / wall;
    // Over the last 4096 sets (or all of them): the end of the run.
    state.counters["latency_p50_ms"] = b.latency_p50_us / 1000.0;
    state.counters["latency_p99_ms"] = b.latency_p99_us / 1000.0;
    state.counters["latency_max_ms"] = b.latency_max_us / 1000.0;
    state.counters["cpu_cores"] = (cpu_b - cpu_a) / wall;
  }
}
BENCHMARK(BM_ServiceOverload)
    ->ArgNames({"cameras", "fps", "shed"})
    ->Args({6, 120, 1})
    ->Args({6, 240, 1})
    ->Args({6, 480, 1})
    ->Args({6, 960, 1})
    ->Args({6, 1920, 1})
    ->Args({12, 120, 1})
    ->Args({12, 240, 1})
    ->Args({12, 480, 1})
    ->Args({12, 960, 1})
    ->Args({12, 1920, 1})
    ->Args({6, 1920, 0})
    ->Args({12, 960, 0})
    ->Args({12, 1920, 0})
    ->Unit(benchmark::kSecond)
    ->Iterations(1);

}  // namespace
}  // namespace yubi
