// The viewer's latest-value slot (decimation, newest-only readers) and its setup checks.
#include "server/viewer.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "util/error.h"

namespace yubi {
namespace {

std::shared_ptr<const std::string> Msg(const std::string& s) {
  return std::make_shared<const std::string>(s);
}

TEST(LatestSlot, DecimatesA120HzStreamTo60Hz) {
  LatestSlot slot(1000000000 / 60);
  int kept = 0;
  for (int k = 0; k < 120; ++k) {
    const int64_t now = k * 1000000000LL / 120;
    if (!slot.Due(now)) continue;
    slot.Put(Msg(std::to_string(k)), now);
    ++kept;
  }
  EXPECT_EQ(kept, 60);
  EXPECT_EQ(slot.seq(), 60u);
}

TEST(LatestSlot, ASlowReaderGetsOnlyTheNewestAndNeverTheSameTwice) {
  LatestSlot slot;
  uint64_t seq = 0;
  for (int k = 0; k < 5; ++k) slot.Put(Msg("frame " + std::to_string(k)), k);
  auto m = slot.WaitNewer(&seq, 0);
  ASSERT_TRUE(m);
  EXPECT_EQ(*m, "frame 4");
  EXPECT_EQ(seq, 5u);
  // Nothing newer: a reader waits its timeout and gets nothing.
  EXPECT_EQ(slot.WaitNewer(&seq, 20000000), nullptr);
  slot.Put(Msg("frame 5"), 5);
  m = slot.WaitNewer(&seq, 0);
  ASSERT_TRUE(m);
  EXPECT_EQ(*m, "frame 5");
}

TEST(LatestSlot, AWaitingReaderWakesForANewMessageAndOnClose) {
  LatestSlot slot;
  uint64_t seq = 0;
  std::thread writer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    slot.Put(Msg("new"), 1);
  });
  auto m = slot.WaitNewer(&seq, 5000000000LL);
  writer.join();
  ASSERT_TRUE(m);
  EXPECT_EQ(*m, "new");
  std::thread closer([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    slot.Close();
  });
  const auto start = std::chrono::steady_clock::now();
  EXPECT_EQ(slot.WaitNewer(&seq, 5000000000LL), nullptr);
  closer.join();
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(2));
}

TEST(CameraImageTap, CopiesNothingUnlessAskedThenAtMostTwiceASecondDownscaled) {
  CameraImageTap tap(2, 500000000, 640);
  // A 1280 x 1024 frame (stride 1300), a bright 4 x 4 spot at (100..103, 200..203).
  std::vector<uint8_t> px(static_cast<size_t>(1300) * 1024, 10);
  for (int y = 200; y < 204; ++y)
    for (int x = 100; x < 104; ++x) px[static_cast<size_t>(y) * 1300 + x] = 250;
  EXPECT_FALSE(tap.Wanted(0, 1000));  // no one asks: nothing is copied
  EXPECT_FALSE(tap.Request(2, 1));
  EXPECT_FALSE(tap.Wanted(7, 1000));
  ASSERT_TRUE(tap.Request(0, 1));
  EXPECT_FALSE(tap.Wanted(1, 1000));  // another camera
  int copies = 0;
  for (int64_t t = 1000; t < 1000 + 2000000000LL; t += 8333333)  // 2 s at 120 Hz
    if (tap.Wanted(0, t)) {
      ++copies;
      tap.Put(0, static_cast<uint64_t>(copies), px.data(), 1280, 1024, 1300);
    }
  EXPECT_EQ(copies, 4);
  uint64_t seq = 0;
  auto got = tap.Take(&seq, 0);
  ASSERT_EQ(got.size(), 1u);  // the newest only
  const CameraImage& img = *got[0];
  EXPECT_EQ(img.camera, 0);
  EXPECT_EQ(img.frame_id, 4u);
  EXPECT_EQ(img.scale, 2);
  EXPECT_EQ(img.width, 640);
  EXPECT_EQ(img.height, 512);
  EXPECT_EQ(img.pixels[static_cast<size_t>(100) * 640 + 50], 250);  // the spot, at half its place
  EXPECT_EQ(img.pixels[static_cast<size_t>(10) * 640 + 10], 10);
  EXPECT_TRUE(tap.Take(&seq, 0).empty());  // taken
  tap.Request(0, -1);
  EXPECT_FALSE(tap.Wanted(0, 5000000000LL));
}

TEST(Viewer, LoopbackAddresses) {
  EXPECT_TRUE(IsLoopbackHttp("127.0.0.1:7780"));
  EXPECT_TRUE(IsLoopbackHttp("localhost:80"));
  EXPECT_TRUE(IsLoopbackHttp("[::1]:7780"));
  EXPECT_FALSE(IsLoopbackHttp("0.0.0.0:7780"));
  EXPECT_FALSE(IsLoopbackHttp("192.168.1.4:7780"));
  EXPECT_EQ(MakeAccessToken().size(), 32u);
  EXPECT_NE(MakeAccessToken(), MakeAccessToken());
}

TEST(Viewer, RefusesABindBeyondLoopbackWithoutATokenAndAMissingPage) {
  const auto dir =
      std::filesystem::temp_directory_path() / ("yubi_viewer_" + std::to_string(getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "index.html") << "<html></html>";
  ViewerOptions o;
  o.root = dir.string();
  o.http = "0.0.0.0:0";
  try {
    ViewerSink v(o, Rig(), "", FrameJsonOptions(), [](const std::string&) { return "{}"; });
    ADD_FAILURE() << "bound beyond loopback without a token";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("needs an access token"), std::string::npos) << e.what();
  }
  o.http = "127.0.0.1:bad";
  EXPECT_THROW(
      ViewerSink(o, Rig(), "", FrameJsonOptions(), [](const std::string&) { return "{}"; }),
      InputError);
  o.http = "127.0.0.1:0";
  o.root = (dir / "none").string();
  try {
    ViewerSink v(o, Rig(), "", FrameJsonOptions(), [](const std::string&) { return "{}"; });
    ADD_FAILURE() << "served without its page";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("index.html"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace yubi
