#include "sim/synthetic_camera.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "capture/acquisition.h"
#include "capture/frame_sync.h"
#include "capture/playback/playback_camera.h"
#include "capture/testing/camera_conformance.h"
#include "sim/synth.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

Rig SmallRig() {
  return Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml").Scaled(0.25);
}

std::shared_ptr<SyntheticWorld> World(double drop = 0) {
  SimOptions o;
  o.motion.kind = MotionKind::kGrasp;
  o.render.drop_probability = drop;
  return std::make_shared<SyntheticWorld>(SmallRig(), o, 120);
}

SyntheticCameraOptions Unpaced() {
  SyntheticCameraOptions o;
  o.paced = false;
  return o;
}

TEST(SyntheticCamera, StatesAndPixels) {
  auto world = World();
  SyntheticCamera cam(world, 2, Unpaced());
  Frame f;
  EXPECT_FALSE(cam.Start().ok);  // not configured
  EXPECT_NE(cam.Start().message.find("Start not allowed while closed"), std::string::npos);
  ASSERT_TRUE(cam.Open().ok);
  CameraSettings bad;
  bad.format = PixelFormat::kYuyv;
  EXPECT_FALSE(cam.Configure(bad).ok);
  ASSERT_TRUE(cam.Configure(CameraSettings()).ok);
  EXPECT_EQ(cam.actual().width, 320);
  ASSERT_TRUE(cam.Start().ok);
  std::vector<uint8_t> expected(320 * 256);
  for (uint64_t k = 0; k < 5; ++k) {
    ASSERT_EQ(cam.Grab(100, &f), GrabStatus::kFrame);
    EXPECT_EQ(f.frame_id, k);
    EXPECT_EQ(f.device_timestamp_ns, static_cast<int64_t>(std::llround(k * 1e9 / 120)));
    world->Render(2, world->Truth(k), expected.data(), 320);
    EXPECT_EQ(0, std::memcmp(f.pixels, expected.data(), expected.size()));
  }
  EXPECT_TRUE(cam.Stop().ok);
  EXPECT_EQ(cam.Grab(10, &f), GrabStatus::kStopped);
}

TEST(SyntheticCamera, DroppedFramesSkipIds) {
  auto world = World(0.2);
  SyntheticCamera cam(world, 0, Unpaced());
  ASSERT_TRUE(cam.Open() && cam.Configure(CameraSettings()) && cam.Start());
  Frame f;
  uint64_t last = 0;
  int gaps = 0;
  for (int k = 0; k < 100; ++k) {
    ASSERT_EQ(cam.Grab(100, &f), GrabStatus::kFrame);
    EXPECT_FALSE(world->Truth(f.frame_id).dropped[0]);
    if (k > 0 && f.frame_id != last + 1) ++gaps;
    last = f.frame_id;
  }
  EXPECT_GT(gaps, 5);
}

// A camera with a time offset exposes each frame that much later: its timestamps say so, and it
// sees the motion where it is then.
TEST(SyntheticCamera, AReaderThatFallsBehindLosesFramesNotTime) {
  // Like a real camera whose buffers are full: the frames not taken are gone, the next is the
  // newest.
  auto world = World();
  SyntheticCamera cam(world, 0, SyntheticCameraOptions());
  ASSERT_TRUE(cam.Open().ok);
  ASSERT_TRUE(cam.Configure(CameraSettings()).ok);  // 8 buffers
  ASSERT_TRUE(cam.Start().ok);
  Frame f;
  ASSERT_EQ(cam.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(f.frame_id, 0u);
  ASSERT_EQ(cam.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_EQ(f.frame_id, 1u);                                    // in time: the next frame
  std::this_thread::sleep_for(std::chrono::milliseconds(300));  // 36 frame periods at 120 Hz
  ASSERT_EQ(cam.Grab(100, &f), GrabStatus::kFrame);
  EXPECT_GE(f.frame_id, 36u);
  EXPECT_LE(f.frame_id, 60u);  // (a loaded machine may sleep longer)
}

TEST(SyntheticCamera, RepeatedFaultsComeBackEveryPeriod) {
  auto world = World();
  SyntheticCameraOptions o;
  o.faults.unplug_at_s = 0.05;
  o.faults.unplug_for_s = 0.1;
  o.faults.repeat_every_s = 0.3;
  SyntheticCamera cam(world, 1, o);
  ASSERT_TRUE(cam.Open().ok);
  ASSERT_TRUE(cam.Configure(CameraSettings()).ok);
  ASSERT_TRUE(cam.Start().ok);
  const int64_t start = MonotonicNs();
  int losses = 0, frames_between = 0;
  bool lost = false;
  Frame f;
  while (MonotonicNs() - start < 900000000LL) {  // unplugged at 0.05, 0.35 and 0.65 s
    if (lost) {
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
      if (cam.Reopen().ok && cam.Start().ok) lost = false;
      continue;
    }
    const GrabStatus g = cam.Grab(20, &f);
    if (g == GrabStatus::kLost) {
      ++losses;
      lost = true;
    }
    frames_between += g == GrabStatus::kFrame;
  }
  EXPECT_EQ(losses, 3);
  EXPECT_GT(frames_between, 50);  // 0.6 s of the 0.9 s at 120 Hz
}

TEST(SyntheticCamera, ACycledWorldPlaysForwardsThenBackwardsWithoutAJump) {
  const int64_t n = 5;
  std::vector<int64_t> shown;
  for (int64_t k = 0; k < 22; ++k) shown.push_back(CycledWorldFrame(k, n));
  EXPECT_EQ(shown, (std::vector<int64_t>{0, 1, 2, 3, 4, 4, 3, 2, 1, 0, 0,
                                         1, 2, 3, 4, 4, 3, 2, 1, 0, 0, 1}));
  for (size_t k = 1; k < shown.size(); ++k) EXPECT_LE(std::abs(shown[k] - shown[k - 1]), 1);
  EXPECT_EQ(CycledWorldFrame(123, 0), 123);  // no period: the world's own frames
}

TEST(SyntheticCamera, TimeOffsetShiftsExposureAndTimestamps) {
  SimOptions o;
  o.motion.kind = MotionKind::kWand;
  o.time_offsets_ms["cam3"] = 4.0;
  auto world = std::make_shared<SyntheticWorld>(SmallRig(), o, 120);
  SimOptions plain = o;
  plain.time_offsets_ms.clear();
  const SyntheticWorld still(SmallRig(), plain, 120);
  SyntheticCamera cam(world, 3, Unpaced());
  ASSERT_TRUE(cam.Open() && cam.Configure(CameraSettings()) && cam.Start());
  Frame f;
  for (int64_t k = 0; k < 4; ++k) {
    ASSERT_EQ(cam.Grab(100, &f), GrabStatus::kFrame);
    EXPECT_EQ(f.device_timestamp_ns, std::llround(k * 1e9 / 120) + 4000000);
    const FrameTruth t = world->Truth(k);
    EXPECT_EQ(t.camera_timestamp_ns[3], f.device_timestamp_ns);
    EXPECT_EQ(t.camera_timestamp_ns[0], t.timestamp_ns);
    // cam3's views are the motion at its own time; the others' and the truth's at the frame's.
    const FrameTruth at = still.TruthOf(k, world->motion().At(f.device_timestamp_ns * 1e-9));
    const FrameTruth nominal = still.Truth(k);
    for (size_t m = 0; m < t.scene.markers.size(); ++m) {
      EXPECT_EQ(t.scene.markers[m].position, nominal.scene.markers[m].position);
      EXPECT_EQ(t.views[3][m].uv, at.views[3][m].uv);
      EXPECT_EQ(t.views[0][m].uv, nominal.views[0][m].uv);
      EXPECT_NE(t.views[3][m].uv, nominal.views[3][m].uv);
    }
  }
  // Offsets name rig cameras and stay within a frame period.
  SimOptions bad = o;
  bad.time_offsets_ms["cam9"] = 1.0;
  EXPECT_THROW(SyntheticWorld(SmallRig(), bad, 120), InputError);
  bad = o;
  bad.time_offsets_ms["cam1"] = 8.4;
  try {
    SyntheticWorld w(SmallRig(), bad, 120);
    ADD_FAILURE() << "an offset of more than a frame period was taken";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("time_offsets_ms.cam1"), std::string::npos) << e.what();
  }
}

// A synthetic recording of free-running cameras carries each camera's own timestamps.
TEST(SyntheticRecording, FramesCarryTheCamerasTimeOffsets) {
  SimOptions o;
  o.motion.kind = MotionKind::kWand;
  o.time_offsets_ms["cam1"] = 2.5;
  const SyntheticWorld world(SmallRig(), o, 120);
  const std::string dir = fs::temp_directory_path() / ("yubi_offsets_" + std::to_string(getpid()));
  SynthOptions so;
  so.seconds = 0.05;
  so.video = false;
  so.overwrite = true;
  WriteSyntheticRecording(world, dir, so);
  const RecordingReader rec = RecordingReader::Open(dir);
  int checked = 0;
  for (const FrameRow& r : rec.rows()) {
    const int64_t nominal = std::llround(r.frame * 1e9 / 120);
    EXPECT_EQ(r.timestamp_ns, nominal + (r.camera == 1 ? 2500000 : 0))
        << r.frame << " " << r.camera;
    ++checked;
  }
  EXPECT_EQ(checked, 6 * 6);
  for (const auto& frame : rec.ReadTruth())
    for (const TruthRow& t : frame) EXPECT_EQ(t.timestamp_ns, std::llround(t.frame * 1e9 / 120));
  fs::remove_all(dir);
}

// Six paced cameras on their own threads, grouped into frame sets.
TEST(Acquisition, SixCamerasStreamAndAnUnpluggedOneRejoins) {
#ifdef YUBI_SANITIZED
  GTEST_SKIP() << "real-time test: six cameras rendering at 120 Hz are too slow under a sanitizer";
#endif
  auto world = World();
  ResultQueue queue(6, 16);
  std::vector<std::unique_ptr<AcquisitionThread>> threads;
  // Frame 0 together, as the pipeline's cameras (not each at its own start: a loaded machine may
  // start them frames apart).
  const int64_t epoch = MonotonicNs() + 20000000;
  for (int c = 0; c < 6; ++c) {
    SyntheticCameraOptions o;
    o.epoch_ns = epoch;
    if (c == 4) {
      o.faults.unplug_at_s = 0.3;
      o.faults.unplug_for_s = 0.3;
    }
    auto cam = std::make_unique<SyntheticCamera>(world, c, o);
    cam->set_index(c);
    AcquisitionOptions ao;
    ao.reopen_interval_ms = 50;
    threads.push_back(std::make_unique<AcquisitionThread>(
        std::move(cam),
        [](const Frame& f, CameraResult* r) {
          // A full-frame scan: count bright pixels.
          int bright = 0;
          for (int i = 0; i < f.width * f.height; ++i) bright += f.pixels[i] > 100;
          r->blobs.resize(bright > 0 ? 1 : 0);
        },
        &queue, ao));
  }
  for (auto& t : threads) ASSERT_TRUE(t->Start().ok);
  FrameSyncOptions so;
  so.absent_after_ns = 100000000;
  FrameSync sync(6, so);
  std::vector<FrameSet> sets;
  std::vector<CameraResult> got;
  bool saw_lost = false;
  const int64_t end = MonotonicNs() + 1200000000LL;
  while (MonotonicNs() < end) {
    got.clear();
    queue.PopAll(10000000, &got);
    const int64_t now = MonotonicNs();
    for (auto& r : got) sync.Add(std::move(r), now);
    sync.Collect(now, &sets);
    saw_lost = saw_lost || threads[4]->stats().state == CameraState::kLost;
  }
  for (auto& t : threads) t->Stop();
  EXPECT_TRUE(saw_lost);
  EXPECT_EQ(threads[4]->stats().lost, 1u);
  // About 1.2 s × 120 Hz frame sets, in order.
  EXPECT_GT(sets.size(), 120u);
  for (size_t i = 1; i < sets.size(); ++i) EXPECT_GT(sets[i].frame, sets[i - 1].frame);
  int full = 0, five_of_six_immediately = 0, after_rejoin = 0;
  for (const FrameSet& s : sets) {
    full += s.present == 6;
    five_of_six_immediately += (s.present == 5 && s.expected == 5);
    after_rejoin += (s.frame > 120 * 0.75 && s.present == 6);
  }
  EXPECT_GT(five_of_six_immediately, 10);  // the others go on without waiting
  EXPECT_GT(after_rejoin, 30);             // and camera 4 rejoins
  EXPECT_GT(full, 80);
  for (int c = 0; c < 6; ++c) {
    const CameraStats st = threads[c]->stats();
    EXPECT_EQ(st.dropped, 0u) << c;
    EXPECT_GT(st.frames, c == 4 ? 60u : 130u) << c;
  }
}

TEST(Acquisition, SlowConsumerCostsDroppedResultsNotCameraRate) {
#ifdef YUBI_SANITIZED
  GTEST_SKIP() << "real-time test: six cameras rendering at 120 Hz are too slow under a sanitizer";
#endif
  auto world = World();
  ResultQueue queue(1, 4);
  auto cam = std::make_unique<SyntheticCamera>(world, 0, SyntheticCameraOptions());
  AcquisitionThread t(std::move(cam), nullptr, &queue, AcquisitionOptions());
  ASSERT_TRUE(t.Start().ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // nobody reads
  t.Stop();
  const CameraStats st = t.stats();
  EXPECT_GT(st.frames, 50u);             // the camera kept its rate (~60 frames in 0.5 s)
  EXPECT_GE(st.dropped, st.frames - 4);  // all but the newest four were dropped
}

TEST(Playback, ReplaysARecordingFrameExact) {
  auto world = World(0.05);
  const fs::path dir = fs::temp_directory_path() / ("yubi_playback_" + std::to_string(getpid()));
  fs::remove_all(dir);
  SynthOptions so;
  so.seconds = 0.25;
  WriteSyntheticRecording(*world, dir.string(), so);
  auto rec = std::make_shared<const RecordingReader>(RecordingReader::Open(dir.string()));
  PlaybackCamera cam(rec, 3, {.paced = false, .loop = true});
  ASSERT_TRUE(cam.Open() && cam.Configure(CameraSettings()) && cam.Start());
  Frame f;
  std::vector<uint8_t> expected(320 * 256);
  int n = 0;
  uint64_t last = 0;
  while (n < 45) {  // 30 frames a loop: runs into the second loop
    ASSERT_EQ(cam.Grab(100, &f), GrabStatus::kFrame);
    const int64_t frame = static_cast<int64_t>(f.frame_id % 30);
    const FrameTruth t = world->Truth(frame);
    EXPECT_FALSE(t.dropped[3]);
    EXPECT_EQ(f.device_timestamp_ns, t.timestamp_ns);
    world->Render(3, t, expected.data(), 320);
    EXPECT_EQ(0, std::memcmp(f.pixels, expected.data(), expected.size())) << f.frame_id;
    if (n > 0) {
      EXPECT_GT(f.frame_id, last);
    }
    last = f.frame_id;
    ++n;
  }
  PlaybackCamera once(rec, 0, {.paced = false, .loop = false});
  ASSERT_TRUE(once.Open() && once.Configure(CameraSettings()) && once.Start());
  int frames = 0;
  GrabStatus g;
  while ((g = once.Grab(100, &f)) == GrabStatus::kFrame) ++frames;
  EXPECT_EQ(g, GrabStatus::kEnd);
  EXPECT_LE(frames, 30);
  EXPECT_GT(frames, 20);
  fs::remove_all(dir);
}

// The camera state table of camera.h, with loss as the camera's unplug switch.
class SyntheticBackend : public ConformanceBackend {
 public:
  std::unique_ptr<Camera> Make() override {
    SyntheticCameraOptions o = Unpaced();
    o.faults.unplugged = unplugged_;
    return std::make_unique<SyntheticCamera>(World(), 1, o);
  }
  bool Unplug(Camera*) override {
    unplugged_->store(true);
    return true;
  }
  void Replug(Camera*) override { unplugged_->store(false); }

 private:
  std::shared_ptr<std::atomic<bool>> unplugged_ = std::make_shared<std::atomic<bool>>(false);
};

INSTANTIATE_TEST_SUITE_P(Sim, CameraConformance,
                         ::testing::Values(ConformanceCase{
                             "synthetic", [] { return std::make_unique<SyntheticBackend>(); }}),
                         ConformanceCaseName);

}  // namespace
}  // namespace yubi
