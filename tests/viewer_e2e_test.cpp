// The live viewer in a real browser: yubi serve on six small synthetic cameras and on a replay,
// the page in headless Chromium driven over the DevTools protocol (tests/viewer_cdp.py), and the
// viewer's WebSocket under bad input (tools/viewer_probe.py).
#include <gtest/gtest.h>

#include <filesystem>
#include <string>

#include "tests/serve_util.h"

namespace fs = std::filesystem;

namespace yubi {
namespace {

using testing::RunCommand;
using testing::ServeProcess;
using testing::TestConfig;
using testing::Yubi;

int NextPort() {
  static int port = 19000 + (getpid() % 400) * 10;
  port += 3;
  return port;
}

const std::string kPython = "/usr/bin/python3 " + std::string(YUBI_SOURCE_DIR);

class Viewer : public testing::TempDirTest {
 protected:
  // Runs the page checks; skips when there is no Chromium.
  void CheckPage(const ServeProcess& serve, const std::string& http, const std::string& token,
                 bool replay) {
    const std::string shots = (dir_ / "shots").string();
    const auto r = RunCommand(kPython + "/tests/viewer_cdp.py --url 'http://" + http +
                              "/?token=" + token + "' --ctl " + serve.ctl() + " --yubi " + Yubi() +
                              (replay ? " --replay" : "") + " --shots " + shots);
    if (r.exit_code == 77) GTEST_SKIP() << r.output;
    EXPECT_EQ(r.exit_code, 0) << r.output << "\n" << serve.Log();
    EXPECT_TRUE(fs::exists(shots + "/view3d.png")) << r.output;
    // YUBI_VIEWER_SHOTS keeps the screenshots for a look at them.
    if (const char* keep = std::getenv("YUBI_VIEWER_SHOTS"))
      fs::copy(shots, std::string(keep) + (replay ? "/replay" : "/live"),
               fs::copy_options::recursive | fs::copy_options::overwrite_existing);
  }
};

TEST_F(Viewer, LiveSessionInChromiumAndBadInput) {
  const std::string cfg = TestConfig(dir_, "", "config.yaml", 60);
  const int port = NextPort();
  const std::string http = "127.0.0.1:" + std::to_string(port + 2);
  ServeProcess serve({"--config", cfg, "--http", http, "--http-token", "t0ken"}, port);
  CheckPage(serve, http, "t0ken", false);
  const auto r = RunCommand(kPython + "/tools/viewer_probe.py bad-input --http " + http +
                            " --token t0ken --ctl " + serve.ctl());
  EXPECT_EQ(r.exit_code, 0) << r.output << "\n" << serve.Log();
  serve.Signal(SIGTERM);
  EXPECT_EQ(serve.Wait(20), 0) << serve.Log();
}

TEST_F(Viewer, ReplayPausesAndSteps) {
  const std::string cfg = TestConfig(dir_);
  const std::string rec = std::string(YUBI_SOURCE_DIR) + "/tests/data/replay_grasp";
  const int port = NextPort();
  const std::string http = "127.0.0.1:" + std::to_string(port + 2);
  ServeProcess serve({"--config", cfg, "--source", rec, "--paused", "--http", http}, port);
  CheckPage(serve, http, "", true);
  // Resumed, the replay runs to its end and the service stops by itself.
  EXPECT_EQ(serve.Wait(20), 0) << serve.Log();
}

}  // namespace
}  // namespace yubi
