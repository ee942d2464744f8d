#include <benchmark/benchmark.h>
#include <sys/resource.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <thread>

#include "server/service.h"

namespace yubi {
namespace {

double RssMb() {
  std::ifstream in("/proc/self/status");
  std::string key;
  while (in >> key) {
    if (key == "VmRSS:") {
      double kb;
      in >> kb;
      return kb / 1024;
    }
    in.ignore(1 << 20, '\n');
  }
  return 0;
}

double CpuSeconds() {
  rusage u;
  getrusage(RUSAGE_SELF, &u);
  return u.ru_utime.tv_sec + u.ru_utime.tv_usec * 1e-6 + u.ru_stime.tv_sec +
         u.ru_stime.tv_usec * 1e-6;
}

// The live service on six synthetic cameras at 1280×1024 and 240 Hz, frames pre-rendered (so that
// rendering is not what is measured), nine markers, a moving stray and two static reflections per
// camera. Runs YUBI_BENCH_SERVICE_SECONDS (default 60) seconds of frames.
void BM_ServiceSixCameras240Hz(benchmark::State& state) {
  const double seconds = std::getenv("YUBI_BENCH_SERVICE_SECONDS")
                             ? std::atof(std::getenv("YUBI_BENCH_SERVICE_SECONDS"))
                             : 60.0;
  const std::string dir = std::filesystem::temp_directory_path() / "yubi_service_bench";
  std::filesystem::create_directories(dir);
  const std::string cfg = dir + "/config.yaml";
  std::ofstream(cfg) << "format: yubi.config/1\n"
                     << "rig: " << YUBI_SOURCE_DIR << "/configs/demo_rig.yaml\n"
                     << "marker_set: " << YUBI_SOURCE_DIR << "/configs/markersets/two_finger.yaml\n"
                     << "model: " << YUBI_SOURCE_DIR << "/configs/models/noda-table1.yaml\n"
                     << "fps: 240\n"
                     << "synthetic: {motion: free, prerender: 48, "
                        "stray_reflections: {static_per_camera: 2, moving: 1}}\n"
                     << "server: {pub: 'inproc://bench-pub', ctl: 'inproc://bench-ctl'}\n";
  for (auto _ : state) {
    ServiceOptions o;
    o.frames = static_cast<int64_t>(seconds * 240);
    o.status_line = false;
    Service service(Config::Load(cfg), o);
    double rss_start = 0, rss_mid = 0;
    double cpu_start = 0, cpu_mid = 0;
    std::thread watcher([&] {
      std::this_thread::sleep_for(std::chrono::seconds(3));  // after start-up and pre-rendering
      rss_start = RssMb();
      cpu_start = CpuSeconds();
      std::this_thread::sleep_for(std::chrono::duration<double>(std::max(1.0, seconds / 2 - 3)));
      rss_mid = RssMb();
      cpu_mid = CpuSeconds();
    });
    const double t0 = CpuSeconds();
    service.Run();
    watcher.join();
    const ServiceStats s = service.stats();
    const double wall_mid = std::max(1.0, seconds / 2 - 3);
    state.counters["sets"] = static_cast<double>(s.published);
    state.counters["incomplete_sets"] = static_cast<double>(s.incomplete_sets);
    state.counters["dropped_results"] = static_cast<double>(s.dropped_results);
    state.counters["late"] = static_cast<double>(s.late);
    state.counters["latency_p50_us"] = static_cast<double>(s.latency_p50_us);
    state.counters["latency_p99_us"] = static_cast<double>(s.latency_p99_us);
    state.counters["latency_max_us"] = static_cast<double>(s.latency_max_us);
    state.counters["cpu_cores"] = (cpu_mid - cpu_start) / wall_mid;
    state.counters["rss_mb_start"] = rss_start;
    state.counters["rss_mb_end"] = RssMb();
    state.counters["rss_mb_mid"] = rss_mid;
    (void)t0;
  }
}
BENCHMARK(BM_ServiceSixCameras240Hz)->Unit(benchmark::kSecond)->Iterations(1);

}  // namespace
}  // namespace yubi
