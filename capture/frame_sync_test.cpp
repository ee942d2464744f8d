#include "capture/frame_sync.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <random>
#include <thread>

#include "capture/result_queue.h"

namespace yubi {
namespace {

constexpr int64_t kMs = 1000000;

CameraResult R(int cam, uint64_t id, int64_t arrival, int64_t device = -1) {
  CameraResult r;
  r.camera = cam;
  r.frame_id = id;
  r.arrival_ns = arrival;
  r.device_timestamp_ns = device;
  return r;
}

TEST(FrameSync, OptionsAreCheckedAndTheBadFieldNamed) {
  EXPECT_EQ(FrameSyncOptions().Check(), "");
  FrameSyncOptions o;
  o.frame_id_bits = 4;
  EXPECT_EQ(o.Check(), "frame_id_bits must be in [8, 64] (is 4)");
  o = {};
  o.max_pending = 0;
  EXPECT_EQ(o.Check(), "max_pending must be at least 1");
  o = {};
  o.deadline_ns = -1;
  try {
    FrameSync sync(2, o);
    ADD_FAILURE() << "a negative deadline was taken";
  } catch (const std::exception& e) {
    EXPECT_NE(std::string(e.what()).find("frame sync: deadline_ns must be in"), std::string::npos)
        << e.what();
  }
}

TEST(FrameSync, GroupsByFrameIdAndEmitsInOrder) {
  FrameSync sync(3, FrameSyncOptions());
  std::vector<FrameSet> out;
  int64_t now = 1000 * kMs;
  // Cameras deliver in different orders.
  for (uint64_t id : {10, 11, 12}) sync.Add(R(0, id, now), now);
  for (uint64_t id : {10, 11}) sync.Add(R(2, id, now), now);
  for (uint64_t id : {10, 11, 12}) sync.Add(R(1, id, now), now);
  sync.Collect(now, &out);
  ASSERT_EQ(out.size(), 2u);  // 12 still waits for camera 2
  EXPECT_EQ(out[0].frame, 10);
  EXPECT_EQ(out[1].frame, 11);
  EXPECT_TRUE(out[0].complete());
  sync.Add(R(2, 12, now + kMs), now + kMs);
  sync.Collect(now + kMs, &out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_EQ(out[2].present, 3);
  EXPECT_EQ(sync.incomplete_sets(), 0u);
}

TEST(FrameSync, MissingCameraDoesNotHoldOthersPastDeadline) {
  FrameSyncOptions o;
  o.deadline_ns = 20 * kMs;
  FrameSync sync(3, o);
  std::vector<FrameSet> out;
  int64_t now = 0;
  sync.Add(R(0, 5, now), now);
  sync.Add(R(1, 5, now), now);
  sync.Collect(now + 10 * kMs, &out);
  EXPECT_TRUE(out.empty());
  sync.Collect(now + 21 * kMs, &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_FALSE(out[0].complete());
  EXPECT_EQ(out[0].present, 2);
  EXPECT_FALSE(out[0].cameras[2].has_value());
  EXPECT_EQ(sync.incomplete_sets(), 1u);
  // Its frame arrives after all: late, dropped.
  sync.Add(R(2, 5, now + 30 * kMs), now + 30 * kMs);
  EXPECT_EQ(sync.late(2), 1u);
}

TEST(FrameSync, LateCameraIsOvertakenByNewerCompleteSets) {
  FrameSync sync(2, FrameSyncOptions());
  std::vector<FrameSet> out;
  // Camera 1 skipped frame 1 (dropped it); frame 2 completes and pushes 1 out at once.
  sync.Add(R(0, 1, 0), 0);
  sync.Add(R(0, 2, 0), 0);
  sync.Add(R(1, 2, 0), 0);
  sync.Collect(1 * kMs, &out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[0].frame, 1);
  EXPECT_FALSE(out[0].complete());
  EXPECT_TRUE(out[1].complete());
}

TEST(FrameSync, AbsentCameraIsNotWaitedFor) {
  FrameSyncOptions o;
  o.deadline_ns = 20 * kMs;
  o.absent_after_ns = 100 * kMs;
  FrameSync sync(2, o);
  std::vector<FrameSet> out;
  int64_t t = 0;
  for (int id = 0; id < 30; ++id, t += 8 * kMs) {
    sync.Add(R(0, id, t), t);
    if (id < 5) sync.Add(R(1, id, t), t);  // camera 1 is unplugged after frame 4
    sync.Collect(t, &out);
  }
  // Once camera 1 has been silent for 100 ms, sets go out as soon as camera 0's frame is there.
  int immediate = 0;
  for (const FrameSet& s : out)
    if (s.frame > 20 && s.complete() && s.expected == 1) ++immediate;
  EXPECT_GE(immediate, 8);
  // And it is waited for again when it comes back.
  sync.Add(R(1, 30, t), t);
  sync.Add(R(0, 30, t), t);
  sync.Collect(t, &out);
  EXPECT_EQ(out.back().frame, 30);
  EXPECT_EQ(out.back().present, 2);
  EXPECT_EQ(out.back().expected, 2);
}

TEST(FrameSync, FrameIdWrapAround) {
  FrameSyncOptions o;
  o.frame_id_bits = 16;
  FrameSync sync(2, o);
  std::vector<FrameSet> out;
  for (uint64_t k = 0; k < 10; ++k) {
    const uint64_t id = (65530 + k) & 0xFFFF;
    sync.Add(R(0, id, 0), 0);
    sync.Add(R(1, id, 0), 0);
  }
  sync.Collect(0, &out);
  ASSERT_EQ(out.size(), 10u);
  for (size_t i = 0; i < out.size(); ++i) {
    EXPECT_EQ(out[i].frame, 65530 + static_cast<int64_t>(i));
    EXPECT_TRUE(out[i].complete());
  }
}

TEST(FrameSync, TimestampModeWithJitter) {
  FrameSyncOptions o;
  o.mode = FrameSyncOptions::Mode::kTimestamp;
  o.tolerance_ns = 2 * kMs;  // frames every 8.33 ms, jitter up to ±1 ms
  FrameSync sync(3, o);
  std::mt19937 rng(1);
  std::uniform_int_distribution<int64_t> jitter(-kMs, kMs);
  std::vector<FrameSet> out;
  const int64_t period = 8333333;
  for (int k = 0; k < 100; ++k) {
    const int64_t t = 1000 * kMs + k * period;
    for (int c = 0; c < 3; ++c) {
      if (c == 2 && k == 50) continue;  // one missing frame
      sync.Add(R(c, 1000 + k * 7 + c * 1000, t + jitter(rng)), t + 2 * kMs);
    }
    sync.Collect(t + 2 * kMs, &out);
  }
  sync.Flush(&out);
  ASSERT_EQ(out.size(), 100u);
  for (int k = 0; k < 100; ++k) {
    EXPECT_EQ(out[k].present, k == 50 ? 2 : 3) << k;
    for (int c = 0; c < 3; ++c)
      if (out[k].cameras[c]) {
        EXPECT_EQ(out[k].cameras[c]->frame_id, 1000u + k * 7 + c * 1000);
      }
  }
}

// Free-running cameras up to half a frame apart, results arriving in any order within 1.5 ms:
// every set holds frame k of each camera, and its time is its earliest member's.
TEST(FrameSync, TimestampModeWithCamerasUpToHalfAFrameApart) {
  const int64_t period = 8333333;
  const int n = 6;
  FrameSyncOptions o;
  o.mode = FrameSyncOptions::Mode::kTimestamp;
  o.use_device_timestamps = true;
  o.tolerance_ns = period * 3 / 4;
  FrameSync sync(n, o);
  struct In {
    int64_t at;
    CameraResult r;
  };
  std::vector<In> in;
  std::mt19937 rng(2);
  std::uniform_int_distribution<int64_t> delay(0, 3 * kMs / 2);
  for (int k = 0; k < 60; ++k)
    for (int c = 0; c < n; ++c) {
      const int64_t t = 1000 * kMs + k * period + c * period / 10;  // 0 … 0.5 frame
      in.push_back({t + 2 * kMs + delay(rng), R(c, k, 0, t)});
    }
  std::stable_sort(in.begin(), in.end(), [](const In& a, const In& b) { return a.at < b.at; });
  std::vector<FrameSet> out;
  for (In& x : in) {
    x.r.arrival_ns = x.at;
    sync.Add(std::move(x.r), x.at);
    sync.Collect(x.at, &out);
  }
  sync.Flush(&out);
  ASSERT_EQ(out.size(), 60u);
  for (int k = 0; k < 60; ++k) {
    EXPECT_EQ(out[k].present, n) << k;
    EXPECT_EQ(out[k].timestamp_ns, 1000 * kMs + k * period) << k;
    for (int c = 0; c < n; ++c) {
      if (out[k].cameras[c]) {
        EXPECT_EQ(out[k].cameras[c]->frame_id, static_cast<uint64_t>(k));
      }
    }
  }
  EXPECT_EQ(sync.late_total(), 0u);
  EXPECT_EQ(sync.incomplete_sets(), 0u);
}

// A frame that belongs with a set already sent is counted late, not made the start of a new set.
TEST(FrameSync, TimestampModeLateMemberOfASentSet) {
  FrameSyncOptions o;
  o.mode = FrameSyncOptions::Mode::kTimestamp;
  o.use_device_timestamps = true;
  o.tolerance_ns = 6 * kMs;
  o.deadline_ns = 5 * kMs;
  FrameSync sync(2, o);
  std::vector<FrameSet> out;
  sync.Add(R(0, 1, 100 * kMs, 100 * kMs), 100 * kMs);
  sync.Collect(106 * kMs, &out);  // past the deadline: sent without camera 1
  ASSERT_EQ(out.size(), 1u);
  sync.Add(R(1, 1, 107 * kMs, 104 * kMs), 107 * kMs);
  EXPECT_EQ(sync.late(1), 1u);
  sync.Add(R(0, 2, 109 * kMs, 108 * kMs), 109 * kMs);
  sync.Add(R(1, 2, 113 * kMs, 112 * kMs), 113 * kMs);
  sync.Collect(113 * kMs, &out);
  ASSERT_EQ(out.size(), 2u);
  EXPECT_EQ(out[1].present, 2);
  EXPECT_EQ(out[1].timestamp_ns, 108 * kMs);
}

Observation Blob(float x, float y) {
  Observation o;
  o.x = x;
  o.y = y;
  return o;
}

TEST(InterpolateObservations, MovesMatchedBlobsLinearlyAndKeepsTheRest) {
  // Two blobs move 10 px right between t = 0 and t = 10; a third appears only in the later frame.
  const std::vector<Observation> a = {Blob(100, 100), Blob(300, 200)};
  const std::vector<Observation> b = {Blob(310, 200), Blob(110, 100), Blob(500, 500)};
  std::vector<Observation> out;
  InterpolateObservations(a, 0, b, 10, 7, 30, &out);
  ASSERT_EQ(out.size(), 3u);  // the later frame is nearer: its blobs, in its order
  EXPECT_FLOAT_EQ(out[0].x, 307);
  EXPECT_FLOAT_EQ(out[1].x, 107);
  EXPECT_FLOAT_EQ(out[2].x, 500);
  InterpolateObservations(a, 0, b, 10, 7, 30, &out, /*keep_unmatched=*/false);
  EXPECT_EQ(out.size(), 2u);
  InterpolateObservations(a, 0, b, 10, 2, 30, &out);
  ASSERT_EQ(out.size(), 2u);  // the earlier frame is nearer
  EXPECT_FLOAT_EQ(out[0].x, 102);
  EXPECT_FLOAT_EQ(out[1].x, 302);
  // Too far apart to be the same marker, or ambiguous: left where they are.
  InterpolateObservations({Blob(100, 100)}, 0, {Blob(150, 100)}, 10, 7, 30, &out);
  EXPECT_FLOAT_EQ(out[0].x, 150);
  InterpolateObservations({Blob(100, 100)}, 0, {Blob(110, 100), Blob(90, 101)}, 10, 7, 30, &out);
  EXPECT_FLOAT_EQ(out[0].x, 110);
  EXPECT_FLOAT_EQ(out[1].x, 90);
}

// With interpolation each camera's blobs come out at the set's time.
TEST(FrameSync, InterpolatesEachCameraToTheSetsTime) {
  const int64_t period = 8 * kMs;
  FrameSyncOptions o;
  o.mode = FrameSyncOptions::Mode::kTimestamp;
  o.use_device_timestamps = true;
  o.tolerance_ns = 6 * kMs;
  o.interpolate = true;
  FrameSync sync(2, o);
  std::vector<FrameSet> out;
  // A marker moving 1 px per ms; camera 1 exposes 4 ms after camera 0.
  for (int k = 0; k < 5; ++k) {
    for (int c = 0; c < 2; ++c) {
      const int64_t t = 100 * kMs + k * period + c * 4 * kMs;
      CameraResult r = R(c, k, t + kMs, t);
      r.blobs = {Blob(static_cast<float>(t / kMs), 50)};
      sync.Add(std::move(r), t + kMs);
    }
    sync.Collect(100 * kMs + k * period + 5 * kMs, &out);
  }
  ASSERT_EQ(out.size(), 5u);
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(out[k].timestamp_ns, 100 * kMs + k * period);
    const float at = static_cast<float>(out[k].timestamp_ns / kMs);
    EXPECT_FLOAT_EQ(out[k].cameras[0]->blobs[0].x, at);
    // Its first frame has no previous one to interpolate from.
    EXPECT_FLOAT_EQ(out[k].cameras[1]->blobs[0].x, k == 0 ? at + 4 : at) << k;
    EXPECT_EQ(out[k].cameras[1]->device_timestamp_ns, out[k].timestamp_ns + 4 * kMs);
  }
}

TEST(ResultQueue, DropsOldestWhenFullAndNeverBlocks) {
  ResultQueue q(2, 3);
  for (uint64_t id = 0; id < 10; ++id) q.Push(R(0, id, 0));
  q.Push(R(1, 0, 0));
  EXPECT_EQ(q.dropped(0), 7u);
  EXPECT_EQ(q.dropped(1), 0u);
  std::vector<CameraResult> out;
  EXPECT_EQ(q.PopAll(0, &out), 4u);
  EXPECT_EQ(out[0].frame_id, 7u);  // the newest three were kept
  EXPECT_EQ(out[2].frame_id, 9u);
  out.clear();
  EXPECT_EQ(q.PopAll(1 * kMs, &out), 0u);  // times out when empty
}

TEST(FrameSync, EmitThroughHandsOutEverySetUpToAFrameWhateverItsDeadline) {
  FrameSyncOptions o;
  o.deadline_ns = 1000000 * kMs;  // never, within the test
  FrameSync sync(2, o);
  for (uint64_t f = 0; f < 5; ++f) sync.Add(R(0, f, 0), 0);
  sync.Add(R(1, 0, 0), 0);
  sync.Add(R(1, 2, 0), 0);  // camera 1 has no frame 1
  std::vector<FrameSet> out;
  sync.EmitThrough(2, &out);
  ASSERT_EQ(out.size(), 3u);
  EXPECT_TRUE(out[0].complete());
  EXPECT_FALSE(out[1].complete());  // a set short of a camera is short in the source
  EXPECT_EQ(out[1].present, 1);
  EXPECT_TRUE(out[2].complete());
  EXPECT_EQ(sync.pending(), 2u);
  EXPECT_EQ(sync.incomplete_sets(), 1u);
}

TEST(ResultQueue, BlockingQueueWaitsForRoomAndLosesNothing) {
  // A finite source's lanes: a camera that runs ahead waits for the consumer instead of dropping.
  ResultQueue q(1, 4, /*blocking=*/true);
  std::atomic<int> pushed{0};
  std::thread camera([&] {
    for (uint64_t f = 0; f < 100; ++f) {
      EXPECT_TRUE(q.Push(R(0, f, 0)));
      ++pushed;
    }
  });
  std::vector<CameraResult> got;
  while (got.size() < 100) {
    const size_t before = got.size();
    q.PopThrough(100 * kMs, got.size() + 2, &got);  // the consumer takes a little at a time
    EXPECT_LE(got.size() - before, 4u);
    EXPECT_LE(pushed.load(), static_cast<int>(got.size()) + 4);  // never more than the lane ahead
  }
  camera.join();
  for (size_t i = 0; i < got.size(); ++i) EXPECT_EQ(got[i].frame_id, i);
  EXPECT_EQ(q.dropped(0), 0u);
  EXPECT_EQ(q.FrontIds(), std::vector<int64_t>{-1});
  // Close releases a camera waiting for room (shutdown); from then on a full lane drops.
  for (uint64_t f = 0; f < 4; ++f) q.Push(R(0, 100 + f, 0));
  std::thread waiting([&] { EXPECT_FALSE(q.Push(R(0, 104, 0))); });
  q.Close();
  waiting.join();
  EXPECT_EQ(q.dropped(0), 1u);
  EXPECT_EQ(q.FrontIds(), std::vector<int64_t>{101});
}

}  // namespace
}  // namespace yubi
