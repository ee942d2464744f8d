// The control protocol (docs/protocol.md, Control): every request answered with one JSON object,
// what the service is asked to do done, malformed requests refused by what is wrong; and the ZAP
// handler admitting exactly the configured CURVE keys (over inproc sockets only).
#include "server/control.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "util/error.h"

namespace yubi {
namespace {

using nlohmann::json;

class FakeService : public ControlHandler {
 public:
  std::string Status() override { return R"({"schema":"yubi.status/1","cameras_streaming":3})"; }
  std::string RecordStart(const std::string& dir, bool video) override {
    if (!recording.empty()) throw InputError("already recording into " + recording);
    if (dir == "unwritable") throw InputError("unwritable: cannot create the folder");
    recording = dir;
    this->video = video;
    return dir;
  }
  std::optional<RecordingStatus> RecordStop() override {
    if (recording.empty()) return std::nullopt;
    // As the service's recorder: a recording that cannot be finished is stopped all the same.
    const std::string dir = recording;
    recording.clear();
    if (dir == "full") throw std::runtime_error("disk full");
    RecordingStatus r;
    r.dir = dir;
    r.summary.sets = 12;
    r.summary.cameras.emplace_back();
    r.summary.cameras.back().name = "cam0";
    r.summary.cameras.back().ok = 12;
    return r;
  }
  void Shutdown() override { shutdown = true; }
  std::string recording;
  bool video = false;
  bool shutdown = false;
};

json Ask(FakeService* s, const std::string& request) {
  const std::string reply = AnswerControlRequest(request, s);
  json j = json::parse(reply);  // every reply is JSON
  EXPECT_TRUE(j.is_object()) << reply;
  EXPECT_TRUE(j.contains("ok") && j["ok"].is_boolean()) << reply;
  return j;
}

std::string Error(FakeService* s, const std::string& request) {
  const json j = Ask(s, request);
  EXPECT_FALSE(j["ok"].get<bool>()) << j.dump();
  return j.value("error", "");
}

TEST(ControlRequests, EachCommandDoesWhatItSays) {
  FakeService s;
  json j = Ask(&s, R"({"cmd":"status"})");
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["schema"], "yubi.status/1");
  EXPECT_EQ(j["cameras_streaming"], 3);

  j = Ask(&s, R"({"cmd":"record-start","dir":"session1","video":true})");
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["dir"], "session1");
  EXPECT_EQ(j["video"], true);
  EXPECT_EQ(s.recording, "session1");
  EXPECT_TRUE(s.video);
  EXPECT_EQ(Error(&s, R"({"cmd":"record-start","dir":"other"})"),
            "already recording into session1");

  j = Ask(&s, R"({"cmd":"record-stop"})");
  EXPECT_TRUE(j["ok"].get<bool>());
  EXPECT_EQ(j["dir"], "session1");
  EXPECT_EQ(j["frames"], 12);
  EXPECT_EQ(j["cameras"]["cam0"]["ok"], 12);
  EXPECT_EQ(Error(&s, R"({"cmd":"record-stop"})"), "not recording");

  ASSERT_TRUE(Ask(&s, R"({"cmd":"record-start","dir":"full"})")["ok"].get<bool>());
  EXPECT_EQ(Error(&s, R"({"cmd":"record-stop"})"), "recording could not be finished: disk full");
  EXPECT_EQ(Error(&s, R"({"cmd":"record-start","dir":"unwritable"})"),
            "unwritable: cannot create the folder");

  EXPECT_TRUE(Ask(&s, R"({"cmd":"shutdown"})")["ok"].get<bool>());
  EXPECT_TRUE(s.shutdown);
}

// A session with camera nodes: what the nodes answer comes back under "nodes", whatever it is.
class FakeNodesService : public FakeService {
 public:
  std::vector<std::pair<std::string, std::string>> AskNodes(
      const std::function<std::string(const std::string& node)>& make, int timeout_ms) override {
    std::vector<std::pair<std::string, std::string>> r;
    for (const std::string node : {"left", "right"}) {
      asked.push_back(make(node));
      r.emplace_back(node, node == "left" ? R"({"ok":true,"dir":"d"})" : "garbage, not JSON");
    }
    return r;
  }
  CameraReply ControlCamera(const CameraRequest& request) override {
    CameraReply a;
    a.node = "left";
    a.error = "no camera '" + request.camera + "' here";
    return a;
  }
  std::vector<std::string> asked;
};

TEST(ControlRequests, NodesAreAskedAndTheirAnswersComeBackAsJson) {
  FakeNodesService s;
  json j = Ask(&s, R"({"cmd":"record-start","dir":"take","video":true})");
  ASSERT_TRUE(j["ok"].get<bool>()) << j.dump();
  ASSERT_EQ(s.asked.size(), 2u);
  EXPECT_EQ(json::parse(s.asked[0]),
            json({{"cmd", "record-start"}, {"dir", "take/left"}, {"video", true}}));
  EXPECT_EQ(j["nodes"]["left"]["dir"], "d");
  EXPECT_EQ(j["nodes"]["right"]["error"], "node 'right' answered with what is not a JSON object");
  // Not recording here: the nodes are still asked to stop theirs.
  s.recording.clear();
  s.asked.clear();
  j = Ask(&s, R"({"cmd":"record-stop"})");
  EXPECT_FALSE(j["ok"].get<bool>());
  EXPECT_EQ(j["error"], "not recording");
  EXPECT_EQ(s.asked.size(), 2u);
  EXPECT_TRUE(j["nodes"]["left"]["ok"].get<bool>());
  // A camera error names the node that answered it.
  j = Ask(&s, R"({"cmd":"camera-stop","camera":"cam3"})");
  EXPECT_EQ(j["error"], "no camera 'cam3' here");
  EXPECT_EQ(j["node"], "left");
}

TEST(ControlRequests, MalformedRequestsAreRefusedByWhatIsWrong) {
  FakeService s;
  EXPECT_NE(Error(&s, "status").find("malformed request (not JSON)"), std::string::npos);
  EXPECT_NE(Error(&s, "").find("malformed request (not JSON)"), std::string::npos);
  EXPECT_EQ(Error(&s, R"(["status"])"), "malformed request: expected {\"cmd\": \"...\"}");
  EXPECT_EQ(Error(&s, R"({"cmd":7})"), "malformed request: expected {\"cmd\": \"...\"}");
  EXPECT_EQ(Error(&s, R"({"cmd":"reboot"})"),
            "unknown command 'reboot' (expected status, record-start, record-stop, shutdown, "
            "pause, resume, step, camera-set, camera-start, camera-stop)");
  // A service without cameras of its own to control (the handler's default) says so; the request
  // is checked before it reaches the handler.
  EXPECT_EQ(Error(&s, R"({"cmd":"camera-stop","camera":"cam0"})"),
            "this service has no cameras to control");
  EXPECT_EQ(Error(&s, R"({"cmd":"camera-set","camera":"cam0","gain_db":"high"})"),
            "camera-set: \"gain_db\" must be a number of dB in [0, 100]");
  EXPECT_EQ(Error(&s, R"({"cmd":"record-start","dir":"x","video":"yes"})"),
            "record-start: \"video\" must be true or false");
  // Pause and step are a replay's: a live session says so.
  EXPECT_EQ(Error(&s, R"({"cmd":"pause"})"), "pause needs a replay (--source)");
  EXPECT_EQ(Error(&s, R"({"cmd":"step"})"), "step needs a replay (--source)");
  EXPECT_EQ(Error(&s, R"({"cmd":"step","frames":0})"),
            "step: \"frames\" must be a whole number from 1 to 100000");
  EXPECT_EQ(Error(&s, R"({"cmd":"record-start"})"),
            "record-start needs \"dir\": the folder to record into");
  EXPECT_EQ(Error(&s, R"({"cmd":"record-start","dir":""})"),
            "record-start needs \"dir\": the folder to record into");
  // A command that is not UTF-8, quoted in the error: replaced, still JSON.
  const std::string bad = "{\"cmd\":\"\xff\xfe\"}";
  Error(&s, bad);
  EXPECT_NE(Error(&s, "{\"cmd\":\"x\xc3\"}").find("malformed request (not JSON)"),
            std::string::npos);
  EXPECT_FALSE(s.shutdown);
  EXPECT_TRUE(s.recording.empty());
}

TEST(ControlServerTest, AnswersEachRequestAndRefusesSeveralFrames) {
  zmq::context_t ctx(1);
  ServerConfig server;
  server.ctl = "inproc://control-test";
  FakeService s;
  ControlServer control(&ctx, server,
                        [&](const std::string& r) { return AnswerControlRequest(r, &s); });
  zmq::socket_t req(ctx, zmq::socket_type::req);
  req.set(zmq::sockopt::rcvtimeo, 3000);
  req.connect(server.ctl);
  zmq::message_t reply;
  req.send(zmq::buffer(std::string(R"({"cmd":"status"})")), zmq::send_flags::none);
  ASSERT_TRUE(req.recv(reply));
  EXPECT_EQ(json::parse(reply.to_string())["cameras_streaming"], 3);
  req.send(zmq::buffer(std::string(R"({"cmd":)")), zmq::send_flags::sndmore);
  req.send(zmq::buffer(std::string(R"("shutdown"})")), zmq::send_flags::none);
  ASSERT_TRUE(req.recv(reply));
  EXPECT_EQ(json::parse(reply.to_string())["error"], "malformed request: one frame expected");
  EXPECT_FALSE(s.shutdown);
  // An endpoint already bound is refused by name.
  try {
    ControlServer again(&ctx, server, [](const std::string&) { return std::string("{}"); });
    FAIL() << "a second control server bound the same endpoint";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("inproc://control-test: cannot bind"), std::string::npos)
        << e.what();
  }
}

// A PUB socket guarded by CURVE and the ZAP handler: a known client key hears the stream, an
// unknown one gets nothing.
TEST(ZapHandlerTest, AdmitsExactlyTheConfiguredClientKeys) {
  char server_public[41], server_secret[41], known_public[41], known_secret[41], other_public[41],
      other_secret[41];
  ASSERT_EQ(zmq_curve_keypair(server_public, server_secret), 0);
  ASSERT_EQ(zmq_curve_keypair(known_public, known_secret), 0);
  ASSERT_EQ(zmq_curve_keypair(other_public, other_secret), 0);
  zmq::context_t ctx(1);
  ServerConfig server;
  // CURVE needs a transport with a handshake (inproc has none): a socket file of this process.
  const std::string sock =
      (std::filesystem::temp_directory_path() / ("yubi_zap_" + std::to_string(getpid()))).string();
  server.pub = "ipc://" + sock;
  server.curve_secret_key = server_secret;
  server.curve_client_keys = {known_public};
  ZapHandler zap(&ctx, server.curve_client_keys);
  zmq::socket_t pub(ctx, zmq::socket_type::pub);
  BindServerSocket(&pub, server, server.pub);
  auto subscriber = [&](const char* pub_key, const char* sec_key) {
    auto s = std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::sub);
    s->set(zmq::sockopt::curve_serverkey, std::string(server_public));
    s->set(zmq::sockopt::curve_publickey, std::string(pub_key));
    s->set(zmq::sockopt::curve_secretkey, std::string(sec_key));
    s->set(zmq::sockopt::subscribe, "");
    s->set(zmq::sockopt::rcvtimeo, 50);
    s->connect(server.pub);
    return s;
  };
  auto known = subscriber(known_public, known_secret);
  auto other = subscriber(other_public, other_secret);
  int known_got = 0, other_got = 0;
  for (int i = 0; i < 60 && known_got < 5; ++i) {
    pub.send(zmq::buffer(std::string("frame")), zmq::send_flags::dontwait);
    zmq::message_t m;
    if (known->recv(m)) ++known_got;
    if (other->recv(m)) ++other_got;
  }
  EXPECT_GE(known_got, 5);
  EXPECT_EQ(other_got, 0);
  std::filesystem::remove(sock);
}

}  // namespace
}  // namespace yubi
