// The live service with a GigE Vision camera (Aravis' fake camera over real GVCP/GVSP on
// loopback) next to synthetic ones: the camera is killed, the status shows it lost while frames
// go on from the others, and it rejoins when it comes back. Runs only inside a private network
// namespace (ctest wraps it in `unshare -n`).
#include <gtest/gtest.h>
#include <net/if.h>

#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "capture/recording.h"
#include "client/yubi_client.h"
#include "tests/serve_util.h"
#include "util/testing/network.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace yubi {
namespace {

pid_t StartFakeCamera() {
  const pid_t pid = fork();
  if (pid == 0) {
    freopen("/dev/null", "w", stdout);
    freopen("/dev/null", "w", stderr);
    execl("/usr/bin/arv-fake-gv-camera-0.8", "arv-fake-gv-camera-0.8", "-i", "127.0.0.1", "-s",
          "YUBI01", static_cast<char*>(nullptr));
    _exit(127);
  }
  return pid;
}

void Stop(pid_t pid) {
  kill(pid, SIGKILL);
  waitpid(pid, nullptr, 0);
}

json Status(const std::string& ctl) {
  client::Controller c(ctl);
  return json::parse(c.Command("status", 3000));
}

TEST(GigEServe, KilledCameraIsLostOthersGoOnAndItRejoins) {
  if (!testing::OnlyLoopback())
    GTEST_SKIP()
        << "needs a private network namespace: unshare -n sh -c 'ip link set lo up; exec TEST'";
  const fs::path dir = fs::temp_directory_path() / ("yubi_gige_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  // The half-size demo rig plus the GigE camera (320×240) where cam5 is.
  testing::HalfDemoRig(dir);
  Rig rig = Rig::Load((dir / "rig.yaml").string());
  PinholeCamera g = rig.cameras[5];
  g.name = "gige";
  g.width = 320;
  g.height = 240;
  g.fx /= 2;
  g.fy /= 2;
  g.cx = 159.5;
  g.cy = 119.5;
  rig.cameras.push_back(g);
  rig.Save((dir / "rig.yaml").string());
  const std::string cfg = (dir / "config.yaml").string();
  std::ofstream(cfg)
      << "format: yubi.config/1\nrig: rig.yaml\nfps: 25\n"
      << "cameras:\n  - {name: cam0}\n  - {name: cam1}\n  - {name: cam2}\n"
      << "  - {name: cam3}\n  - {name: cam4}\n"
      << "  - {name: gige, backend: aravis, id: 127.0.0.1, width: 320, height: 240, fps: 25}\n"
      << "sync: {mode: timestamp, tolerance_ms: 5, deadline_ms: 60, absent_after_ms: 500}\n";

  pid_t fake = StartFakeCamera();
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  testing::ServeProcess serve({"--config", cfg}, 17500);
  json s;
  for (int i = 0;
       i < 50 && !(s.contains("cameras") && s["cameras"]["gige"]["frames"].get<int>() > 10); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    try {
      s = Status(serve.ctl());
    } catch (const std::exception&) {
    }
  }
  ASSERT_TRUE(s.contains("cameras")) << serve.Log();
  EXPECT_EQ(s["cameras"]["gige"]["state"], "streaming") << s.dump();
  EXPECT_GT(s["cameras"]["gige"]["frames"].get<int>(), 10);

  // Unplugged: the camera process dies.
  Stop(fake);
  const auto t_kill = std::chrono::steady_clock::now();
  bool lost = false;
  int64_t frames_at_loss = 0;
  while (!lost && std::chrono::steady_clock::now() - t_kill < std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    s = Status(serve.ctl());
    lost = s["cameras"]["gige"]["state"] == "lost";
    frames_at_loss = s["pipeline"]["frames"];
  }
  ASSERT_TRUE(lost) << s.dump();
  std::this_thread::sleep_for(std::chrono::seconds(1));
  s = Status(serve.ctl());
  EXPECT_GT(s["pipeline"]["frames"].get<int64_t>(), frames_at_loss + 15);  // the others go on
  EXPECT_EQ(s["cameras"]["cam0"]["state"], "streaming");

  // Plugged back in.
  fake = StartFakeCamera();
  bool back = false;
  const auto t_back = std::chrono::steady_clock::now();
  int gige_frames = 0;
  while (!back && std::chrono::steady_clock::now() - t_back < std::chrono::seconds(20)) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    s = Status(serve.ctl());
    gige_frames = s["cameras"]["gige"]["frames"];
    back = s["cameras"]["gige"]["state"] == "streaming";
  }
  EXPECT_TRUE(back) << s.dump();
  // And its frames flow again (the new camera process may take a moment to stream).
  bool flowing = false;
  for (int i = 0; i < 75 && !flowing; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    s = Status(serve.ctl());
    flowing = s["cameras"]["gige"]["frames"].get<int>() > gige_frames + 10;
  }
  EXPECT_TRUE(flowing) << s.dump();
  EXPECT_GE(s["cameras"]["gige"]["lost"].get<int>(), 1);
  client::Controller(serve.ctl()).Command("shutdown");
  EXPECT_EQ(serve.Wait(30), 0) << serve.Log();
  Stop(fake);
  fs::remove_all(dir);
}

// A GigE camera that delivers another size than the rig calibrates it at (the fake camera's
// default 2048x2048, or 640x480 asked for in the config, against 1280x1024): `yubi record` once
// read past its images. It is refused with both sizes named, the synthetic cameras are recorded,
// and nothing crashes.
TEST(GigERecord, ACameraOfAnotherSizeThanTheRigIsRefusedByName) {
  if (!testing::OnlyLoopback())
    GTEST_SKIP()
        << "needs a private network namespace: unshare -n sh -c 'ip link set lo up; exec TEST'";
  const fs::path dir = fs::temp_directory_path() / ("yubi_gige_size_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  testing::HalfDemoRig(dir);
  Rig rig = Rig::Load((dir / "rig.yaml").string());
  PinholeCamera g = rig.cameras[5];
  g.name = "gige";
  g.width = 1280;
  g.height = 1024;
  rig.cameras.push_back(g);
  rig.Save((dir / "rig.yaml").string());
  const pid_t fake = StartFakeCamera();
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  for (const std::string size : {"", ", width: 640, height: 480"}) {
    const std::string cfg = (dir / "config.yaml").string();
    std::ofstream(cfg)
        << "format: yubi.config/1\nrig: rig.yaml\nfps: 25\n"
        << "cameras:\n  - {name: cam0}\n  - {name: cam1}\n"
        << "  - {name: gige, backend: aravis, id: 127.0.0.1, fps: 25" << size << "}\n"
        << "sync: {mode: timestamp, tolerance_ms: 5, deadline_ms: 60, absent_after_ms: 500}\n";
    for (const char* video : {"raw", "none"}) {
      const fs::path out = dir / (std::string("rec_") + video);
      fs::remove_all(out);
      const auto r =
          testing::RunCommand(testing::Yubi() + " record --config " + cfg +
                              " --seconds 1 --video " + video + " --out " + out.string());
      EXPECT_EQ(r.exit_code, 0) << r.output;
      EXPECT_NE(r.output.find(size.empty() ? "gige: delivers 2048x2048" : "gige: delivers 640x480"),
                std::string::npos)
          << r.output;
      EXPECT_NE(r.output.find("the rig calibrates it at 1280x1024"), std::string::npos) << r.output;
      const RecordingReader rec = RecordingReader::Open(out.string());
      EXPECT_GT(rec.frame_count(), 10) << r.output;
    }
  }
  Stop(fake);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace yubi
