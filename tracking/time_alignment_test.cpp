// Cameras that are not triggered together: a wand calibration and a reconstruction of moving
// markers on a synthetic rig whose cameras expose up to half a frame apart, with and without the
// use of the frames' timestamps.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>

#include <unistd.h>

#include "capture/frame_sync.h"
#include "sim/synth.h"
#include "sim/testing/calibration_testing.h"
#include "tracking/calibration_input.h"
#include "tracking/reconstruction.h"

namespace yubi {
namespace {

constexpr double kFps = 120;

// Offsets 0, 0.1, …, 0.5 of a frame period over the six cameras of the demo rig.
SimOptions WithOffsets(SimOptions sim, const Rig& rig, double max_fraction, double fps = kFps) {
  const size_t n = rig.cameras.size();
  for (size_t c = 0; c < n; ++c)
    sim.time_offsets_ms[rig.cameras[c].name] =
        max_fraction * 1e3 / fps * static_cast<double>(c) / static_cast<double>(n - 1);
  return sim;
}

// Camera c's blobs of frame f: the true projections at its own exposure time, plus noise.
std::vector<Observation> Blobs(const FrameTruth& t, size_t c, std::mt19937_64& rng,
                               double noise_px) {
  std::normal_distribution<double> noise(0, noise_px);
  std::vector<Observation> out;
  for (const MarkerView& v : t.views[c]) {
    if (!v.visible) continue;
    Observation o;
    o.x = static_cast<float>(v.uv.x() + noise(rng));
    o.y = static_cast<float>(v.uv.y() + noise(rng));
    o.area = 20;
    o.peak = 200;
    out.push_back(o);
  }
  return out;
}

// A recording of the world's wave as a live session writes it: each camera's frame timestamp and
// its blobs (no video).
void WriteBlobRecording(const SyntheticWorld& world, const std::string& dir, int frames,
                        double noise_px) {
  const Rig& rig = world.rig();
  SessionInfo info;
  info.fps = world.fps();
  for (const PinholeCamera& c : rig.cameras)
    info.cameras.push_back({c.name, c.width, c.height, "", ""});
  info.rig = rig;
  RecordingWriterOptions wo;
  wo.video = false;
  wo.overwrite = true;
  RecordingWriter writer(dir, info, wo);
  std::mt19937_64 rng(7);
  std::vector<RecordingWriter::CameraFrame> set(rig.cameras.size());
  for (int f = 0; f < frames; ++f) {
    const FrameTruth t = world.Truth(f);
    for (size_t c = 0; c < rig.cameras.size(); ++c) set[c].timestamp_ns = t.camera_timestamp_ns[c];
    writer.WriteFrameSet(f, set);
    for (size_t c = 0; c < rig.cameras.size(); ++c)
      writer.WriteBlobs(f, static_cast<int>(c), Blobs(t, c, rng, noise_px));
  }
  writer.Finish();
}

struct CalibrationFigures {
  WandCalibrationResult wand;
  testing::RigError error;  // after a similarity alignment of the camera centres
};

CalibrationFigures CalibrateFrom(const std::string& dir, const Rig& truth, TimeAlignment a,
                                 int step) {
  const RecordingReader rec = RecordingReader::Open(dir);
  RecordingObservationOptions ro;
  ro.source = ObservationSource::kBlobs;
  ro.time_alignment = a;
  ro.frame_step = step;
  WandCalibrationOptions wo;
  const Rig start = testing::IntrinsicsOnly(truth);
  const WandCollection wc = CollectWandSamples(rec, start, wo.wand, WandFinderOptions(), ro);
  CalibrationFigures f;
  f.wand = CalibrateWand(start, wc.samples, wo);
  if (f.wand.verdict != Verdict::kBad)
    f.error = testing::CompareRigs(testing::AlignBySimilarity(f.wand.rig, truth), truth);
  std::printf(
      "  %zu samples, wand length error std %.3f mm (mean %+.3f), rms %.3f px, "
      "camera centre error max %.3f mm, verdict %s\n",
      wc.samples.size(), f.wand.length_error_std_mm, f.wand.length_error_mean_mm, f.wand.rms_px,
      f.error.max_centre_mm, VerdictName(f.wand.verdict));
  return f;
}

struct CalibrationCases {
  CalibrationFigures together, naive, interpolated, tolerance, together_interpolated;
};

// A 10 s wand wave recorded by the demo rig triggered together and with its cameras 0 … ½ frame
// apart, calibrated every way. A world at a lower frame rate is the same wave moving faster
// between frames.
CalibrationCases CalibrateEveryWay(double fps, int step, uint64_t seed) {
  const Rig truth = testing::ConfigRig("demo_rig.yaml");
  SimOptions sim;
  sim.motion.kind = MotionKind::kWand;
  sim.motion.seed = seed;
  const int frames = static_cast<int>(10 * fps);
  const std::string base = ::testing::TempDir() + "/yubi_time_alignment_" +
                           std::to_string(getpid()) + "_" + std::to_string(seed);
  const std::string together = base + "_together", apart = base + "_apart";
  WriteBlobRecording(SyntheticWorld(truth, sim, fps), together, frames, 0.05);
  WriteBlobRecording(SyntheticWorld(truth, WithOffsets(sim, truth, 0.5, fps), fps), apart, frames,
                     0.05);
  CalibrationCases r;
  std::printf("triggered together:\n");
  r.together = CalibrateFrom(together, truth, TimeAlignment::kNone, step);
  std::printf("up to half a frame apart, taken as simultaneous:\n");
  r.naive = CalibrateFrom(apart, truth, TimeAlignment::kNone, step);
  std::printf("up to half a frame apart, interpolated to the frame set's time:\n");
  r.interpolated = CalibrateFrom(apart, truth, TimeAlignment::kInterpolate, step);
  std::printf("up to half a frame apart, paired within 1 ms:\n");
  r.tolerance = CalibrateFrom(apart, truth, TimeAlignment::kTolerance, step);
  std::printf("triggered together, interpolated:\n");
  r.together_interpolated = CalibrateFrom(together, truth, TimeAlignment::kInterpolate, step);
  std::filesystem::remove_all(together);
  std::filesystem::remove_all(apart);
  return r;
}

void ExpectInterpolationRecoversTheRig(const CalibrationCases& r) {
  ASSERT_NE(r.together.wand.verdict, Verdict::kBad);
  ASSERT_NE(r.interpolated.wand.verdict, Verdict::kBad) << r.interpolated.wand.ToText();
  EXPECT_LE(r.together.wand.length_error_std_mm, 0.1);
  EXPECT_LE(r.together.error.max_centre_mm, 0.5);
  // Interpolated: within the figures a triggered rig's wand calibration is held to (wand length
  // std 0.1 mm, camera centres 0.5 mm), far better than taken as simultaneous.
  EXPECT_EQ(r.interpolated.wand.verdict, Verdict::kGood) << r.interpolated.wand.ToText();
  EXPECT_LE(r.interpolated.wand.length_error_std_mm, 0.1);
  EXPECT_LE(r.interpolated.error.max_centre_mm, 0.5);
  if (r.naive.wand.verdict != Verdict::kBad) {
    EXPECT_GE(r.naive.wand.length_error_std_mm, 3 * r.interpolated.wand.length_error_std_mm);
    EXPECT_GE(r.naive.error.max_centre_mm, 10 * r.interpolated.error.max_centre_mm);
  }
  // Pairing within 1 ms of the earliest camera never links the cameras more than 1 ms after it.
  EXPECT_EQ(r.tolerance.wand.verdict, Verdict::kBad);
  // A triggered rig's recording: interpolation has nothing to move.
  EXPECT_NEAR(r.together_interpolated.wand.length_error_std_mm, r.together.wand.length_error_std_mm,
              1e-9);
}

TEST(TimeAlignment, WandCalibrationFromInterpolatedObservationsRecoversTheRig) {
  ExpectInterpolationRecoversTheRig(CalibrateEveryWay(kFps, 2, 31));
}

// The same wave four times as fast between frames (about 1 m/s at its fastest at 120 Hz).
TEST(TimeAlignment, FastWandWave) {
  ExpectInterpolationRecoversTheRig(CalibrateEveryWay(30, 1, 33));
}

// The ground truth of a synthetic recording of free-running cameras, projected for calibration:
// each camera sees the markers where they were at its own exposure, and interpolation brings them
// back to the frame's time.
TEST(TimeAlignment, TruthOfASyntheticRecordingIsSeenAtEachCamerasTime) {
  const Rig truth = testing::ConfigRig("demo_rig.yaml");
  SimOptions sim;
  sim.motion.kind = MotionKind::kWand;
  sim.motion.seed = 34;
  const SyntheticWorld world(truth, WithOffsets(sim, truth, 0.5), kFps);
  const std::string dir =
      ::testing::TempDir() + "/yubi_time_alignment_truth_" + std::to_string(getpid());
  SynthOptions so;
  so.seconds = 0.5;
  so.video = false;
  so.overwrite = true;
  WriteSyntheticRecording(world, dir, so);
  const RecordingReader rec = RecordingReader::Open(dir);
  // The largest distance from each observation to the nearest of the given projections (px).
  auto worst = [&](const std::vector<const std::vector<Observation>*>& obs,
                   const std::vector<std::vector<MarkerView>>& views, int* compared) {
    double w = 0;
    for (size_t c = 0; c < obs.size(); ++c) {
      if (!obs[c]) continue;
      for (const Observation& o : *obs[c]) {
        double best = 1e300;
        for (const MarkerView& v : views[c])
          if (v.visible) best = std::min(best, (v.uv - Eigen::Vector2d(o.x, o.y)).norm());
        w = std::max(w, best);
        ++*compared;
      }
    }
    return w;
  };
  RecordingObservationOptions ro;
  ro.source = ObservationSource::kTruth;
  double own = 0, own_vs_nominal = 0, aligned = 0;
  int n_own = 0, n_aligned = 0, n_dummy = 0;
  ForEachRecordingFrame(rec, truth, ro, [&](int64_t f, const auto& obs) {
    const FrameTruth t = world.Truth(f);
    own = std::max(own, worst(obs, t.views, &n_own));
    // What the cameras would see of the frame's own scene (triggered together).
    own_vs_nominal =
        std::max(own_vs_nominal, worst(obs, world.TruthOf(f, t.scene).views, &n_dummy));
  });
  ro.time_alignment = TimeAlignment::kInterpolate;
  ForEachRecordingFrame(rec, truth, ro, [&](int64_t f, const auto& obs) {
    if (f == 0) return;  // no previous frame to interpolate from
    aligned =
        std::max(aligned, worst(obs, world.TruthOf(f, world.Truth(f).scene).views, &n_aligned));
  });
  std::printf(
      "truth projected at each camera's time: %.4f px from its own view, %.3f px from the "
      "frame's; interpolated to the frame's time: %.4f px from it\n",
      own, own_vs_nominal, aligned);
  EXPECT_GT(n_own, 1000);
  EXPECT_GT(n_aligned, 1000);
  EXPECT_LE(own, 0.02);
  EXPECT_GE(own_vs_nominal, 0.3);  // the offsets matter at this speed
  EXPECT_LE(aligned, 0.02);
  std::filesystem::remove_all(dir);
}

// Reconstruction of a moving wand seen by free-running cameras: frame sets from the timestamps
// (FrameSync), reconstructed with the true rig, each point against the true marker at the set's
// time.
struct ReconstructionFigures {
  double rms_mm = 0, max_mm = 0;
  int64_t points = 0, sets = 0, complete = 0;
};

ReconstructionFigures ReconstructLive(const SyntheticWorld& world, FrameSyncOptions so,
                                      int frames) {
  const Rig& rig = world.rig();
  const int n = static_cast<int>(rig.cameras.size());
  // Results arrive in the order of their exposure, each a few ms after it (detection), shuffled
  // by up to 1 ms.
  struct Arrival {
    int64_t at;
    CameraResult r;
  };
  std::vector<Arrival> arrivals;
  std::mt19937_64 rng(3);
  std::uniform_int_distribution<int64_t> delay(2000000, 3000000);
  const int64_t epoch = 1000000000;
  for (int f = 0; f < frames; ++f) {
    const FrameTruth t = world.Truth(f);
    for (int c = 0; c < n; ++c) {
      CameraResult r;
      r.camera = c;
      r.frame_id = static_cast<uint64_t>(f);
      r.device_timestamp_ns = epoch + t.camera_timestamp_ns[c];
      r.blobs = Blobs(t, c, rng, 0.05);
      arrivals.push_back({r.device_timestamp_ns + delay(rng), std::move(r)});
    }
  }
  std::stable_sort(arrivals.begin(), arrivals.end(),
                   [](const Arrival& a, const Arrival& b) { return a.at < b.at; });
  FrameSync sync(n, so);
  std::vector<FrameSet> sets;
  for (Arrival& a : arrivals) {
    a.r.arrival_ns = a.at;
    sync.Add(std::move(a.r), a.at);
    sync.Collect(a.at, &sets);
  }
  sync.Flush(&sets);

  ReconstructionOptions ro;
  ro.static_frames = 0;
  ro.volume_min = Eigen::Vector3d::Constant(-1e7);
  ro.volume_max = Eigen::Vector3d::Constant(1e7);
  Reconstructor rec(rig, ro);
  std::vector<const std::vector<Observation>*> ptrs(n);
  std::vector<Point3D> points;
  ReconstructionFigures out;
  double sum2 = 0;
  for (const FrameSet& s : sets) {
    ++out.sets;
    out.complete += s.present == n;
    for (int c = 0; c < n; ++c) ptrs[c] = s.cameras[c] ? &s.cameras[c]->blobs : nullptr;
    rec.Reconstruct(ptrs, &points);
    // The set's time: the frame's nominal time in id mode (the set's frame number), the set's
    // common time by timestamps.
    const double t = so.mode == FrameSyncOptions::Mode::kFrameId ? s.frame / world.fps()
                                                                 : (s.timestamp_ns - epoch) * 1e-9;
    const Scene scene = world.motion().At(t);
    for (const Point3D& p : points) {
      double best = 1e300;
      for (const SceneMarker& m : scene.markers)
        best = std::min(best, (p.position - m.position).norm());
      if (best > 20) continue;  // not a wand marker (a ghost): counted by the tests elsewhere
      sum2 += best * best;
      out.max_mm = std::max(out.max_mm, best);
      ++out.points;
    }
  }
  out.rms_mm = out.points > 0 ? std::sqrt(sum2 / out.points) : 0;
  return out;
}

TEST(TimeAlignment, ReconstructionOfAMovingWandUsesTheSetsTime) {
  const Rig truth = testing::ConfigRig("demo_rig.yaml");
  SimOptions sim;
  sim.motion.kind = MotionKind::kWand;
  sim.motion.seed = 32;
  const int frames = 2 * static_cast<int>(kFps);
  const SyntheticWorld together(truth, sim, kFps);
  const SyntheticWorld apart(truth, WithOffsets(sim, truth, 0.5), kFps);

  FrameSyncOptions by_id;  // today's pairing: one frame id per camera, taken as simultaneous
  by_id.deadline_ns = 30000000;
  FrameSyncOptions by_time = by_id;
  by_time.mode = FrameSyncOptions::Mode::kTimestamp;
  by_time.use_device_timestamps = true;
  by_time.tolerance_ns = static_cast<int64_t>(0.75e9 / kFps);
  FrameSyncOptions interpolated = by_time;
  interpolated.interpolate = true;

  const ReconstructionFigures ref = ReconstructLive(together, by_id, frames);
  const ReconstructionFigures naive_id = ReconstructLive(apart, by_id, frames);
  const ReconstructionFigures naive_ts = ReconstructLive(apart, by_time, frames);
  const ReconstructionFigures interp = ReconstructLive(apart, interpolated, frames);
  auto print = [](const char* what, const ReconstructionFigures& f) {
    std::printf("%-58s 3-D error rms %.3f mm, max %.3f mm (%lld points, %lld/%lld sets complete)\n",
                what, f.rms_mm, f.max_mm, static_cast<long long>(f.points),
                static_cast<long long>(f.complete), static_cast<long long>(f.sets));
  };
  print("triggered together, by frame id:", ref);
  print("up to half a frame apart, by frame id:", naive_id);
  print("up to half a frame apart, by timestamp:", naive_ts);
  print("up to half a frame apart, by timestamp, interpolated:", interp);

  // Every set whole: the timestamps pair one frame of each camera, whichever arrives first.
  EXPECT_EQ(naive_ts.complete, naive_ts.sets);
  EXPECT_EQ(interp.complete, interp.sets);
  EXPECT_NEAR(static_cast<double>(interp.sets), frames, 1);
  // Interpolated to the set's time the error is near the triggered rig's and far below the rest.
  EXPECT_LE(interp.rms_mm, 0.3);
  EXPECT_LE(interp.rms_mm, 2.0 * ref.rms_mm + 0.05);
  EXPECT_GE(naive_id.rms_mm, 4 * interp.rms_mm);
  EXPECT_GE(naive_ts.rms_mm, 4 * interp.rms_mm);
  EXPECT_GE(interp.points, ref.points * 95 / 100);
}

}  // namespace
}  // namespace yubi
