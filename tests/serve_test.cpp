// The live service end to end, as users run it: replay, clients in C++ and Python, control,
// recording, faults, CURVE, signals.
#include <gtest/gtest.h>
#include <zmq.h>

#include <filesystem>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "capture/recording.h"
#include "client/yubi_client.h"
#include "tests/serve_util.h"
#include "tracking/markers_csv.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace yubi {
namespace {

using testing::RunCommand;
using testing::ServeProcess;
using testing::TestConfig;
using testing::Yubi;

int NextPort() {
  static int port = 17000 + (getpid() % 500) * 20;
  port += 2;
  return port;
}

class Serve : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("yubi_serve_" + std::to_string(getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(dir_);
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  json Ctl(const std::string& endpoint, const std::string& request) {
    client::Controller c(endpoint);
    return json::parse(c.Request(request, 3000));
  }
  json WaitStatus(const std::string& ctl, double seconds = 10) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      try {
        json s = Ctl(ctl, R"({"cmd":"status"})");
        if (s.contains("pipeline")) return s;
      } catch (const std::exception&) {
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return json();
  }
  fs::path dir_;
};

TEST_F(Serve, ReplayStreamsTheRecordingsMarkersToCppAndPythonClients) {
  const std::string cfg = TestConfig(dir_,
                                     "synthetic: {motion: grasp, seed: 3, stray_reflections: "
                                     "{static_per_camera: 1, moving: 1}}\n");
  const fs::path rec = dir_ / "rec";
  ASSERT_EQ(RunCommand(Yubi() + " synth --config " + cfg + " --seconds 1.5 --out " + rec.string())
                .exit_code,
            0);
  // The same recording through yubi track, for the accuracy to match.
  const auto track = RunCommand(Yubi() + " track --recording " + rec.string() + " --config " + cfg +
                                " --out " + (dir_ / "track.csv").string());
  ASSERT_EQ(track.exit_code, 0) << track.output;

  const int port = NextPort();
  // Clients first, so that they hear the stream from its start.
  client::Subscriber sub("tcp://127.0.0.1:" + std::to_string(port));
  const std::string py_out = (dir_ / "py.txt").string();
  std::thread py([&] {
    RunCommand("/usr/bin/python3 " + std::string(YUBI_SOURCE_DIR) +
               "/tools/clients/yubi_client.py --json --timeout 8 --endpoint tcp://127.0.0.1:" +
               std::to_string(port) + " > " + py_out);
  });
  std::this_thread::sleep_for(std::chrono::milliseconds(700));
  ServeProcess serve({"--config", cfg, "--source", rec.string()}, port);
  std::map<int64_t, client::FrameMessage> got;
  while (true) {
    auto f = sub.ReceiveFrame(3000);
    if (!f) break;
    got[f->frame] = *f;
  }
  EXPECT_EQ(serve.Wait(10), 0) << serve.Log();
  py.join();
  // Every frame set of the recording arrives, numbered as in the recording.
  EXPECT_GE(got.size(), 170u);
  EXPECT_LE(got.rbegin()->first, 179);
  // Same points as yubi track, frame by frame.
  const auto tracked = ReadMarkersCsv((dir_ / "track.csv").string());
  int compared = 0;
  for (const MarkerFrame& t : tracked) {
    auto it = got.find(t.frame);
    if (it == got.end()) continue;
    const auto& f = it->second;
    ASSERT_EQ(f.markers.size() + f.unlabeled.size(), t.points.size()) << "frame " << t.frame;
    for (const MarkerPoint& p : t.points) {
      double best = 1e9;
      for (const auto* list : {&f.markers, &f.unlabeled})
        for (const auto& q : *list)
          best =
              std::min(best, (p.position - Eigen::Vector3d(q.pos[0], q.pos[1], q.pos[2])).norm());
      EXPECT_LT(best, 0.002) << "frame " << t.frame;  // JSON keeps 3 decimals
    }
    ++compared;
  }
  EXPECT_GE(compared, 170);
  // Against ground truth: yubi eval on what the service streamed.
  std::vector<MarkerFrame> streamed;
  for (auto& [frame, f] : got) {
    MarkerFrame m;
    m.frame = frame;
    for (const auto* list : {&f.markers, &f.unlabeled})
      for (const auto& q : *list) {
        MarkerPoint p;
        p.label = q.label.empty() ? "unlabeled" : q.label;
        p.position = {q.pos[0], q.pos[1], q.pos[2]};
        p.cameras = q.cameras;
        p.filled = !q.measured();  // filled by the model: not the cameras' to score
        m.points.push_back(p);
      }
    streamed.push_back(m);
  }
  WriteMarkersCsv((dir_ / "streamed.csv").string(), streamed);
  const auto ev = RunCommand(Yubi() + " eval --json --recording " + rec.string() + " --markers " +
                             (dir_ / "streamed.csv").string());
  ASSERT_EQ(ev.exit_code, 0) << ev.output;
  const json e = json::parse(ev.output);
  EXPECT_LT(e["error_mm"]["rms"].get<double>(), 0.5);
  // Frames a subscriber missed while it joined count as not reconstructed: judged on those it got.
  EXPECT_GT(e["reconstruction"]["fraction"].get<double>(),
            0.99 * static_cast<double>(got.size()) / static_cast<double>(tracked.size()));
  // The Python client saw the same stream.
  std::ifstream in(py_out);
  std::string line;
  int py_frames = 0;
  while (std::getline(in, line)) {
    const json j = json::parse(line);
    EXPECT_EQ(j["schema"], "yubi.frame/2");
    auto it = got.find(j["frame"].get<int64_t>());
    if (it != got.end()) {
      EXPECT_EQ(j["markers"].size() + j["unlabeled"].size(),
                it->second.markers.size() + it->second.unlabeled.size());
    }
    ++py_frames;
  }
  EXPECT_GE(py_frames, 170);
}

TEST_F(Serve, ControlCommandsAndBadRequests) {
  const std::string cfg = TestConfig(dir_);
  ServeProcess serve({"--config", cfg}, NextPort());
  ASSERT_FALSE(WaitStatus(serve.ctl()).is_null()) << serve.Log();
  const json s = Ctl(serve.ctl(), R"({"cmd":"status"})");
  EXPECT_TRUE(s["ok"].get<bool>());
  EXPECT_EQ(s["schema"], "yubi.status/1");
  EXPECT_EQ(s["cameras"].size(), 6u);
  // Bad requests get an error reply and the service runs on.
  EXPECT_FALSE(Ctl(serve.ctl(), "not json")["ok"].get<bool>());
  EXPECT_NE(
      Ctl(serve.ctl(), R"({"cmd":"dance"})")["error"].get<std::string>().find("unknown command"),
      std::string::npos);
  EXPECT_FALSE(Ctl(serve.ctl(), R"({"command":"status"})")["ok"].get<bool>());
  EXPECT_FALSE(Ctl(serve.ctl(), R"([1,2,3])")["ok"].get<bool>());
  EXPECT_FALSE(Ctl(serve.ctl(), R"({"cmd":"record-start"})")["ok"].get<bool>());
  EXPECT_FALSE(Ctl(serve.ctl(), R"({"cmd":"record-stop"})")["ok"].get<bool>());
  // Bytes that are not UTF-8, bare and inside a JSON string: the error reply quotes what it could
  // not parse, and must itself be valid JSON (this once ended the service).
  std::string garbage;
  for (int i = 0; i < 64; ++i) garbage += std::string("\xff\xfe\x00", 3);
  for (const std::string& bad :
       {garbage, std::string("{\"cmd\":\"\xff\xfe\"}"),
        std::string("{\"cmd\":\"record-start\",\"dir\":\"\xc3\x28\"}"), std::string("\xc0\xaf")}) {
    const json reply = Ctl(serve.ctl(), bad);
    EXPECT_FALSE(reply["ok"].get<bool>()) << reply;
    EXPECT_FALSE(reply["error"].get<std::string>().empty());
  }
  {
    // An oversized request is dropped by the socket; the client hears nothing, the service lives.
    client::Controller big(serve.ctl());
    EXPECT_THROW(big.Request(std::string(1 << 20, 'x'), 1000), std::runtime_error);
  }
  EXPECT_TRUE(Ctl(serve.ctl(), R"({"cmd":"status"})")["ok"].get<bool>());
  // yubi ctl and yubi sub.
  auto r = RunCommand(Yubi() + " sub --count 3 --endpoint " + serve.pub());
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(std::count(r.output.begin(), r.output.end(), '\n'), 3);
  r = RunCommand(Yubi() + " sub --topic status --count 1 --endpoint " + serve.pub());
  EXPECT_NE(r.output.find("yubi.status/1"), std::string::npos) << r.output;
  r = RunCommand(Yubi() + " ctl --endpoint " + serve.ctl() + " frobnicate");
  EXPECT_NE(r.exit_code, 0);
  r = RunCommand(Yubi() + " ctl --endpoint " + serve.ctl() + " shutdown");
  EXPECT_EQ(r.exit_code, 0) << r.output;
  EXPECT_EQ(serve.Wait(10), 0) << serve.Log();
}

TEST_F(Serve, LiveRecordingReplaysToTheSameMarkers) {
  // 20 Hz, so that the encoder keeps up with six cameras on two cores and every image is recorded.
  const std::string cfg =
      TestConfig(dir_, "synthetic: {motion: free, seed: 5}\n", "config.yaml", 20);
  ServeProcess serve({"--config", cfg, "--record-video"}, NextPort());
  ASSERT_FALSE(WaitStatus(serve.ctl()).is_null()) << serve.Log();
  const fs::path rec = dir_ / "live";
  const json started = Ctl(
      serve.ctl(), json{{"cmd", "record-start"}, {"dir", rec.string()}, {"video", true}}.dump());
  ASSERT_TRUE(started["ok"].get<bool>()) << started.dump();
  EXPECT_FALSE(
      Ctl(serve.ctl(), json{{"cmd", "record-start"}, {"dir", (dir_ / "b").string()}}.dump())["ok"]
          .get<bool>());
  std::this_thread::sleep_for(std::chrono::milliseconds(3000));
  const json stopped = Ctl(serve.ctl(), R"({"cmd":"record-stop"})");
  ASSERT_TRUE(stopped["ok"].get<bool>()) << stopped.dump();
  EXPECT_GT(stopped["frames"].get<int>(), 50);
  EXPECT_EQ(stopped["dropped_images"].get<int>(), 0);
  Ctl(serve.ctl(), R"({"cmd":"shutdown"})");
  EXPECT_EQ(serve.Wait(10), 0);

  const RecordingReader r = RecordingReader::Open(rec.string());
  EXPECT_TRUE(r.info().complete);
  EXPECT_TRUE(r.has_blobs());
  EXPECT_TRUE(r.has_video());
  // yubi track over the recorded 2-D observations gives the markers recorded live (after the
  // first second, when the live tracker's history before the recording no longer matters).
  const int64_t settled = 20;
  auto t = RunCommand(Yubi() + " track --from-blobs --recording " + rec.string() + " --config " +
                      cfg + " --out " + (dir_ / "replay.csv").string());
  ASSERT_EQ(t.exit_code, 0) << t.output;
  const auto live = ReadMarkersCsv((rec / "markers.csv").string());
  const auto replay = ReadMarkersCsv((dir_ / "replay.csv").string());
  std::map<int64_t, const MarkerFrame*> by_frame;
  for (const auto& f : replay) by_frame[f.frame] = &f;
  int same = 0, compared = 0;
  for (const auto& f : live) {
    if (f.frame < settled) continue;
    auto it = by_frame.find(f.frame);
    if (it == by_frame.end()) continue;
    ++compared;
    bool eq = it->second->points.size() == f.points.size();
    for (size_t i = 0; eq && i < f.points.size(); ++i)
      eq = (it->second->points[i].position - f.points[i].position).norm() < 1e-6 &&
           it->second->points[i].label == f.points[i].label;
    same += eq;
  }
  EXPECT_GT(compared, 30);
  EXPECT_EQ(same, compared);
  // And through the video, yubi track sees the same images: the same markers.
  t = RunCommand(Yubi() + " track --recording " + rec.string() + " --config " + cfg + " --out " +
                 (dir_ / "video.csv").string());
  ASSERT_EQ(t.exit_code, 0) << t.output;
  const auto from_video = ReadMarkersCsv((dir_ / "video.csv").string());
  std::map<int64_t, const MarkerFrame*> video_by_frame;
  for (const auto& f : from_video) video_by_frame[f.frame] = &f;
  int same_video = 0;
  compared = 0;
  for (const auto& f : live) {
    if (f.frame < settled || !video_by_frame.count(f.frame)) continue;
    const MarkerFrame* v = video_by_frame[f.frame];
    ++compared;
    bool eq = v->points.size() == f.points.size();
    for (size_t i = 0; eq && i < f.points.size(); ++i)
      eq = (v->points[i].position - f.points[i].position).norm() < 1e-6;
    same_video += eq;
  }
  EXPECT_GT(compared, 30);
  EXPECT_EQ(same_video, compared);
}

TEST_F(Serve, UnpluggedCameraIsShownAndRejoins) {
  const std::string cfg = TestConfig(dir_,
                                     "cameras:\n"
                                     "  - {name: cam0}\n  - {name: cam1}\n  - {name: cam2, faults: "
                                     "{unplug_at_s: 1.0, unplug_for_s: 1.5}}\n"
                                     "  - {name: cam3}\n  - {name: cam4}\n  - {name: cam5}\n");
  ServeProcess serve({"--config", cfg}, NextPort());
  ASSERT_FALSE(WaitStatus(serve.ctl()).is_null()) << serve.Log();
  bool saw_lost = false, saw_back = false;
  int64_t frames_while_lost = -1;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(6);
  while (std::chrono::steady_clock::now() < end && !saw_back) {
    const json s = Ctl(serve.ctl(), R"({"cmd":"status"})");
    const std::string state = s["cameras"]["cam2"]["state"];
    if (state == "lost" && !saw_lost) {
      saw_lost = true;
      frames_while_lost = s["pipeline"]["frames"];
    }
    if (saw_lost && state == "streaming") saw_back = true;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  EXPECT_TRUE(saw_lost);
  EXPECT_TRUE(saw_back);
  client::Subscriber sub(serve.pub());
  auto f = sub.ReceiveFrame(2000);
  ASSERT_TRUE(f.has_value());
  const json s = Ctl(serve.ctl(), R"({"cmd":"status"})");
  EXPECT_GT(s["pipeline"]["frames"].get<int64_t>(), frames_while_lost + 100);  // frames went on
  EXPECT_EQ(s["cameras"]["cam2"]["lost"].get<int>(), 1);
  // A camera away is no overload: its sets go out without it, none is dropped.
  EXPECT_EQ(s["pipeline"]["dropped_sets"].get<int64_t>(), 0);
  EXPECT_EQ(f->dropped_sets, 0);
  Ctl(serve.ctl(), R"({"cmd":"shutdown"})");
  EXPECT_EQ(serve.Wait(10), 0);
}

TEST_F(Serve, StalledSubscriberDoesNotSlowThePipeline) {
  const std::string cfg = TestConfig(dir_);
  ServeProcess serve({"--config", cfg}, NextPort());
  ASSERT_FALSE(WaitStatus(serve.ctl()).is_null()) << serve.Log();
  // A subscriber that never reads.
  void* ctx = zmq_ctx_new();
  void* s = zmq_socket(ctx, ZMQ_SUB);
  int hwm = 10;
  zmq_setsockopt(s, ZMQ_RCVHWM, &hwm, sizeof(hwm));
  zmq_setsockopt(s, ZMQ_SUBSCRIBE, "", 0);
  zmq_connect(s, serve.pub().c_str());
  const int64_t f0 = Ctl(serve.ctl(), R"({"cmd":"status"})")["pipeline"]["frames"];
  std::this_thread::sleep_for(std::chrono::seconds(2));
  const json st = Ctl(serve.ctl(), R"({"cmd":"status"})");
  const int64_t f1 = st["pipeline"]["frames"];
  EXPECT_NEAR(double(f1 - f0), 240.0, 30.0);  // still 120 frame sets a second
  // A publisher that waited for the reader would hold every set for the whole stall (seconds). The
  // bound is six frame periods: wide enough for a loaded machine, far below a stall. How fast the
  // pipeline is belongs to the benchmarks, not here.
  EXPECT_LT(st["pipeline"]["latency_us"]["p99"].get<int64_t>(), 50000);
  int zero = 0;
  zmq_setsockopt(s, ZMQ_LINGER, &zero, sizeof(zero));
  zmq_close(s);  // and vanishes
  zmq_ctx_term(ctx);
  EXPECT_TRUE(Ctl(serve.ctl(), R"({"cmd":"status"})")["ok"].get<bool>());
  Ctl(serve.ctl(), R"({"cmd":"shutdown"})");
  EXPECT_EQ(serve.Wait(10), 0);
}

TEST_F(Serve, SigtermFinalisesTheRecordingAndKillLosesOnlyTheLastSecond) {
  const std::string cfg = TestConfig(dir_);
  {
    ServeProcess serve({"--config", cfg, "--record", (dir_ / "a").string()}, NextPort());
    ASSERT_FALSE(WaitStatus(serve.ctl()).is_null()) << serve.Log();
    std::this_thread::sleep_for(std::chrono::milliseconds(1500));
    serve.Signal(SIGTERM);
    EXPECT_EQ(serve.Wait(10), 0) << serve.Log();
    const RecordingReader r = RecordingReader::Open((dir_ / "a").string());
    EXPECT_TRUE(r.info().complete);
    EXPECT_GT(r.frame_count(), 100);
  }
  {
    ServeProcess serve({"--config", cfg, "--record", (dir_ / "b").string()}, NextPort());
    ASSERT_FALSE(WaitStatus(serve.ctl()).is_null()) << serve.Log();
    std::this_thread::sleep_for(std::chrono::milliseconds(3000));
    serve.Signal(SIGKILL);
    serve.Wait(5);
    RecordingReader::Options o;
    o.allow_incomplete = true;
    const RecordingReader r = RecordingReader::Open((dir_ / "b").string(), o);
    EXPECT_FALSE(r.info().complete);
    EXPECT_GT(r.frame_count(), 120 * 1.5);  // at most the last second is lost
    EXPECT_GT(r.ReadBlobs().size(), 150u);
    EXPECT_GT(ReadMarkersCsv(((dir_ / "b") / "markers.csv").string()).size(), 150u);
  }
}

TEST_F(Serve, BadSetupsAreRefusedClearly) {
  const std::string cfg = TestConfig(dir_);
  // Two services on one port.
  const int port = NextPort();
  ServeProcess first({"--config", cfg}, port);
  ASSERT_FALSE(WaitStatus(first.ctl()).is_null()) << first.Log();
  ServeProcess second({"--config", cfg}, port);
  EXPECT_EQ(second.Wait(10), 2);
  EXPECT_NE(second.Log().find("ddress already in use"), std::string::npos) << second.Log();
  Ctl(first.ctl(), R"({"cmd":"shutdown"})");
  first.Wait(10);
  // A non-loopback bind without CURVE keys.
  auto r = RunCommand(Yubi() + " serve --quiet --http off --config " + cfg +
                      " --pub tcp://0.0.0.0:" + std::to_string(NextPort()) + " --frames 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("needs CURVE keys"), std::string::npos) << r.output;
  // A config naming a camera twice.
  const std::string twice =
      TestConfig(dir_, "cameras: [{name: cam0}, {name: cam0}]\n", "twice.yaml");
  r = RunCommand(Yubi() + " serve --quiet --http off --config " + twice + " --frames 1");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("configured twice"), std::string::npos) << r.output;
  // A missing source recording.
  r = RunCommand(Yubi() + " serve --quiet --http off --config " + cfg + " --source " +
                 (dir_ / "none").string());
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.output.find("no such recording"), std::string::npos) << r.output;
}

TEST_F(Serve, CurveUnknownKeyGetsNothingKnownKeyStreams) {
  char server_pub[41], server_sec[41], good_pub[41], good_sec[41], bad_pub[41], bad_sec[41];
  ASSERT_EQ(zmq_curve_keypair(server_pub, server_sec), 0);
  zmq_curve_keypair(good_pub, good_sec);
  zmq_curve_keypair(bad_pub, bad_sec);
  const std::string cfg =
      TestConfig(dir_, std::string("server: {curve_secret_key: \"") + server_sec +
                           "\", curve_client_keys: [\"" + good_pub + "\"]}\n");
  ServeProcess serve({"--config", cfg}, NextPort());
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  client::Subscriber good(serve.pub(), "frame", {server_pub, good_pub, good_sec});
  client::Subscriber bad(serve.pub(), "frame", {server_pub, bad_pub, bad_sec});
  client::Subscriber plain(serve.pub());
  EXPECT_TRUE(good.ReceiveFrame(3000).has_value()) << serve.Log();
  EXPECT_FALSE(bad.ReceiveFrame(1500).has_value());
  EXPECT_FALSE(plain.ReceiveFrame(500).has_value());
  client::Controller ctl(serve.ctl(), {server_pub, good_pub, good_sec});
  EXPECT_NE(ctl.Command("shutdown").find("\"ok\":true"), std::string::npos);
  EXPECT_EQ(serve.Wait(10), 0);
}

}  // namespace
}  // namespace yubi
