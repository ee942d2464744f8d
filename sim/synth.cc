#include "sim/synth.h"

#include <cmath>

#include "util/progress.h"
#include "util/thread_pool.h"

namespace yubi {

SynthSummary WriteSyntheticRecording(const SyntheticWorld& world, const std::string& dir,
                                     const SynthOptions& options) {
  const Rig& rig = world.rig();
  SessionInfo info;
  info.fps = world.fps();
  for (const PinholeCamera& c : rig.cameras)
    info.cameras.push_back({c.name, c.width, c.height, "", ""});
  info.rig = rig;
  info.marker_set = IsHandMotion(world.options().motion.kind) ? options.marker_set : "";
  info.source["kind"] = "synthetic";
  info.source["motion"] = MotionName(world.options().motion.kind);
  info.source["seed"] = std::to_string(world.options().motion.seed);

  RecordingWriterOptions wopt;
  wopt.video = options.video;
  wopt.codec = options.codec;
  wopt.overwrite = options.overwrite;
  wopt.encoder_threads = options.threads;
  RecordingWriter writer(dir, info, wopt);

  const int64_t n = std::max<int64_t>(1, std::llround(options.seconds * world.fps()));
  const size_t n_cam = rig.cameras.size();
  std::vector<std::vector<uint8_t>> images(n_cam);
  for (size_t c = 0; c < n_cam; ++c)
    images[c].resize(static_cast<size_t>(rig.cameras[c].width) * rig.cameras[c].height);
  ThreadPool pool(std::max(1, options.threads));
  Progress progress("synth " + dir, n);
  SynthSummary summary;
  std::vector<TruthRow> truth_rows;
  for (int64_t f = 0; f < n; ++f) {
    const FrameTruth truth = world.Truth(f);
    if (options.video) {
      pool.ParallelFor(static_cast<int>(n_cam), [&](int c) {
        if (!truth.dropped[c]) world.Render(c, truth, images[c].data(), rig.cameras[c].width);
      });
    }
    std::vector<RecordingWriter::CameraFrame> set(n_cam);
    for (size_t c = 0; c < n_cam; ++c) {
      set[c].timestamp_ns = truth.camera_timestamp_ns[c];
      set[c].dropped = truth.dropped[c];
      set[c].image = (options.video && !truth.dropped[c]) ? images[c].data() : nullptr;
      set[c].stride = rig.cameras[c].width;
      summary.dropped += truth.dropped[c] ? 1 : 0;
    }
    writer.WriteFrameSet(f, set);
    truth_rows.clear();
    for (size_t m = 0; m < truth.scene.markers.size(); ++m) {
      TruthRow row;
      row.frame = f;
      row.timestamp_ns = truth.timestamp_ns;
      row.label = truth.scene.markers[m].label;
      row.position = truth.scene.markers[m].position;
      row.visible_cameras = truth.VisibleCameras(m, rig);
      summary.marker_views += static_cast<int64_t>(row.visible_cameras.size());
      truth_rows.push_back(std::move(row));
    }
    writer.WriteTruth(truth_rows);
    summary.frames = f + 1;
    progress.Update(f + 1);
  }
  progress.Finish();
  writer.Finish();
  return summary;
}

}  // namespace yubi
