// Control reaching camera nodes: a session (`Service`) whose cameras are all on a camera node
// (`CameraNode`, synthetic cameras) is sent control requests on its real REP socket. A camera's
// exposure is set, the camera is stopped and started on the node, and a recording with video has
// the node record its own cameras' video; bad requests are refused with what is wrong.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <thread>
#include <zmq.hpp>

#include "capture/recording.h"
#include "server/node.h"
#include "server/service.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace yubi {
namespace {

std::string Endpoint(int port) { return "tcp://127.0.0.1:" + std::to_string(port); }

class NodeControl : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() / ("yubi_node_control_" + std::to_string(getpid()));
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    const int base = 21000 + static_cast<int>(getpid() % 4000) * 5;
    node_pub_ = Endpoint(base);
    node_ctl_ = Endpoint(base + 1);
    pub_ = Endpoint(base + 2);
    ctl_ = Endpoint(base + 3);
    const fs::path configs = fs::path(YUBI_SOURCE_DIR) / "configs";
    const std::string common =
        "format: yubi.config/1\nrig: " + (configs / "demo_rig.yaml").string() + "\nfps: 30\n";
    Write("node.yaml", common +
                           "cameras:\n  - {name: cam0, backend: synthetic}\n"
                           "  - {name: cam1, backend: synthetic}\n"
                           "synthetic: {motion: free, seed: 3}\n"
                           "server: {pub: \"" +
                           node_pub_ + "\", ctl: \"" + node_ctl_ +
                           "\", status_interval_s: 0.05}\n");
    Write("session.yaml", common +
                              "marker_set: " + (configs / "markersets/two_finger.yaml").string() +
                              "\nnodes:\n  - {name: a, endpoint: \"" + node_pub_ +
                              "\", control: \"" + node_ctl_ + "\"}\n");
    CameraNodeOptions no;
    no.name = "a";
    no.quiet = true;
    no.record_video_every = 3;  // (the encode budget of a busy machine could keep none in 1.5 s)
    node_ = std::make_unique<CameraNode>(Config::Load((dir_ / "node.yaml").string()), no);
    node_thread_ = std::thread([this] { node_->Run(); });
    ServiceOptions so;
    so.status_line = false;
    so.pub = pub_;
    so.ctl = ctl_;
    service_ = std::make_unique<Service>(Config::Load((dir_ / "session.yaml").string()), so);
    service_thread_ = std::thread([this] { service_->Run(); });
  }
  void TearDown() override {
    if (service_) (void)Ask(ctl_, R"({"cmd": "shutdown"})");
    if (service_thread_.joinable()) service_thread_.join();
    if (node_) node_->RequestStop();
    if (node_thread_.joinable()) node_thread_.join();
    if (!getenv("KEEP")) fs::remove_all(dir_);
  }
  void Write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
  }
  // One request on a fresh REQ socket; null when nothing answers in time.
  json Ask(const std::string& endpoint, const std::string& request, int timeout_ms = 8000) {
    zmq::socket_t req(ctx_, zmq::socket_type::req);
    req.set(zmq::sockopt::linger, 0);
    req.set(zmq::sockopt::rcvtimeo, timeout_ms);
    req.connect(endpoint);
    req.send(zmq::buffer(request));
    zmq::message_t m;
    if (!req.recv(m)) return nullptr;
    return json::parse(m.to_string());
  }
  // The node's own count of a camera's frames and its state.
  std::pair<uint64_t, std::string> NodeCamera(const std::string& name) {
    const json s = Ask(node_ctl_, R"({"cmd": "status"})");
    for (const json& c : s.at("cameras"))
      if (c.at("name") == name) return {c.at("frames").get<uint64_t>(), c.at("state")};
    ADD_FAILURE() << "the node has no camera " << name << ": " << s.dump();
    return {0, ""};
  }
  // Waits until the session has heard the node's cameras (control needs to know whose they are).
  void WaitForNode() {
    for (int i = 0; i < 100; ++i) {
      const json s = Ask(ctl_, R"({"cmd": "status"})");
      if (!s.is_null() && s.contains("nodes") && s["nodes"].contains("a") &&
          s["nodes"]["a"].value("live", false) && s["nodes"]["a"]["cameras"].size() == 2)
        return;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    FAIL() << "the session never heard both of the node's cameras";
  }

  fs::path dir_;
  std::string node_pub_, node_ctl_, pub_, ctl_;
  zmq::context_t ctx_{1};
  std::unique_ptr<CameraNode> node_;
  std::unique_ptr<Service> service_;
  std::thread node_thread_, service_thread_;
};

TEST_F(NodeControl, ExposureStopStartAndVideoReachTheNode) {
  WaitForNode();
  if (HasFatalFailure()) return;

  // Exposure: set on the node's camera, and the device's value comes back.
  json r = Ask(ctl_, R"({"cmd": "camera-set", "camera": "cam1", "exposure_us": 1234})");
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_EQ(r["node"], "a");
  EXPECT_EQ(r["camera"], "cam1");
  EXPECT_DOUBLE_EQ(r["exposure_us"].get<double>(), 1234);
  EXPECT_EQ(r["state"], "streaming");

  // Stop: cam1 stops on the node while cam0 goes on; start: it streams again.
  r = Ask(ctl_, R"({"cmd": "camera-stop", "camera": "cam1"})");
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_EQ(r["state"], "stopped");
  // (The node's status is its loop's snapshot, every 50 ms here.)
  for (int i = 0; i < 100 && NodeCamera("cam1").second != "stopped"; ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  const auto [stopped1, state1] = NodeCamera("cam1");
  const auto [running0, state0] = NodeCamera("cam0");
  EXPECT_EQ(state1, "stopped");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_EQ(NodeCamera("cam1").first, stopped1);
  EXPECT_GT(NodeCamera("cam0").first, running0 + 5);
  r = Ask(ctl_, R"({"cmd": "camera-start", "camera": "cam1"})");
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_EQ(r["state"], "streaming");
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  EXPECT_GT(NodeCamera("cam1").first, stopped1 + 5);

  // A recording with video: the session records the observations, the node its cameras' video in
  // a folder of the recording named by the node.
  const fs::path rec = dir_ / "take1";
  r = Ask(ctl_, json{{"cmd", "record-start"}, {"dir", rec.string()}, {"video", true}}.dump());
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  ASSERT_TRUE(r["nodes"]["a"].value("ok", false)) << r.dump();
  EXPECT_EQ(r["nodes"]["a"]["dir"], (rec / "a").string());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  r = Ask(ctl_, R"({"cmd": "record-stop"})", 20000);
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_GT(r["frames"].get<int64_t>(), 10) << r.dump();
  const json node_rec = r["nodes"]["a"];
  ASSERT_TRUE(node_rec.value("ok", false)) << r.dump();
  for (const char* cam : {"cam0", "cam1"})
    EXPECT_GT(node_rec["cameras"][cam]["video"].get<int64_t>(), 0) << node_rec.dump();
  // What the node wrote is a recording yubi reads, with its video.
  const RecordingReader reader = RecordingReader::Open((rec / "a").string());
  EXPECT_TRUE(reader.has_video());
  EXPECT_GT(reader.frame_count(), 10);
  ASSERT_EQ(reader.info().cameras.size(), 2u);
  std::vector<uint8_t> image;
  FrameRow row;
  RecordingReader::CameraStream stream = reader.OpenCamera(1);
  int decoded = 0;
  while (decoded < 3 && stream.Next(&row, &image)) decoded += row.ok && row.video && !image.empty();
  EXPECT_EQ(decoded, 3);
  // The session's own recording holds the rig's cameras (the node's two with observations).
  EXPECT_EQ(RecordingReader::Open(rec.string()).info().cameras.size(), 6u);
}

TEST_F(NodeControl, BadRequestsAreRefusedWithWhatIsWrong) {
  WaitForNode();
  if (HasFatalFailure()) return;
  json r = Ask(ctl_, R"({"cmd": "camera-set", "camera": "cam9", "exposure_us": 100})");
  EXPECT_FALSE(r.value("ok", true));
  EXPECT_NE(r.value("error", "").find("no camera 'cam9'"), std::string::npos) << r.dump();
  // cam4 is in the rig but no node has sent it.
  r = Ask(ctl_, R"({"cmd": "camera-stop", "camera": "cam4"})");
  EXPECT_NE(r.value("error", "").find("no node has sent it"), std::string::npos) << r.dump();
  r = Ask(ctl_, R"({"cmd": "camera-set", "camera": "cam0"})");
  EXPECT_EQ(r.value("error", ""), "camera-set needs \"exposure_us\" or \"gain_db\"");
  r = Ask(ctl_, R"({"cmd": "camera-set", "camera": "cam0", "exposure_us": -5})");
  EXPECT_NE(r.value("error", "").find("exposure_us"), std::string::npos) << r.dump();
  r = Ask(ctl_, R"({"cmd": "camera-start"})");
  EXPECT_NE(r.value("error", "").find("needs \"camera\""), std::string::npos) << r.dump();
  // The session and the node go on.
  r = Ask(ctl_, R"({"cmd": "camera-set", "camera": "cam0", "gain_db": 3})");
  ASSERT_TRUE(r.value("ok", false)) << r.dump();
  EXPECT_DOUBLE_EQ(r["gain_db"].get<double>(), 3);
}

}  // namespace
}  // namespace yubi
