#include "server/config.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

namespace fs = std::filesystem;

namespace yubi {
namespace {

const std::string kConfigs = std::string(YUBI_SOURCE_DIR) + "/configs";

std::string LoadError(const std::string& text) {
  const fs::path p = fs::path(kConfigs) / ("test_config_" + std::to_string(getpid()) + ".yaml");
  std::ofstream(p) << text;
  std::string err;
  try {
    Config::Load(p.string());
  } catch (const InputError& e) {
    err = e.what();
  }
  fs::remove(p);
  return err;
}

TEST(Config, DemoConfigLoads) {
  const Config c = Config::Load(kConfigs + "/demo.yaml");
  EXPECT_EQ(c.cameras.size(), 6u);
  EXPECT_EQ(c.rig.cameras.size(), 6u);
  EXPECT_EQ(c.fps, 120);
  EXPECT_EQ(c.marker_set_name, "two_finger");
  EXPECT_EQ(c.synthetic.motion.kind, MotionKind::kFree);
  EXPECT_EQ(c.synthetic.render.static_strays_per_camera, 2);
  EXPECT_EQ(c.synthetic.motion.moving_strays, 1);
  EXPECT_EQ(c.synthetic.motion.hand.index_proximal, 40.0);
}

TEST(Config, NodesPairLoadsAndBadNodesAreNamed) {
  const Config c = Config::Load(kConfigs + "/demo_nodes.yaml");
  EXPECT_TRUE(c.cameras.empty());  // nodes instead of cameras: none of its own
  ASSERT_EQ(c.nodes.size(), 2u);
  EXPECT_EQ(c.nodes[1].name, "demo_node_b");
  EXPECT_EQ(c.nodes[1].endpoint, "tcp://127.0.0.1:7731");
  EXPECT_EQ(c.nodes[1].control, "tcp://127.0.0.1:7733");
  const Config a = Config::Load(kConfigs + "/demo_node_a.yaml");
  ASSERT_EQ(a.cameras.size(), 3u);
  EXPECT_EQ(a.cameras[2].name, "cam2");
  EXPECT_EQ(a.rig.cameras.size(), 6u);  // the same rig: every node's cameras
  const std::string head = "rig: demo_rig.yaml\nnodes:\n";
  EXPECT_NE(LoadError(head + "  - {name: a, endpoint: \"tcp://127.0.0.1:1\"}\n" +
                      "  - {name: a, endpoint: \"tcp://127.0.0.1:2\"}\n")
                .find("node 'a' is listed twice"),
            std::string::npos);
  EXPECT_NE(LoadError(head + "  - {name: a, endpoint: \"tcp://10.0.0.2:7730\"}\n")
                .find("node 'a' is beyond loopback: give its curve_server_key"),
            std::string::npos);
  EXPECT_NE(LoadError(head + "  - {name: a, endpoint: \"udp://x\"}\n")
                .find("a node endpoint is tcp://HOST:PORT or ipc://PATH"),
            std::string::npos);
  EXPECT_NE(LoadError(head + "  - {name: a, endpoint: \"tcp://127.0.0.1:1\", control: \"x\"}\n")
                .find("a node's control endpoint is tcp://HOST:PORT or ipc://PATH"),
            std::string::npos);
  EXPECT_NE(LoadError(head + "  - {name: a, endpoint: \"tcp://127.0.0.1:1\", control: " +
                      "\"tcp://127.0.0.1:1\"}\n")
                .find("the node's control endpoint must differ from its endpoint"),
            std::string::npos);
  // Two nodes' control endpoints, or one node's control and another's stream, the same.
  EXPECT_NE(LoadError(head + "  - {name: a, endpoint: \"tcp://127.0.0.1:1\", control: " +
                      "\"tcp://127.0.0.1:3\"}\n  - {name: b, endpoint: \"tcp://127.0.0.1:2\", " +
                      "control: \"tcp://127.0.0.1:3\"}\n")
                .find("nodes[1].control: endpoint 'tcp://127.0.0.1:3' is listed for two nodes"),
            std::string::npos);
  EXPECT_NE(LoadError(head + "  - {name: a, endpoint: \"tcp://127.0.0.1:1\", control: " +
                      "\"tcp://127.0.0.1:2\"}\n  - {name: b, endpoint: \"tcp://127.0.0.1:2\"}\n")
                .find("nodes[1].endpoint: endpoint 'tcp://127.0.0.1:2' is listed for two nodes"),
            std::string::npos);
  const std::string key(40, 'a');
  EXPECT_NE(LoadError(head + "  - {name: a, endpoint: \"tcp://10.0.0.2:7730\", curve_server_key: " +
                      key + "}\n")
                .find("a CURVE node needs the session's own key too"),
            std::string::npos);
}

TEST(Config, RepeatedCameraFaults) {
  const std::string head = "format: yubi.config/1\nrig: demo_rig.yaml\ncameras:\n";
  const fs::path p = fs::path(kConfigs) / ("test_faults_" + std::to_string(getpid()) + ".yaml");
  std::ofstream(p) << head
                   << "  - {name: cam0, faults: {unplug_at_s: 2, unplug_for_s: 1.5, stall_at_s: 6,"
                      " stall_for_s: 1, repeat_every_s: 10}}\n";
  const Config c = Config::Load(p.string());
  fs::remove(p);
  EXPECT_EQ(c.cameras[0].faults.repeat_every_s, 10);
  EXPECT_EQ(c.cameras[0].faults.stall_at_s, 6);
  // A fault that would outlast its period is refused, by key.
  EXPECT_NE(LoadError(head + "  - {name: cam0, faults: {unplug_at_s: 9, unplug_for_s: 2, "
                             "repeat_every_s: 10}}\n")
                .find("repeat_every_s: a repeated fault must end within its period"),
            std::string::npos);
}

TEST(Config, ExampleRigsOfRealCamerasLoad) {
  const Config v = Config::Load(kConfigs + "/v4l2_six.yaml");
  ASSERT_EQ(v.cameras.size(), 6u);
  for (const auto& c : v.cameras) {
    EXPECT_EQ(c.backend, "v4l2");
    EXPECT_EQ(c.device.rfind("/dev/video", 0), 0u);
    EXPECT_EQ(c.settings.width, 1280);
  }
  EXPECT_EQ(v.sync.mode, FrameSyncOptions::Mode::kTimestamp);
  const Config g = Config::Load(kConfigs + "/gige_six.yaml");
  ASSERT_EQ(g.cameras.size(), 6u);
  for (const auto& c : g.cameras) {
    EXPECT_EQ(c.backend, "aravis");
    EXPECT_EQ(c.settings.trigger, TriggerMode::kHardware);
    EXPECT_EQ(c.settings.packet_size, 1500);
  }
  EXPECT_EQ(g.sync.frame_id_bits, 16);
}

TEST(Config, SyncModes) {
  const std::string head = "format: yubi.config/1\nrig: demo_rig.yaml\nfps: 100\n";
  const fs::path p = fs::path(kConfigs) / ("test_sync_" + std::to_string(getpid()) + ".yaml");
  std::ofstream(p) << head << "sync: {mode: interpolate, device_timestamps: true, match_px: 20}\n";
  const Config c = Config::Load(p.string());
  fs::remove(p);
  EXPECT_EQ(c.sync.mode, FrameSyncOptions::Mode::kTimestamp);
  EXPECT_TRUE(c.sync.interpolate);
  EXPECT_EQ(c.sync.tolerance_ns, 7500000);  // 3/4 of a frame by default
  EXPECT_EQ(c.sync.interpolate_match_px, 20);
  EXPECT_NE(LoadError(head + "sync: {mode: interpolate, tolerance_ms: 10}\n")
                .find("sync.tolerance_ms: a frame set must span less than one frame period"),
            std::string::npos);
  EXPECT_NE(LoadError(head + "sync: {mode: timestamp, match_px: 20}\n")
                .find("sync.match_px: only the interpolate mode"),
            std::string::npos);
  EXPECT_NE(
      LoadError(head + "sync: {mode: other}\n").find("expected frame_id, timestamp or interpolate"),
      std::string::npos);
  EXPECT_NE(LoadError(head + "synthetic: {time_offsets_ms: {cam1: -1}}\n")
                .find("synthetic.time_offsets_ms.cam1"),
            std::string::npos);
}

TEST(Config, DetectionThresholdIsAutoOrAGreyLevel) {
  const fs::path p = fs::path(kConfigs) / ("test_threshold_" + std::to_string(getpid()) + ".yaml");
  std::ofstream(p) << "rig: demo_rig.yaml\ndetection: {threshold: 55}\n";
  const Config fixed = Config::Load(p.string());
  std::ofstream(p) << "rig: demo_rig.yaml\ndetection: {threshold: auto}\n";
  const Config automatic = Config::Load(p.string());
  fs::remove(p);
  EXPECT_EQ(fixed.detection.threshold_mode, ThresholdMode::kFixed);
  EXPECT_EQ(fixed.detection.threshold, 55);
  EXPECT_EQ(automatic.detection.threshold_mode, ThresholdMode::kAuto);
  for (const char* bad : {"300", "-1", "bright", "40.5", "[40]"}) {
    const std::string err =
        LoadError(std::string("rig: demo_rig.yaml\ndetection: {threshold: ") + bad + "}\n");
    EXPECT_NE(err.find(":2:24: detection.threshold: "), std::string::npos) << bad << ": " << err;
    EXPECT_NE(err.find("neither auto nor a grey level 0-254"), std::string::npos) << err;
  }
}

TEST(Config, ErrorsNameFileLineAndKey) {
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nfps: fast\n").find(":2:6: fps: expected a number"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nfsp: 100\n").find(":2:1: fsp: unknown key"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: nowhere.yaml\n").find("rig: cannot load the rig"), std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nfps: 0\n").find("fps: value 0 out of range"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nsynthetic: {motion: dance}\n")
                .find("synthetic.motion: unknown motion 'dance'"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\ncameras: [{name: cam0}, {name: cam0}]\n")
                .find("configured twice"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\ncameras: [{name: cam9}]\n").find("no camera 'cam9'"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nsynthetic: {render: {noise_sigma: -1}}\n")
                .find("synthetic.render.noise_sigma: value -1 out of range"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\nsynthetic: {wand: {positions_mm: [0, 100, 200]}}\n")
                .find("unequal"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: [unclosed\n").find("not valid YAML"), std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\ncameras: [{name: cam0, backend: v4l2}]\n")
                .find("missing key 'device'"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\ncameras: [{name: cam0, backend: aravis, id: 10.0.0.1},"
                      " {name: cam1, backend: aravis, id: 10.0.0.1}]\n")
                .find("used by two cameras"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\ncameras: [{name: cam0, backend: firewire}]\n")
                .find("unknown backend 'firewire'"),
            std::string::npos);
  EXPECT_NE(LoadError("rig: demo_rig.yaml\ncameras: [{name: cam0, format: RGB24}]\n")
                .find("unknown pixel format 'RGB24'"),
            std::string::npos);
  EXPECT_NE(
      LoadError(
          "rig: demo_rig.yaml\nserver: {pub: 'tcp://127.0.0.1:1', ctl: 'tcp://127.0.0.1:1'}\n")
          .find("must differ"),
      std::string::npos);
}

}  // namespace
}  // namespace yubi
