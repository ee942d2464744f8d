#include <benchmark/benchmark.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <memory>
#include <random>
#include <vector>

#include "capture/video.h"

namespace yubi {
namespace {

// 32 frames like a marker camera's, 1280×1024: a dark background (grey 8) with Gaussian sensor
// noise (σ 2) and a dozen bright discs, in an FFV1 video encoded with 4 slices (as a recorder's
// encoder with 2 slice threads writes it). Noise is what FFV1 spends its time on.
const std::string& Ffv1File() {
  static const std::string path = [] {
    const std::string p = (std::filesystem::temp_directory_path() /
                           ("yubi_video_bench_" + std::to_string(getpid()) + ".mkv"))
                              .string();
    std::mt19937 rng(7);
    std::normal_distribution<double> noise(8, 2);
    std::uniform_real_distribution<double> where(20, 1000);
    VideoWriter w(p, 1280, 1024, 240, 2);
    std::vector<uint8_t> img(1280 * 1024);
    for (int f = 0; f < 32; ++f) {
      for (auto& v : img) v = static_cast<uint8_t>(std::clamp(std::lround(noise(rng)), 0L, 255L));
      for (int k = 0; k < 12; ++k) {
        const double cx = where(rng) * 1.25, cy = where(rng);
        for (int y = -6; y <= 6; ++y)
          for (int x = -6; x <= 6; ++x)
            if (x * x + y * y <= 30)
              img[static_cast<size_t>(cy + y) * 1280 + static_cast<size_t>(cx + x)] = 230;
      }
      w.Write(img.data(), 1280);
    }
    w.Close();
    return p;
  }();
  return path;
}

// Decoding one camera's FFV1 video, with `threads` slice threads: frames/s of one camera's replay.
void BM_Ffv1Decode1280x1024(benchmark::State& state) {
  const std::string& path = Ffv1File();
  const int threads = static_cast<int>(state.range(0));
  std::vector<uint8_t> img(1280 * 1024);
  auto reader = std::make_unique<VideoReader>(path, threads);
  for (auto _ : state) {
    if (!reader->Read(img.data())) {
      state.PauseTiming();
      reader = std::make_unique<VideoReader>(path, threads);
      state.ResumeTiming();
      reader->Read(img.data());
    }
    benchmark::DoNotOptimize(img.data());
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK(BM_Ffv1Decode1280x1024)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace
}  // namespace yubi
