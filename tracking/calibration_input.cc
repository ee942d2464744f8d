#include "tracking/calibration_input.h"

#include "util/error.h"
#include "util/progress.h"
#include "util/thread_pool.h"

namespace yubi {

WandSample FindWandInFrame(int64_t frame, const std::vector<const std::vector<Observation>*>& obs,
                           const Rig& rig, const WandGeometry& wand,
                           const WandFinderOptions& finder, std::vector<WandFinderStats>* stats) {
  WandSample s;
  s.frame = frame;
  std::vector<Eigen::Vector2d> pts;
  for (size_t c = 0; c < obs.size() && c < rig.cameras.size(); ++c) {
    if (obs[c] == nullptr) continue;
    pts.clear();
    for (const Observation& o : *obs[c]) pts.emplace_back(o.x, o.y);
    const auto found = FindWand(pts, rig.cameras[c], wand, finder, stats ? &(*stats)[c] : nullptr);
    if (found) s.views.push_back({static_cast<int>(c), *found});
  }
  return s;
}

std::vector<std::string> WandCollection::Problems(const Rig& rig, const WandGeometry& wand,
                                                  const WandFinderOptions& finder) const {
  std::vector<std::string> out;
  for (size_t c = 0; c < stats.size() && c < rig.cameras.size(); ++c) {
    const std::string p = DiagnoseWandFinder(rig.cameras[c].name, stats[c], wand, finder);
    if (!p.empty()) out.push_back(p);
  }
  return out;
}

WandCollection CollectWandSamples(const RecordingReader& rec, const Rig& rig,
                                  const WandGeometry& wand, const WandFinderOptions& finder,
                                  const RecordingObservationOptions& options) {
  WandCollection out;
  out.stats.resize(rig.cameras.size());
  out.source = ForEachRecordingFrame(
      rec, rig, options, [&](int64_t f, const std::vector<const std::vector<Observation>*>& obs) {
        ++out.frames;
        WandSample s = FindWandInFrame(f, obs, rig, wand, finder, &out.stats);
        if (s.views.size() >= 2) out.samples.push_back(std::move(s));
      });
  return out;
}

std::vector<std::vector<Eigen::Vector3d>> ReconstructRecordingPoints(
    const RecordingReader& rec, const Rig& rig, ReconstructionOptions ro,
    const RecordingObservationOptions& options, ObservationSource* used) {
  ro.volume_min = Eigen::Vector3d::Constant(-1e7);
  ro.volume_max = Eigen::Vector3d::Constant(1e7);
  ro.static_frames = 0;
  Reconstructor reconstructor(rig, ro);
  std::vector<std::vector<Eigen::Vector3d>> frames;
  std::vector<Point3D> points;
  const ObservationSource src = ForEachRecordingFrame(
      rec, rig, options, [&](int64_t, const std::vector<const std::vector<Observation>*>& obs) {
        reconstructor.Reconstruct(obs, &points);
        frames.emplace_back();
        for (const Point3D& p : points) frames.back().push_back(p.position);
      });
  if (used != nullptr) *used = src;
  return frames;
}

}  // namespace yubi
