// Acquisition threads and frame sync driven by scripted cameras: every frame, gap, fault and size
// comes from a script and is delivered when the test releases it, so what the threads hand on is
// known exactly and nothing depends on wall-clock timing (the tests also run under
// ThreadSanitizer).
#include "capture/acquisition.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <map>
#include <memory>
#include <thread>
#include <vector>

#include "capture/frame_sync.h"
#include "capture/result_queue.h"
#include "capture/testing/scripted_camera.h"

namespace yubi {
namespace {

constexpr int64_t kMs = 1000000;
constexpr int kW = 64, kH = 48;

using Step = ScriptedStep;

// The processor: one blob whose x is the frame's first pixel, so that pixels are seen to arrive.
void FirstPixel(const Frame& f, CameraResult* r) {
  Observation o;
  o.x = f.pixels[0];
  o.y = static_cast<float>(f.width);
  r->blobs.push_back(o);
}

AcquisitionOptions Options() {
  AcquisitionOptions o;
  o.grab_timeout_ms = 20;  // only how long an idle Grab waits before looking at Stop
  o.reopen_interval_ms = 0;
  o.expected_width = kW;
  o.expected_height = kH;
  return o;
}

// Cameras, each on its own acquisition thread, into one queue.
struct Rig {
  explicit Rig(const std::vector<std::vector<Step>>& scripts, size_t capacity = 64,
               AcquisitionOptions options = Options())
      : queue(static_cast<int>(scripts.size()), capacity) {
    for (size_t c = 0; c < scripts.size(); ++c) {
      auto cam = std::make_unique<ScriptedCamera>("cam" + std::to_string(c), scripts[c], kW, kH);
      cam->set_index(static_cast<int>(c));
      cams.push_back(cam.get());
      threads.push_back(
          std::make_unique<AcquisitionThread>(std::move(cam), FirstPixel, &queue, options));
    }
  }
  void StartAll() {
    for (auto& t : threads) {
      const Status s = t->Start();
      ASSERT_TRUE(s) << s.message;
    }
  }
  // Releases `n[c]` steps of camera c and waits until each thread has handled them.
  void Step(const std::vector<size_t>& n) {
    for (size_t c = 0; c < cams.size(); ++c) {
      cams[c]->Release(n[c]);
      released[c] += n[c];
    }
    for (size_t c = 0; c < cams.size(); ++c)
      ASSERT_TRUE(cams[c]->WaitHandled(released[c])) << "camera " << c << " is stuck";
  }
  // Releases every camera's last step (kEnd) and waits until the threads have ended by themselves.
  void Finish() {
    for (ScriptedCamera* c : cams) c->Release(1);
    for (size_t c = 0; c < threads.size(); ++c) {
      for (int i = 0; i < 20000 && threads[c]->running(); ++i)
        std::this_thread::sleep_for(std::chrono::milliseconds(1));
      ASSERT_FALSE(threads[c]->running()) << "camera " << c << " did not end";
    }
  }
  std::vector<CameraResult> Drain() {
    std::vector<CameraResult> out;
    queue.PopAll(0, &out);
    return out;
  }

  ResultQueue queue;
  std::vector<ScriptedCamera*> cams;
  std::vector<std::unique_ptr<AcquisitionThread>> threads;
  std::map<size_t, size_t> released;
};

TEST(Acquisition, SettingsAndOptionsAreCheckedAndTheBadFieldNamed) {
  EXPECT_EQ(AcquisitionOptions().Check(), "");
  AcquisitionOptions o;
  o.settings.buffer_count = 0;
  EXPECT_EQ(o.Check(), "settings: buffer_count must be in [2, 256] (is 0)");
  o = {};
  o.grab_timeout_ms = 0;
  EXPECT_EQ(o.Check(), "grab_timeout_ms must be in [1, 60000] (is 0)");
  CameraSettings s;
  s.mono16_shift = 16;
  EXPECT_EQ(s.Check(), "mono16_shift must be in [0, 15] (is 16)");
  s = {};
  s.gain_db = 200;
  EXPECT_NE(s.Check().find("gain_db must be at most 100"), std::string::npos);
  // The camera's own Configure refuses settings out of range, naming the camera, and stays open.
  ScriptedCamera cam("cam0", {});
  ASSERT_TRUE(cam.Open());
  s = {};
  s.fps = -5;
  const Status st = cam.Configure(s);
  EXPECT_FALSE(st);
  EXPECT_EQ(st.message, "cam0: camera settings: fps must be in [0, 100000] (is -5)");
  EXPECT_EQ(cam.state(), CameraState::kOpen);
}

TEST(Acquisition, ScriptedFramesBecomeFrameSetsWithGapsAndFaultsAccounted) {
  // Three cameras at 100 Hz on the test's clock. Camera 1 drops frame 2 (its ids jump); camera 2
  // delivers a damaged frame before frame 3 and a frame of the wrong size as frame 4.
  auto at = [](uint64_t k, int cam) { return static_cast<int64_t>(k) * 10 * kMs + cam * kMs; };
  auto fill = [](uint64_t k, int cam) { return static_cast<uint8_t>(10 * cam + k); };
  std::vector<std::vector<Step>> scripts(3);
  for (uint64_t k = 0; k < 5; ++k) {
    for (int c = 0; c < 3; ++c) {
      if (c == 1 && k == 2) continue;
      if (c == 2 && k == 3) scripts[c].push_back(Step::Incomplete());
      if (c == 2 && k == 4) {
        scripts[c].push_back(Step::Sized(k, at(k, c), kW + 16, kH));
        continue;
      }
      scripts[c].push_back(Step::FrameAt(k, at(k, c), kNoTimestamp, fill(k, c)));
    }
  }
  for (auto& s : scripts) s.push_back(Step::End());
  Rig rig(scripts);
  rig.StartAll();

  FrameSyncOptions so;
  so.deadline_ns = 5 * kMs;
  FrameSync sync(3, so);
  std::vector<FrameSet> sets;
  // Frame by frame: what each camera's script holds for frame k.
  const std::vector<std::vector<size_t>> per_frame = {
      {1, 1, 1}, {1, 1, 1}, {1, 0, 1}, {1, 1, 2}, {1, 1, 1}};
  for (uint64_t k = 0; k < 5; ++k) {
    rig.Step(per_frame[k]);
    const int64_t now = at(k, 2) + kMs;
    for (CameraResult& r : rig.Drain()) {
      EXPECT_EQ(r.frame_id, k) << "camera " << r.camera;
      ASSERT_EQ(r.blobs.size(), 1u);
      EXPECT_EQ(r.blobs[0].x, fill(k, r.camera)) << "camera " << r.camera << " frame " << k;
      EXPECT_EQ(r.arrival_ns, at(k, r.camera));
      sync.Add(std::move(r), now);
    }
    // Complete sets go out at once; a set short of a camera only at its deadline.
    sync.Collect(now, &sets);
    EXPECT_EQ(sets.size(), k == 2 || k == 4 ? k : k + 1) << "after frame " << k;
    sync.Collect(now + 10 * kMs, &sets);
    EXPECT_EQ(sets.size(), k + 1) << "after frame " << k << "'s deadline";
  }
  ASSERT_EQ(sets.size(), 5u);
  for (uint64_t k = 0; k < 5; ++k) {
    EXPECT_EQ(sets[k].frame, static_cast<int64_t>(k));
    EXPECT_EQ(sets[k].cameras[1].has_value(), k != 2);
    EXPECT_EQ(sets[k].cameras[2].has_value(), k != 4);
  }
  EXPECT_EQ(sync.incomplete_sets(), 2u);

  rig.Finish();
  for (auto& t : rig.threads) t->Stop();
  const CameraStats s0 = rig.threads[0]->stats(), s1 = rig.threads[1]->stats(),
                    s2 = rig.threads[2]->stats();
  EXPECT_EQ(s0.frames, 5u);
  EXPECT_EQ(s1.frames, 4u);
  EXPECT_EQ(s2.frames, 4u);
  EXPECT_EQ(s2.incomplete, 1u);
  EXPECT_EQ(s2.wrong_size, 1u);
  EXPECT_NE(s2.error.find("cam2: delivers 80x48 but the rig calibrates it at 64x48"),
            std::string::npos)
      << s2.error;
  for (const auto& t : rig.threads) {
    EXPECT_TRUE(t->ended());
    EXPECT_FALSE(t->running());
    EXPECT_EQ(t->stats().state, CameraState::kClosed);
    EXPECT_EQ(t->stats().dropped, 0u);
  }
}

TEST(Acquisition, ALostCameraIsReopenedAndRejoinsTheSets) {
  // Camera 1 is lost after frame 1, stays away for three reopen attempts, and comes back at
  // frame 4 (frames 2 and 3 it never saw).
  std::vector<std::vector<Step>> scripts(2);
  for (uint64_t k = 0; k < 6; ++k) scripts[0].push_back(Step::FrameAt(k, k * 10 * kMs));
  for (uint64_t k : {0, 1}) scripts[1].push_back(Step::FrameAt(k, k * 10 * kMs));
  scripts[1].push_back(Step::Lost(3));
  for (uint64_t k : {4, 5}) scripts[1].push_back(Step::FrameAt(k, k * 10 * kMs));
  Rig rig(scripts);
  rig.StartAll();
  rig.Step({2, 2});
  EXPECT_EQ(rig.threads[1]->stats().state, CameraState::kStreaming);
  rig.Step({0, 1});  // lost: the thread reopens it until it is back, then waits for frames
  EXPECT_EQ(rig.cams[1]->reopen_attempts(), 4);
  CameraStats s1 = rig.threads[1]->stats();
  EXPECT_EQ(s1.lost, 1u);
  EXPECT_EQ(s1.state, CameraState::kStreaming);
  EXPECT_NE(s1.error.find("cam1: not there (unplugged)"), std::string::npos) << s1.error;
  rig.Step({4, 2});

  FrameSync sync(2, FrameSyncOptions());
  std::vector<FrameSet> sets;
  for (CameraResult& r : rig.Drain()) sync.Add(std::move(r), 0);
  sync.Flush(&sets);
  ASSERT_EQ(sets.size(), 6u);
  for (int k = 0; k < 6; ++k) {
    EXPECT_EQ(sets[k].frame, k);
    EXPECT_TRUE(sets[k].cameras[0].has_value());
    EXPECT_EQ(sets[k].cameras[1].has_value(), k != 2 && k != 3) << "set " << k;
  }
  for (auto& t : rig.threads) t->Stop();
  EXPECT_EQ(rig.threads[1]->stats().frames, 4u);
  EXPECT_EQ(rig.threads[1]->stats().state, CameraState::kClosed);
}

TEST(Acquisition, StopEndsAThreadWhoseCameraStaysLost) {
  std::vector<std::vector<Step>> scripts = {{Step::FrameAt(0, 0), Step::Lost(1 << 30)}};
  AcquisitionOptions o = Options();
  o.reopen_interval_ms = 1;
  Rig rig(scripts, 64, o);
  rig.StartAll();
  rig.cams[0]->ReleaseAll();
  ASSERT_TRUE(rig.cams[0]->WaitReopenAttempts(3));
  EXPECT_EQ(rig.threads[0]->stats().state, CameraState::kLost);
  rig.threads[0]->Stop();
  EXPECT_FALSE(rig.threads[0]->running());
  EXPECT_EQ(rig.threads[0]->stats().state, CameraState::kClosed);
  EXPECT_EQ(rig.threads[0]->stats().lost, 1u);
}

TEST(Acquisition, ABehindConsumerCostsTheOldestResultsNotFrames) {
  std::vector<Step> script;
  for (uint64_t k = 0; k < 6; ++k) script.push_back(Step::FrameAt(k, k * kMs, kNoTimestamp, k));
  script.push_back(Step::Timeout());
  Rig rig({script}, /*capacity=*/2);
  rig.StartAll();
  rig.Step({7});
  const std::vector<CameraResult> out = rig.Drain();
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].frame_id, 4u);
  EXPECT_EQ(out[1].frame_id, 5u);
  rig.threads[0]->Stop();
  const CameraStats s = rig.threads[0]->stats();
  EXPECT_EQ(s.frames, 6u);
  EXPECT_EQ(s.dropped, 4u);
  EXPECT_EQ(rig.queue.dropped(0), 4u);
  // The scripted timeout, apart from the idle waits of a camera with nothing to deliver.
  EXPECT_EQ(s.timeouts - rig.cams[0]->idle_timeouts(), 1u);
}

TEST(Acquisition, CamerasOfAnotherSizeAreRefusedAtStart) {
  std::vector<std::vector<Step>> scripts = {{Step::FrameAt(0, 0)}};
  AcquisitionOptions o = Options();
  o.expected_width = 32;  // the rig calibrates 32x48; the camera delivers 64x48
  Rig rig(scripts, 64, o);
  const Status s = rig.threads[0]->Start();
  EXPECT_FALSE(s);
  EXPECT_NE(s.message.find("cam0: delivers 64x48 but the rig calibrates it at 32x48"),
            std::string::npos)
      << s.message;
  EXPECT_FALSE(rig.threads[0]->running());
  EXPECT_EQ(rig.threads[0]->stats().state, CameraState::kClosed);
  EXPECT_EQ(rig.threads[0]->stats().error, s.message);
}

TEST(Acquisition, SoftwareTriggersWhileTheThreadGrabs) {
  std::vector<Step> script;
  for (uint64_t k = 0; k < 50; ++k) script.push_back(Step::FrameAt(k, k * kMs));
  Rig rig({script});
  rig.StartAll();
  rig.cams[0]->ReleaseAll();
  for (int i = 0; i < 50; ++i) ASSERT_TRUE(rig.threads[0]->Trigger());
  ASSERT_TRUE(rig.cams[0]->WaitHandled(50));
  rig.threads[0]->Stop();
  EXPECT_EQ(rig.cams[0]->triggers(), 50);
  EXPECT_EQ(rig.threads[0]->stats().frames, 50u);
  const Status after = rig.threads[0]->Trigger();
  EXPECT_EQ(after.message, "cam0: Trigger not allowed while closed");
}

TEST(Acquisition, ARunningCameraIsStoppedStartedAndSetFromAnotherThread) {
  std::vector<Step> script;
  for (uint64_t k = 0; k < 30; ++k) script.push_back(Step::FrameAt(k, k * kMs));
  Rig rig({script});
  rig.StartAll();
  AcquisitionThread& t = *rig.threads[0];
  rig.Step({5});
  using Command = AcquisitionThread::Command;
  // Stopped: the camera's thread no longer grabs, whatever the camera has.
  Status s = t.Control(Command::kStop);
  ASSERT_TRUE(s) << s.message;
  EXPECT_EQ(t.stats().state, CameraState::kStopped);
  rig.cams[0]->Release(5);
  std::this_thread::sleep_for(std::chrono::milliseconds(60));  // (three idle grab timeouts)
  EXPECT_EQ(rig.cams[0]->delivered(), 5u);
  // Started again: the frames held back come.
  s = t.Control(Command::kStart);
  ASSERT_TRUE(s) << s.message;
  EXPECT_EQ(t.stats().state, CameraState::kStreaming);
  ASSERT_TRUE(rig.cams[0]->WaitHandled(10));
  EXPECT_EQ(t.stats().frames, 10u);
  // New exposure and gain while it streams: the device's values, and it streams on.
  s = t.Control(Command::kSettings, 1500, 4);
  ASSERT_TRUE(s) << s.message;
  EXPECT_DOUBLE_EQ(t.actual().exposure_us, 1500);
  EXPECT_DOUBLE_EQ(t.actual().gain_db, 4);
  EXPECT_EQ(t.stats().state, CameraState::kStreaming);
  rig.cams[0]->Release(5);
  ASSERT_TRUE(rig.cams[0]->WaitHandled(15));
  EXPECT_EQ(t.stats().frames, 15u);
  // Set while stopped (Configure leaves it configured), then started: it streams again.
  ASSERT_TRUE(t.Control(Command::kStop));
  s = t.Control(Command::kSettings, 900);
  ASSERT_TRUE(s) << s.message;
  EXPECT_EQ(t.stats().state, CameraState::kConfigured);
  s = t.Control(Command::kStart);
  ASSERT_TRUE(s) << s.message;
  EXPECT_EQ(t.stats().state, CameraState::kStreaming);
  EXPECT_DOUBLE_EQ(t.actual().exposure_us, 900);
  rig.cams[0]->Release(5);
  ASSERT_TRUE(rig.cams[0]->WaitHandled(20));
  EXPECT_EQ(t.stats().frames, 20u);
  // Settings out of range are refused before they reach the camera, which keeps its own.
  s = t.Control(Command::kSettings, 2e8);
  EXPECT_EQ(s.message, "cam0: exposure_us must be in [0, 100000000] (is 200000000)");
  EXPECT_DOUBLE_EQ(t.actual().exposure_us, 900);
  t.Stop();
  s = t.Control(Command::kStart);
  EXPECT_EQ(s.message, "cam0: the camera's thread is not running");
}

TEST(Acquisition, FreeRunningCamerasAreGroupedByTheirDeviceTimestamps) {
  // Two unsynchronised cameras with counters of their own, 0.3 ms apart; camera 1 skips one frame.
  constexpr int64_t kPeriod = 8333333;
  std::vector<std::vector<Step>> scripts(2);
  for (int k = 0; k < 6; ++k) {
    const int64_t t = 5 * kMs + k * kPeriod;
    scripts[0].push_back(Step::FrameAt(1000 + k, t + kMs, t));
    if (k != 3) scripts[1].push_back(Step::FrameAt(7 + k, t + kMs, t + 300000));
  }
  Rig rig(scripts);
  rig.StartAll();
  rig.Step({6, 5});
  FrameSyncOptions so;
  so.mode = FrameSyncOptions::Mode::kTimestamp;
  so.use_device_timestamps = true;
  so.tolerance_ns = 2 * kMs;
  FrameSync sync(2, so);
  std::vector<CameraResult> results = rig.Drain();
  // In arrival order, as the consumer would see them.
  std::stable_sort(results.begin(), results.end(),
                   [](const auto& a, const auto& b) { return a.arrival_ns < b.arrival_ns; });
  std::vector<FrameSet> sets;
  for (CameraResult& r : results) {
    const int64_t now = r.arrival_ns;
    sync.Add(std::move(r), now);
    sync.Collect(now, &sets);
  }
  sync.Flush(&sets);
  ASSERT_EQ(sets.size(), 6u);
  for (int k = 0; k < 6; ++k) {
    ASSERT_TRUE(sets[k].cameras[0].has_value());
    EXPECT_EQ(sets[k].cameras[0]->frame_id, 1000u + k);
    EXPECT_EQ(sets[k].timestamp_ns, 5 * kMs + k * kPeriod);
    EXPECT_EQ(sets[k].cameras[1].has_value(), k != 3);
    if (k != 3) {
      EXPECT_EQ(sets[k].cameras[1]->frame_id, 7u + k);
    }
  }
  for (auto& t : rig.threads) t->Stop();
}

}  // namespace
}  // namespace yubi
