#include "server/pipeline.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <thread>

#include "server/frame_source.h"
#include "sim/synth.h"
#include "tracking/recording_observations.h"
#include "util/testing/busy_cores.h"

namespace yubi {
namespace {

namespace fs = std::filesystem;

// Three synthetic cameras of the demo rig, at a quarter of its size (320×256), at `fps`.
Config SmallConfig(const std::string& dir, double fps) {
  fs::create_directories(dir);
  Rig rig = Rig::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_rig.yaml").Scaled(0.25);
  rig.cameras.resize(3);
  rig.Save(dir + "/rig.yaml");
  std::ofstream(dir + "/config.yaml")
      << "format: yubi.config/1\nrig: rig.yaml\nfps: " << fps << "\n"
      << "cameras: [{name: cam0}, {name: cam1}, {name: cam2}]\n"
      << "synthetic: {motion: free, stray_reflections: {static_per_camera: 2}}\n";
  return Config::Load(dir + "/config.yaml");
}

struct Outcome {
  int64_t delivered = 0, incomplete = 0, first = -1, last = -1;
  std::vector<int64_t> latency_us;  // from the set's last camera frame to the end of its handling
  uint64_t dropped_sets = 0;
  size_t peak_results = 0, peak_sets = 0;
};

// The consumer takes `handling_ms` for every set (a tracker or sink too slow for the rate).
Outcome Consume(const Config& config, double seconds, int handling_ms, int64_t max_lag_ns) {
  CameraSources sources;
  sources.world =
      std::make_shared<SyntheticWorld>(config.CameraRig(), config.synthetic, config.fps);
  CapturePipelineOptions po;
  po.max_lag_ns = max_lag_ns;
  CapturePipeline pipeline(config, sources, po);
  EXPECT_TRUE(pipeline.Start().empty());
  Outcome run;
  std::vector<FrameSet> sets;
  const int64_t end = MonotonicNs() + static_cast<int64_t>(seconds * 1e9);
  while (MonotonicNs() < end) {
    sets.clear();
    pipeline.Poll(20000000, &sets);
    for (const FrameSet& s : sets) {
      std::this_thread::sleep_for(std::chrono::milliseconds(handling_ms));
      run.latency_us.push_back((MonotonicNs() - s.last_arrival_ns) / 1000);
      ++run.delivered;
      run.incomplete += s.present < 3;
      if (run.first < 0) run.first = s.frame;
      run.last = s.frame;
    }
  }
  run.dropped_sets = pipeline.dropped_sets();
  run.peak_results = pipeline.peak_queued_results();
  run.peak_sets = pipeline.peak_pending_sets();
  pipeline.Stop();
  std::sort(run.latency_us.begin(), run.latency_us.end());
  return run;
}

int64_t P99(const Outcome& r) { return r.latency_us[r.latency_us.size() * 99 / 100]; }

TEST(PipelineOverload, SlowConsumerGetsWholeSetsWithBoundedLatencyAndCountsTheRest) {
#ifdef YUBI_SANITIZED
  GTEST_SKIP() << "real-time test: the cameras cannot offer 200 sets a second under a sanitizer";
#endif
  // 200 sets a second offered, 20 ms to handle each: at most 50 can be handled.
  const Config config = SmallConfig(fs::temp_directory_path() / "yubi_pipeline_overload", 200);
  const Outcome r = Consume(config, 2.5, 20, 50000000);
  ASSERT_GT(r.delivered, 20);
  EXPECT_LE(r.delivered, 2.5 * 50 + 2);
  // Whole sets: what goes out has every camera; what does not is counted, frame for frame.
  EXPECT_LE(r.incomplete, r.delivered / 20) << "sets went out with cameras missing";
  const int64_t offered = r.last - r.first + 1;
  EXPECT_GT(r.dropped_sets, static_cast<uint64_t>(offered / 2));
  EXPECT_NEAR(static_cast<double>(r.delivered + r.dropped_sets), static_cast<double>(offered),
              0.1 * offered);
  // Bounded: 50 ms of lag, the set's own 20 ms and a poll; never the queues' full depth.
  EXPECT_LT(P99(r), 120000);
  EXPECT_LE(r.peak_sets, 16u);
  EXPECT_LE(r.peak_results, 3u * 16);
}

TEST(PipelineOverload, WithoutDroppingTheSameConsumerFallsBehindByTheQueuesDepth) {
#ifdef YUBI_SANITIZED
  GTEST_SKIP() << "real-time test: the cameras cannot offer 200 sets a second under a sanitizer";
#endif
  // The known answer for the test above: without whole-set dropping the queues fill (64 results a
  // camera) and a set waits a third of a second.
  const Config config = SmallConfig(fs::temp_directory_path() / "yubi_pipeline_overload0", 200);
  const Outcome r = Consume(config, 2.5, 20, 0);
  ASSERT_GT(r.delivered, 20);
  EXPECT_EQ(r.dropped_sets, 0u);
  EXPECT_GT(P99(r), 200000);
  EXPECT_GE(r.peak_results, 3u * 60);
}

// A recording replayed as fast as it goes, to a consumer slower than its decoding, on a machine
// whose cores are all busy: every recorded set comes out, whole and in order, with the observations
// an offline reading of the same recording gives, and the replay waits for the consumer (its
// cameras' lanes stay bounded) instead of dropping.
TEST(PipelineReplay, EveryRecordedSetComesOutWholeBehindASlowConsumerOnALoadedMachine) {
  const fs::path dir = fs::temp_directory_path() / "yubi_pipeline_replay";
  fs::remove_all(dir);
  const Config config = SmallConfig(dir.string(), 100);
  SyntheticWorld world(config.CameraRig(), config.synthetic, config.fps);
  SynthOptions so;
  so.seconds = 1;
  so.overwrite = true;
  WriteSyntheticRecording(world, (dir / "rec").string(), so);
  const RecordingReader rec = RecordingReader::Open((dir / "rec").string());
  ASSERT_EQ(rec.frame_count(), 100);
  // The known answer: the recording's observations, detected again offline.
  std::vector<std::vector<std::vector<Observation>>> want;
  RecordingObservationOptions oo;
  oo.source = ObservationSource::kVideo;
  oo.detector = config.detection;
  ForEachRecordingFrameSet(
      rec, RigForRecording(rec, ""), oo,
      [&](int64_t, int64_t, const std::vector<const std::vector<Observation>*>& obs) {
        want.emplace_back();
        for (const auto* o : obs) want.back().push_back(o ? *o : std::vector<Observation>{});
      });
  ASSERT_EQ(want.size(), 100u);

  testing::BusyCores load;
  FrameSetSourceOptions fo;
  fo.recording = (dir / "rec").string();
  fo.paced = false;
  auto source = OpenFrameSetSource(config, fo);
  ASSERT_TRUE(source->Start().empty());
  std::vector<FrameSet> sets, got;
  const int64_t give_up = MonotonicNs() + 60000000000LL;
  while (!source->finished() && MonotonicNs() < give_up) {
    sets.clear();
    source->Poll(20000000, &sets);
    for (FrameSet& s : sets) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      got.push_back(std::move(s));
    }
  }
  load.Stop();
  const SourceStatus st = source->status();
  source->Stop();
  ASSERT_EQ(got.size(), 100u);
  EXPECT_EQ(st.incomplete_sets, 0u);
  EXPECT_EQ(st.late, 0u);
  EXPECT_EQ(st.dropped_sets, 0u);
  for (const CameraStats& c : st.cameras) EXPECT_EQ(c.dropped, 0u) << c.name;
  for (size_t i = 0; i < got.size(); ++i) {
    ASSERT_EQ(got[i].frame, static_cast<int64_t>(i));
    ASSERT_TRUE(got[i].complete()) << "set " << i;
    for (size_t c = 0; c < 3; ++c) {
      const auto& blobs = got[i].cameras[c]->blobs;
      ASSERT_EQ(blobs.size(), want[i][c].size()) << "set " << i << " camera " << c;
      for (size_t b = 0; b < blobs.size(); ++b) {
        EXPECT_EQ(blobs[b].x, want[i][c][b].x);
        EXPECT_EQ(blobs[b].y, want[i][c][b].y);
      }
    }
  }
  fs::remove_all(dir);
}

TEST(PipelineReplay, ReplayWaitsForTheConsumerWithBoundedQueues) {
  // A replay straight through the pipeline: its cameras decode small images far faster than the
  // consumer's 2 ms a set, yet no more than a lane's 64 results a camera and the step's sets ever
  // wait.
  const fs::path dir = fs::temp_directory_path() / "yubi_pipeline_replay_bounded";
  fs::remove_all(dir);
  Config config = SmallConfig(dir.string(), 100);
  SyntheticWorld world(config.CameraRig(), config.synthetic, config.fps);
  SynthOptions so;
  so.seconds = 1;
  so.overwrite = true;
  WriteSyntheticRecording(world, (dir / "rec").string(), so);
  auto rec = std::make_shared<const RecordingReader>(RecordingReader::Open((dir / "rec").string()));
  ASSERT_EQ(rec->frame_count(), 100);
  for (auto& c : config.cameras) c.backend = "playback";
  CameraSources sources;
  sources.recording = rec;
  sources.playback_paced = false;
  CapturePipeline pipeline(config, sources, CapturePipelineOptions{});
  ASSERT_TRUE(pipeline.Start().empty());
  std::vector<FrameSet> sets;
  int64_t delivered = 0, complete = 0, next = 0;
  const int64_t give_up = MonotonicNs() + 60000000000LL;
  while (!pipeline.finished() && MonotonicNs() < give_up) {
    sets.clear();
    pipeline.Poll(20000000, &sets);
    for (const FrameSet& s : sets) {
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
      EXPECT_EQ(s.frame, next++);
      ++delivered;
      complete += s.complete();
    }
  }
  pipeline.Stop();
  EXPECT_EQ(delivered, 100);
  EXPECT_EQ(complete, 100);
  EXPECT_LE(pipeline.peak_queued_results(), 3u * 64);
  EXPECT_LE(pipeline.peak_pending_sets(), 64u);
  for (const CameraStats& c : pipeline.stats()) EXPECT_EQ(c.dropped, 0u) << c.name;
  fs::remove_all(dir);
}

}  // namespace
}  // namespace yubi
