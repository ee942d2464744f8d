#include <benchmark/benchmark.h>

#include <memory>
#include <opencv2/imgproc.hpp>

#include "sim/world.h"
#include "tracking/blob_detector.h"

namespace yubi {
namespace {

// 64 distinct 1280×1024 frames of the demo (nine markers, two static reflections and one moving
// stray per camera, default noise): more than the caches hold, as frames from a camera are.
const std::vector<std::vector<uint8_t>>& Frames() {
  static const std::vector<std::vector<uint8_t>> frames = [] {
    SimOptions o;
    o.motion.kind = MotionKind::kFree;
    o.render.static_strays_per_camera = 2;
    o.motion.moving_strays = 1;
    const SyntheticWorld world(Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml"),
                               o, 120);
    std::vector<std::vector<uint8_t>> f(64, std::vector<uint8_t>(1280 * 1024));
    for (int i = 0; i < 64; ++i) world.Render(i % 6, world.Truth(i * 17), f[i].data(), 1280);
    return f;
  }();
  return frames;
}

void BM_BlobDetect1280x1024(benchmark::State& state) {
  const auto& frames = Frames();
  BlobDetector det;
  std::vector<Observation> obs;
  size_t i = 0, blobs = 0;
  for (auto _ : state) {
    det.Detect(frames[i++ % frames.size()].data(), 1280, 1024, 1280, &obs);
    blobs += obs.size();
  }
  state.counters["blobs/frame"] = double(blobs) / state.iterations();
}
BENCHMARK(BM_BlobDetect1280x1024)->Unit(benchmark::kMicrosecond);

// Detection as a recording camera thread runs it: the marker regions of every frame copied out
// for the recorder (its compression and writing run on the recorder's thread).
void BM_BlobDetectWithRegions1280x1024(benchmark::State& state) {
  const auto& frames = Frames();
  BlobDetector det;
  std::vector<Observation> obs;
  size_t i = 0, bytes = 0;
  for (auto _ : state) {
    const uint8_t* img = frames[i++ % frames.size()].data();
    det.Detect(img, 1280, 1024, 1280, &obs);
    auto regions = std::make_shared<RegionFrame>();  // handed on, as the pipeline does
    det.ExtractRegions(img, 1280, 1024, 1280, 4, regions.get());
    bytes += regions->pixels.size();
    benchmark::DoNotOptimize(regions.get());
  }
  state.counters["region_bytes/frame"] = double(bytes) / state.iterations();
}
BENCHMARK(BM_BlobDetectWithRegions1280x1024)->Unit(benchmark::kMicrosecond);

// Replay from regions: an image painted with one frame's regions, detected with the recorded
// background and noise.
void BM_BlobDetectOnRegions1280x1024(benchmark::State& state) {
  const auto& frames = Frames();
  BlobDetector det;
  std::vector<Observation> obs;
  std::vector<RegionFrame> regions(frames.size());
  for (size_t k = 0; k < frames.size(); ++k) {
    det.Detect(frames[k].data(), 1280, 1024, 1280, &obs);
    det.ExtractRegions(frames[k].data(), 1280, 1024, 1280, 4, &regions[k]);
  }
  std::vector<uint8_t> image(1280 * 1024, 0);
  size_t i = 0, prev = 0;
  for (auto _ : state) {
    const size_t k = i++ % frames.size();
    regions[prev].Clear(image.data(), 1280, 1024, 1280, 0);
    regions[k].Paint(image.data(), 1280, 1024, 1280);
    det.DetectWithBackground(image.data(), 1280, 1024, 1280, regions[k].background,
                             regions[k].noise, &obs);
    prev = k;
  }
}
BENCHMARK(BM_BlobDetectOnRegions1280x1024)->Unit(benchmark::kMicrosecond);

// The baseline a user would write with OpenCV.
void BM_OpenCvThresholdComponents1280x1024(benchmark::State& state) {
  const auto& frames = Frames();
  cv::Mat bin, labels, stats, centroids;
  size_t i = 0, blobs = 0;
  for (auto _ : state) {
    const cv::Mat img(1024, 1280, CV_8UC1,
                      const_cast<uint8_t*>(frames[i++ % frames.size()].data()));
    cv::threshold(img, bin, 40, 255, cv::THRESH_BINARY);
    const int n = cv::connectedComponentsWithStats(bin, labels, stats, centroids, 8, CV_32S);
    blobs += n - 1;
    benchmark::DoNotOptimize(centroids.data);
  }
  state.counters["blobs/frame"] = double(blobs) / state.iterations();
}
BENCHMARK(BM_OpenCvThresholdComponents1280x1024)->Unit(benchmark::kMicrosecond);

// The floor: one pass that reads every pixel.
void BM_PlainScan1280x1024(benchmark::State& state) {
  const auto& frames = Frames();
  size_t i = 0;
  for (auto _ : state) {
    const uint8_t* p = frames[i++ % frames.size()].data();
    uint8_t m = 0;
    for (int k = 0; k < 1280 * 1024; ++k) m = std::max(m, p[k]);
    benchmark::DoNotOptimize(m);
  }
}
BENCHMARK(BM_PlainScan1280x1024)->Unit(benchmark::kMicrosecond);

}  // namespace
}  // namespace yubi
