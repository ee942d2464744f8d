// AravisCamera against Aravis' simulators: the in-process GigE Vision fake camera on 127.0.0.1
// (real GVCP/GVSP over loopback) and the in-library Fake device.
//
// Every GigE test runs only inside a private network namespace, so that nothing here can reach a
// real network even if the binary is run by hand:
//   unshare -n sh -c 'ip link set lo up; exec ./test_capture_aravis_camera_test'

#include "capture/aravis/aravis_camera.h"

#include <arv.h>
#include <net/if.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <memory>
#include <string>
#include <thread>
#include <vector>

#include "capture/testing/camera_conformance.h"
#include "util/testing/network.h"

namespace yubi {
namespace {

// ---- Safety: private network namespace only ----------------------------------------------------

bool LoopbackUp() {
  const int fd = socket(AF_INET, SOCK_DGRAM, 0);
  if (fd < 0) return false;
  ifreq req{};
  std::strcpy(req.ifr_name, "lo");
  const bool up = ioctl(fd, SIOCGIFFLAGS, &req) == 0 && (req.ifr_flags & IFF_UP) != 0;
  close(fd);
  return up;
}

#define REQUIRE_PRIVATE_NETWORK()                                                       \
  do {                                                                                  \
    std::string why_;                                                                   \
    if (!testing::OnlyLoopback(&why_)) {                                                \
      GTEST_SKIP() << "GigE test skipped outside a private network namespace (" << why_ \
                   << "); run as: unshare -n sh -c 'ip link set lo up; exec TEST'";     \
    }                                                                                   \
    ASSERT_TRUE(LoopbackUp()) << "lo is down in this namespace: ip link set lo up";     \
  } while (0)

// ---- Known marker images -----------------------------------------------------------------------

// Three bright discs on a dark, slightly graded background, placed by the frame's id so that every
// frame differs and a frame mixed from two others shows.
void RenderMarkers(uint64_t raw_id, int w, int h, uint8_t* out) {
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) out[y * w + x] = static_cast<uint8_t>(8 + (x + 2 * y) % 16);
  }
  for (int k = 0; k < 3; ++k) {
    const int cx = static_cast<int>((raw_id * (7 + 5 * k) + 40 * k) % static_cast<uint64_t>(w));
    const int cy = static_cast<int>((raw_id * (3 + 2 * k) + 50 * k) % static_cast<uint64_t>(h));
    const int r = 4 + k;
    for (int y = std::max(0, cy - r); y <= std::min(h - 1, cy + r); ++y) {
      for (int x = std::max(0, cx - r); x <= std::min(w - 1, cx + r); ++x) {
        const int d2 = (x - cx) * (x - cx) + (y - cy) * (y - cy);
        if (d2 <= r * r) out[y * w + x] = static_cast<uint8_t>(255 - 3 * d2 / (r + 1));
      }
    }
  }
}

// The device's 16-bit block id behind an extended frame id (1…65535, then 1 again).
uint64_t Raw16(uint64_t frame_id) { return (frame_id - 1) % 65535 + 1; }

// Fill pattern for Aravis' fake camera: the marker image, as Mono8 or (value << 8) Mono16.
void FillMarkers(ArvBuffer* buffer, void*, guint32, guint32, ArvPixelFormat format) {
  size_t size = 0;
  auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
  const int w = arv_buffer_get_image_width(buffer);
  const int h = arv_buffer_get_image_height(buffer);
  if (data == nullptr || w <= 0 || h <= 0) return;
  const uint64_t id = arv_buffer_get_frame_id(buffer);
  if (format == ARV_PIXEL_FORMAT_MONO_8) {
    RenderMarkers(id, w, h, data);
  } else if (format == ARV_PIXEL_FORMAT_MONO_16) {
    std::vector<uint8_t> v(static_cast<size_t>(w) * h);
    RenderMarkers(id, w, h, v.data());
    for (size_t i = 0; i < v.size(); ++i) {  // little endian, value in the high byte
      data[2 * i] = 0x5a;                    // low bits the >> 8 must drop
      data[2 * i + 1] = v[i];
    }
  }
}

// True when the frame holds exactly the marker image of its id.
::testing::AssertionResult IsMarkerImage(const Frame& f) {
  std::vector<uint8_t> want(static_cast<size_t>(f.width) * f.height);
  RenderMarkers(Raw16(f.frame_id), f.width, f.height, want.data());
  int bad = 0, first = -1;
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      if (f.pixels[y * f.stride + x] != want[y * f.width + x]) {
        if (first < 0) first = y * f.width + x;
        ++bad;
      }
    }
  }
  if (bad == 0) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure()
         << bad << " pixels differ in frame " << f.frame_id << " (first at " << first % f.width
         << "," << first / f.width << ")";
}

// ---- The in-process GigE Vision simulator on 127.0.0.1 ----------------------------------------

class GvFakeCamera {
 public:
  GvFakeCamera() : fake_(arv_gv_fake_camera_new("127.0.0.1", "GV01")) {
    if (running()) {
      arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(fake_), &FillMarkers,
                                       nullptr);
    }
  }
  ~GvFakeCamera() { Kill(); }
  GvFakeCamera(const GvFakeCamera&) = delete;
  GvFakeCamera& operator=(const GvFakeCamera&) = delete;

  bool running() const { return fake_ != nullptr && arv_gv_fake_camera_is_running(fake_); }
  // Fraction of GVSP packets the simulator drops.
  void SetLossRatio(double r) { g_object_set(fake_, "gvsp-lost-ratio", r, nullptr); }
  // The camera dies: its thread stops and its sockets close.
  void Kill() {
    if (fake_ != nullptr) g_object_unref(fake_);
    fake_ = nullptr;
  }

 private:
  ArvGvFakeCamera* fake_;
};

CameraSettings SmallMono8(double fps = 50) {
  CameraSettings s;
  s.width = 320;
  s.height = 240;
  s.format = PixelFormat::kMono8;
  s.fps = fps;
  s.buffer_count = 8;
  return s;
}

double Seconds(std::chrono::steady_clock::time_point since) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - since).count();
}

struct GrabTally {
  int frames = 0, incomplete = 0, timeouts = 0, other = 0;
  std::vector<uint64_t> ids;
  std::vector<int64_t> timestamps;
};

// Grabs `attempts` times; every frame must be the intact marker image of its id.
GrabTally GrabMany(AravisCamera& cam, int attempts, int timeout_ms = 1000) {
  GrabTally t;
  for (int i = 0; i < attempts; ++i) {
    Frame f;
    switch (cam.Grab(timeout_ms, &f)) {
      case GrabStatus::kFrame:
        ++t.frames;
        EXPECT_EQ(f.width, cam.actual().width);
        EXPECT_EQ(f.height, cam.actual().height);
        EXPECT_EQ(f.stride, f.width);
        EXPECT_GT(f.arrival_ns, 0);
        EXPECT_TRUE(IsMarkerImage(f));
        t.ids.push_back(f.frame_id);
        t.timestamps.push_back(f.device_timestamp_ns);
        break;
      case GrabStatus::kIncomplete:
        ++t.incomplete;
        break;
      case GrabStatus::kTimeout:
        ++t.timeouts;
        break;
      default:
        ++t.other;
        break;
    }
  }
  return t;
}

void ExpectIncreasing(const GrabTally& t) {
  for (size_t i = 1; i < t.ids.size(); ++i) {
    EXPECT_GT(t.ids[i], t.ids[i - 1]) << "frame ids must increase (index " << i << ")";
    EXPECT_GT(t.timestamps[i], t.timestamps[i - 1]) << "timestamps must increase";
  }
  for (int64_t ts : t.timestamps) EXPECT_NE(ts, kNoTimestamp);
}

// ---- GigE ---------------------------------------------------------------------------------------

TEST(AravisGigE, StreamsInjectedMarkerImagesIntact) {
  REQUIRE_PRIVATE_NETWORK();
  GvFakeCamera fake;
  ASSERT_TRUE(fake.running()) << "the GigE simulator did not start on 127.0.0.1";

  AravisCamera cam("gige0", "127.0.0.1");
  ASSERT_TRUE(cam.Open()) << "open";
  CameraSettings s = SmallMono8(100);
  s.packet_size = 1400;
  Status st = cam.Configure(s);
  ASSERT_TRUE(st) << st.message;
  EXPECT_EQ(cam.actual().width, 320);
  EXPECT_EQ(cam.actual().height, 240);
  EXPECT_EQ(cam.actual().format, PixelFormat::kMono8);
  EXPECT_EQ(cam.actual().packet_size, 1400);
  EXPECT_NEAR(cam.actual().fps, 100, 1);
  st = cam.Start();
  ASSERT_TRUE(st) << st.message;

  // Long enough to cross the simulator's 16-bit frame counter wrap (it starts near 65400).
  // Loopback loses nothing, but a loaded machine can make the receiver miss packets: a few
  // incomplete frames are allowed, damaged pixels are not (GrabMany checks every frame).
  const GrabTally t = GrabMany(cam, 200);
  EXPECT_GE(t.frames, 160);
  EXPECT_EQ(t.other, 0);
  ExpectIncreasing(t);
  ASSERT_FALSE(t.ids.empty());
  EXPECT_GT(t.ids.back(), 65535u) << "the 16-bit block id wrap should have been crossed";
  const AravisStreamStats stats = cam.stream_stats();
  EXPECT_GE(stats.completed, static_cast<uint64_t>(t.frames));
  EXPECT_EQ(stats.incomplete, static_cast<uint64_t>(t.incomplete));

  st = cam.Stop();
  EXPECT_TRUE(st) << st.message;
  EXPECT_EQ(cam.state(), CameraState::kStopped);
  // Stopped and started again, it keeps delivering.
  ASSERT_TRUE(cam.Start());
  EXPECT_GE(GrabMany(cam, 10).frames, 7);
  cam.Close();
  EXPECT_EQ(cam.state(), CameraState::kClosed);
}

TEST(AravisGigE, Mono16IsConvertedAndRegionApplied) {
  REQUIRE_PRIVATE_NETWORK();
  GvFakeCamera fake;
  ASSERT_TRUE(fake.running());
  AravisCamera cam("gige0", "127.0.0.1");
  ASSERT_TRUE(cam.Open());
  CameraSettings s = SmallMono8();
  s.format = PixelFormat::kMono16;
  s.mono16_shift = 8;
  s.offset_x = 32;
  s.offset_y = 16;
  Status st = cam.Configure(s);
  ASSERT_TRUE(st) << st.message;
  EXPECT_EQ(cam.actual().format, PixelFormat::kMono16);
  EXPECT_EQ(cam.actual().offset_x, 32);
  EXPECT_EQ(cam.actual().offset_y, 16);
  ASSERT_TRUE(cam.Start());
  const GrabTally t = GrabMany(cam, 10);
  EXPECT_GE(t.frames, 7);
  ExpectIncreasing(t);
}

TEST(AravisGigE, PacketLossGivesCountedIncompleteFramesNeverGarbage) {
  REQUIRE_PRIVATE_NETWORK();
  GvFakeCamera fake;
  ASSERT_TRUE(fake.running());
  AravisCamera cam("gige0", "127.0.0.1");
  ASSERT_TRUE(cam.Open());
  ASSERT_TRUE(cam.Configure(SmallMono8(50)));
  ASSERT_TRUE(cam.Start());
  ASSERT_GE(GrabMany(cam, 5).frames, 3);

  // ~57 packets a frame: at 2 % loss about two frames in three lose at least one.
  fake.SetLossRatio(0.02);
  const GrabTally lossy = GrabMany(cam, 40);
  fake.SetLossRatio(0.0);
  EXPECT_GT(lossy.incomplete, 0) << "expected damaged frames at 2 % packet loss";
  EXPECT_EQ(lossy.other, 0);
  ExpectIncreasing(lossy);
  const AravisStreamStats stats = cam.stream_stats();
  EXPECT_GE(stats.incomplete, static_cast<uint64_t>(lossy.incomplete));
  EXPECT_GT(stats.failures, 0u);
  EXPECT_GT(stats.missing_packets, 0u);

  // The loss over, complete frames again.
  GrabMany(cam, 10, 500);  // drain what was still in flight
  EXPECT_GE(GrabMany(cam, 10).frames, 7);
}

TEST(AravisGigE, DeadCameraIsLostInBoundedTimeAndReopensWhenBack) {
  REQUIRE_PRIVATE_NETWORK();
  auto fake = std::make_unique<GvFakeCamera>();
  ASSERT_TRUE(fake->running());
  AravisCamera cam("gige0", "127.0.0.1");
  ASSERT_TRUE(cam.Open());
  ASSERT_TRUE(cam.Configure(SmallMono8()));
  ASSERT_TRUE(cam.Start());
  ASSERT_GE(GrabMany(cam, 5).frames, 3);

  fake.reset();  // the camera dies
  auto t0 = std::chrono::steady_clock::now();
  GrabStatus g = GrabStatus::kFrame;
  int late_frames = 0;
  while (Seconds(t0) < 15) {
    Frame f;
    g = cam.Grab(200, &f);
    if (g == GrabStatus::kLost) break;
    if (g == GrabStatus::kFrame) {
      // Only what was already received before the death, and intact.
      EXPECT_TRUE(IsMarkerImage(f));
      ASSERT_LE(++late_frames, 8) << "frames keep coming from a dead camera";
    }
  }
  ASSERT_EQ(g, GrabStatus::kLost) << "not lost " << Seconds(t0) << " s after the camera died";
  EXPECT_EQ(cam.state(), CameraState::kLost);
  std::printf("lost after %.1f s\n", Seconds(t0));
  EXPECT_LT(Seconds(t0), 12);
  Frame f;
  EXPECT_EQ(cam.Grab(10, &f), GrabStatus::kLost);

  // While it is away, Reopen fails — with a message, in bounded time — and it stays lost.
  t0 = std::chrono::steady_clock::now();
  Status st = cam.Reopen();
  std::printf("failed reopen took %.1f s: %s\n", Seconds(t0), st.message.c_str());
  EXPECT_FALSE(st);
  EXPECT_NE(st.message.find("gige0"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("127.0.0.1"), std::string::npos) << st.message;
  EXPECT_LT(Seconds(t0), 15);
  EXPECT_EQ(cam.state(), CameraState::kLost);

  // A camera on the same address again: Reopen + Start stream as before.
  fake = std::make_unique<GvFakeCamera>();
  ASSERT_TRUE(fake->running());
  t0 = std::chrono::steady_clock::now();
  st = cam.Reopen();
  std::printf("reopen took %.1f s\n", Seconds(t0));
  ASSERT_TRUE(st) << st.message;
  EXPECT_EQ(cam.state(), CameraState::kConfigured);
  EXPECT_EQ(cam.actual().width, 320);
  ASSERT_TRUE(cam.Start());
  const GrabTally t = GrabMany(cam, 10);
  EXPECT_GE(t.frames, 7);
  ExpectIncreasing(t);
}

TEST(AravisGigE, OpeningWhereNothingAnswersFailsClearly) {
  REQUIRE_PRIVATE_NETWORK();
  // Loopback, but no camera there.
  auto t0 = std::chrono::steady_clock::now();
  AravisCamera nobody("cam3", "127.0.0.9");
  Status st = nobody.Open();
  std::printf("open of a silent address took %.1f s: %s\n", Seconds(t0), st.message.c_str());
  EXPECT_FALSE(st);
  EXPECT_LT(Seconds(t0), 10);
  EXPECT_NE(st.message.find("cam3"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("127.0.0.9"), std::string::npos) << st.message;
  EXPECT_EQ(nobody.state(), CameraState::kClosed);

  // No route at all (the namespace has only lo): refused at once.
  t0 = std::chrono::steady_clock::now();
  AravisCamera unroutable("cam4", "192.0.2.1");
  st = unroutable.Open();
  EXPECT_FALSE(st);
  EXPECT_LT(Seconds(t0), 1);
  EXPECT_NE(st.message.find("no route"), std::string::npos) << st.message;
}

TEST(AravisGigE, SoftwareTrigger) {
  REQUIRE_PRIVATE_NETWORK();
  GvFakeCamera fake;
  ASSERT_TRUE(fake.running());
  AravisCamera cam("gige0", "127.0.0.1");
  ASSERT_TRUE(cam.Open());
  CameraSettings s = SmallMono8(0);
  s.trigger = TriggerMode::kSoftware;
  Status st = cam.Configure(s);
  ASSERT_TRUE(st) << st.message;
  ASSERT_TRUE(cam.Start());
  Frame f;
  EXPECT_EQ(cam.Grab(300, &f), GrabStatus::kTimeout) << "no frame without a trigger";
  for (int i = 0; i < 3; ++i) {
    st = cam.Trigger();
    ASSERT_TRUE(st) << st.message;
    ASSERT_EQ(cam.Grab(2000, &f), GrabStatus::kFrame);
    EXPECT_TRUE(IsMarkerImage(f));
  }
}

// ---- No network: state machine, the Fake device, USB3 lookup ------------------------------------

TEST(AravisCamera, WrongStateCallsReturnErrors) {
  AravisCamera cam("fake0", "Fake:W1");
  Frame f;
  EXPECT_FALSE(cam.Configure(SmallMono8()));
  EXPECT_FALSE(cam.Start());
  EXPECT_FALSE(cam.Stop());
  EXPECT_FALSE(cam.Trigger());
  EXPECT_FALSE(cam.Reopen());
  EXPECT_EQ(cam.Grab(10, &f), GrabStatus::kStopped);

  ASSERT_TRUE(cam.Open());
  Status st = cam.Open();
  EXPECT_FALSE(st);
  EXPECT_NE(st.message.find("fake0"), std::string::npos) << st.message;
  EXPECT_FALSE(cam.Start()) << "Start before Configure";
  EXPECT_EQ(cam.Grab(10, &f), GrabStatus::kStopped);

  CameraSettings bad = SmallMono8();
  bad.format = PixelFormat::kMjpeg;
  st = cam.Configure(bad);
  EXPECT_FALSE(st);
  EXPECT_NE(st.message.find("MJPEG"), std::string::npos) << st.message;
  bad = SmallMono8();
  bad.width = 100000;
  EXPECT_FALSE(cam.Configure(bad));
  EXPECT_EQ(cam.state(), CameraState::kOpen);

  ASSERT_TRUE(cam.Configure(SmallMono8()));
  EXPECT_FALSE(cam.Trigger()) << "Trigger while not streaming";
  ASSERT_TRUE(cam.Start());
  EXPECT_FALSE(cam.Start());
  EXPECT_FALSE(cam.Configure(SmallMono8())) << "Configure while streaming";
  EXPECT_FALSE(cam.Trigger()) << "Trigger in free run";
  EXPECT_FALSE(cam.Reopen()) << "Reopen while not lost";
  EXPECT_FALSE(cam.SetFakeFill(nullptr)) << "SetFakeFill while streaming";
  ASSERT_TRUE(cam.Stop());
  EXPECT_EQ(cam.Grab(10, &f), GrabStatus::kStopped);
  cam.Close();
  EXPECT_EQ(cam.state(), CameraState::kClosed);
  EXPECT_TRUE(cam.Open()) << "open again after close";
}

TEST(AravisCamera, FakeDeviceStreamsCustomImages) {
  AravisCamera cam("fake0", "Fake:F1");
  ASSERT_TRUE(
      cam.SetFakeFill([](uint64_t id, int w, int h, uint8_t* px) { RenderMarkers(id, w, h, px); }));
  ASSERT_TRUE(cam.Open());
  Status st = cam.Configure(SmallMono8(200));
  ASSERT_TRUE(st) << st.message;
  ASSERT_TRUE(cam.Start());
  const GrabTally t = GrabMany(cam, 150);  // crosses the 16-bit wrap too
  EXPECT_EQ(t.frames, 150);
  ExpectIncreasing(t);
  for (size_t i = 1; i < t.ids.size(); ++i) EXPECT_LE(t.ids[i] - t.ids[i - 1], 2u);
  EXPECT_GT(t.ids.back(), 65535u);
  EXPECT_EQ(cam.stream_stats().incomplete, 0u);
}

TEST(AravisCamera, FakeDeviceMono16CustomImages) {
  AravisCamera cam("fake0", "Fake:F2");
  ASSERT_TRUE(
      cam.SetFakeFill([](uint64_t id, int w, int h, uint8_t* px) { RenderMarkers(id, w, h, px); }));
  ASSERT_TRUE(cam.Open());
  CameraSettings s = SmallMono8(100);
  s.format = PixelFormat::kMono16;
  s.mono16_shift = 8;
  Status st = cam.Configure(s);
  ASSERT_TRUE(st) << st.message;
  EXPECT_EQ(cam.actual().format, PixelFormat::kMono16);
  ASSERT_TRUE(cam.Start());
  const GrabTally t = GrabMany(cam, 10);
  EXPECT_EQ(t.frames, 10);
  ExpectIncreasing(t);
}

TEST(AravisCamera, FakeDeviceDefaultPattern) {
  // Aravis' own diagonal ramp: (x + y + id) % 255 at the default exposure and gain.
  AravisCamera cam("fake0", "Fake_1");
  ASSERT_TRUE(cam.Open());
  ASSERT_TRUE(cam.Configure(SmallMono8()));
  ASSERT_TRUE(cam.Start());
  Frame f;
  ASSERT_EQ(cam.Grab(2000, &f), GrabStatus::kFrame);
  const uint64_t id = Raw16(f.frame_id);
  int bad = 0;
  for (int y = 0; y < f.height; ++y) {
    for (int x = 0; x < f.width; ++x) {
      bad += f.pixels[y * f.stride + x] != static_cast<uint8_t>((x + y + id) % 255);
    }
  }
  EXPECT_EQ(bad, 0);
}

TEST(AravisCamera, UnknownUsbIdFailsWithoutDiscovery) {
  AravisCamera cam("usb0", "NoSuchVendor-000000");
  Status st = cam.Open();
  EXPECT_FALSE(st);
  EXPECT_NE(st.message.find("usb0"), std::string::npos) << st.message;
  EXPECT_NE(st.message.find("NoSuchVendor-000000"), std::string::npos) << st.message;
  EXPECT_EQ(cam.state(), CameraState::kClosed);
  EXPECT_FALSE(cam.SetFakeFill(nullptr)) << "SetFakeFill on a non-fake id";
}

// ---- The camera state table ------------------------------------------------------------------
//
// The conformance suite of camera.h through AravisCamera on Aravis' in-library Fake device (no
// network). Loss is not scripted here: Aravis only declares a GigE camera lost after its heartbeat
// gives up (about 6 s), which DeadCameraIsLostInBoundedTimeAndReopensWhenBack covers. A camera that
// cannot open is an unknown USB3 Vision id (a local lookup, no discovery).
class AravisFakeBackend : public ConformanceBackend {
 public:
  std::unique_ptr<Camera> Make() override {
    return std::make_unique<AravisCamera>("arvfake", "Fake:C1");
  }
  CameraSettings Settings() const override { return SmallMono8(200); }
  std::unique_ptr<Camera> MakeUnopenable() override {
    return std::make_unique<AravisCamera>("usb0", "NoSuchVendor-000000");
  }
};

INSTANTIATE_TEST_SUITE_P(Aravis, CameraConformance,
                         ::testing::Values(ConformanceCase{
                             "aravis_fake", [] { return std::make_unique<AravisFakeBackend>(); }}),
                         ConformanceCaseName);

}  // namespace
}  // namespace yubi
