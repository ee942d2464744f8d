#include <benchmark/benchmark.h>

#include "calibration/rig.h"

namespace yubi {
namespace {

void BM_CameraProject(benchmark::State& state) {
  const Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  const PinholeCamera& cam = rig.cameras[0];
  Eigen::Vector3d p(10, 150, -20);
  Eigen::Vector2d uv;
  for (auto _ : state) {
    cam.Project(p, &uv);
    benchmark::DoNotOptimize(uv);
    p.x() += 1e-6;
  }
}
BENCHMARK(BM_CameraProject);

void BM_CameraUndistort(benchmark::State& state) {
  const Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml");
  const PinholeCamera& cam = rig.cameras[0];
  Eigen::Vector2d uv(1100.3, 900.7);
  for (auto _ : state) {
    auto xy = cam.NormalizedFromPixel(uv);
    benchmark::DoNotOptimize(xy);
    uv.x() += 1e-6;
  }
}
BENCHMARK(BM_CameraUndistort);

}  // namespace
}  // namespace yubi
