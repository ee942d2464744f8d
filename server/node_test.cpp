// The camera nodes' wire schema (round trip, version refusal, garbage) and the session's node
// source against scripted nodes: frame sets assembled across nodes, and every fault reported while
// the other node goes on.
#include <gtest/gtest.h>
#include <time.h>

#include <chrono>
#include <cstring>
#include <limits>
#include <random>
#include <thread>
#include <zmq.hpp>

#include "server/node.h"
#include "server/node_wire.h"

namespace yubi {
namespace {

NodeFrame SampleFrame() {
  NodeFrame f;
  f.node = "left";
  f.seq = 41;
  f.sent_clock_ns = 1765000000123456789LL;
  f.node_latency_ns = 812345;
  f.frame = 123456;
  for (int c = 0; c < 3; ++c) {
    NodeCameraFrame cf;
    cf.name = "cam" + std::to_string(c);
    cf.frame_id = 65535 + c;
    cf.device_timestamp_ns = c == 1 ? -1 : 98765432100LL + c;
    cf.grab_clock_ns = 1765000000000000000LL + c;
    for (int b = 0; b < 2 + c; ++b) {
      Observation o;
      o.x = 100.25f + b + 0.1f * c;
      o.y = 1023.875f - b;
      o.area = 37.5f;
      o.peak = 211;
      o.roundness = 0.93f;
      o.flags = static_cast<uint8_t>(b == 0 ? Observation::kSaturated : 0);
      cf.blobs.push_back(o);
    }
    f.cameras.push_back(cf);
  }
  return f;
}

TEST(NodeWire, FrameRoundTrip) {
  const NodeFrame f = SampleFrame();
  const std::string bytes = EncodeNodeFrame(f);
  NodeMessage m;
  std::string error;
  ASSERT_TRUE(DecodeNodeMessage(bytes.data(), bytes.size(), &m, &error)) << error;
  ASSERT_EQ(m.kind, NodeMessage::Kind::kFrame);
  const NodeFrame& g = m.frame;
  EXPECT_EQ(g.node, "left");
  EXPECT_EQ(g.seq, 41u);
  EXPECT_EQ(g.sent_clock_ns, f.sent_clock_ns);
  EXPECT_EQ(g.node_latency_ns, 812345);
  EXPECT_EQ(g.frame, 123456);
  ASSERT_EQ(g.cameras.size(), 3u);
  for (size_t c = 0; c < 3; ++c) {
    EXPECT_EQ(g.cameras[c].name, f.cameras[c].name);
    EXPECT_EQ(g.cameras[c].frame_id, f.cameras[c].frame_id);
    EXPECT_EQ(g.cameras[c].device_timestamp_ns, f.cameras[c].device_timestamp_ns);
    EXPECT_EQ(g.cameras[c].grab_clock_ns, f.cameras[c].grab_clock_ns);
    ASSERT_EQ(g.cameras[c].blobs.size(), f.cameras[c].blobs.size());
    for (size_t b = 0; b < g.cameras[c].blobs.size(); ++b) {
      const Observation &x = f.cameras[c].blobs[b], &y = g.cameras[c].blobs[b];
      // Float32 on the wire: the detector's values bit for bit.
      EXPECT_EQ(x.x, y.x);
      EXPECT_EQ(x.y, y.y);
      EXPECT_EQ(x.area, y.area);
      EXPECT_EQ(x.peak, y.peak);
      EXPECT_EQ(x.roundness, y.roundness);
      EXPECT_EQ(x.flags, y.flags);
    }
  }
  // Compact: a blob is 6 numbers, 26 bytes; a camera's header about 40.
  EXPECT_LT(bytes.size(), 9u * 26 + 3 * 45 + 60);
}

TEST(NodeWire, StatusRoundTrip) {
  NodeStatus s;
  s.node = "right";
  s.frames_sent = 9000;
  s.sent_clock_ns = 17;
  s.cameras.push_back({"cam3", "streaming", 100, 2, 1, 0, 0, 239.5, ""});
  s.cameras.push_back({"cam4", "lost", 50, 0, 0, 7, 1, 0, "cable pulled"});
  const std::string bytes = EncodeNodeStatus(s);
  NodeMessage m;
  std::string error;
  ASSERT_TRUE(DecodeNodeMessage(bytes.data(), bytes.size(), &m, &error)) << error;
  ASSERT_EQ(m.kind, NodeMessage::Kind::kStatus);
  EXPECT_EQ(m.status.node, "right");
  EXPECT_EQ(m.status.frames_sent, 9000u);
  ASSERT_EQ(m.status.cameras.size(), 2u);
  EXPECT_EQ(m.status.cameras[1].state, "lost");
  EXPECT_EQ(m.status.cameras[1].timeouts, 7u);
  EXPECT_EQ(m.status.cameras[1].error, "cable pulled");
  EXPECT_DOUBLE_EQ(m.status.cameras[0].fps, 239.5);
}

std::string Decode(const std::string& bytes) {
  NodeMessage m;
  std::string error;
  return DecodeNodeMessage(bytes.data(), bytes.size(), &m, &error) ? "ok" : error;
}

TEST(NodeWire, OtherSchemaVersionIsRefused) {
  std::string bytes = EncodeNodeFrame(SampleFrame());
  // [version, ...]: a fixarray header, then the version as a positive fixint.
  ASSERT_EQ(static_cast<uint8_t>(bytes[1]), kNodeSchemaVersion);
  bytes[1] = 2;
  EXPECT_EQ(Decode(bytes), "schema version: 2 (this side speaks yubi.node/1)");
}

TEST(NodeWire, GarbageIsRefusedWithWhereAndWhat) {
  EXPECT_EQ(Decode(""), "not MessagePack: cut short");
  EXPECT_EQ(Decode("\xc1"), "not MessagePack");          // a byte MessagePack never uses
  EXPECT_EQ(Decode("*"), "message: expected an array");  // the number 42
  EXPECT_EQ(Decode("hello world"), "not one MessagePack message: 10 bytes after its end");
  // Counts no message of its size can hold are refused before anything is allocated for them.
  EXPECT_EQ(Decode(std::string("\xdd\xff\xff\xff\xff", 5)),
            "not MessagePack: a count or length beyond the message's 5 bytes");
  EXPECT_EQ(Decode(std::string("\x92\x01\xdf\x7f\xff\xff\xff\x00", 8)),
            "not MessagePack: a count or length beyond the message's 8 bytes");
  EXPECT_EQ(Decode(std::string("\xdb\x00\x00\x00\x09"
                               "abc",
                               8)),
            "not MessagePack: cut short");
  // Every cut of a good message is refused, none crashes.
  const std::string good = EncodeNodeFrame(SampleFrame());
  for (size_t n = 0; n < good.size(); ++n) EXPECT_NE(Decode(good.substr(0, n)), "ok") << n;
  EXPECT_EQ(Decode(good + "x"), "not one MessagePack message: 1 bytes after its end");
  NodeFrame f = SampleFrame();
  // Random bytes: refused (or, by chance, read as some message), never a crash.
  std::mt19937 rng(7);
  for (int i = 0; i < 2000; ++i) {
    std::string b = good;
    for (int k = 0; k < 4; ++k) b[rng() % b.size()] = static_cast<char>(rng());
    (void)Decode(b);
    std::string r(rng() % 64, '\0');
    for (char& c : r) c = static_cast<char>(rng());
    (void)Decode(r);
  }
  // Wrong kinds and shapes name the field.
  NodeStatus s;
  s.node = "n";
  s.cameras.push_back({"", "streaming", 0, 0, 0, 0, 0, 0, ""});
  EXPECT_EQ(Decode(EncodeNodeStatus(s)), "cameras[0].name: empty");
  const std::string frame = EncodeNodeFrame(f);
  std::string renamed = frame;
  const size_t k = renamed.find("frame");
  renamed.replace(k, 5, "fraMe");
  EXPECT_EQ(Decode(renamed), "kind: unknown message kind 'fraMe' (expected frame or status)");
}

// A MessagePack float64.
std::string Float64(double v) {
  uint64_t u;
  std::memcpy(&u, &v, sizeof u);
  std::string b(1, '\xcb');
  for (int i = 7; i >= 0; --i) b += static_cast<char>(u >> (8 * i));
  return b;
}

TEST(NodeWire, BlobValuesAreFloat32s) {
  NodeFrame f = SampleFrame();
  f.cameras.resize(1);
  f.cameras[0].blobs.resize(1);
  const std::string bytes = EncodeNodeFrame(f);
  // The message ends with the blob: [x, y, area, peak, roundness, flags], a fixarray of five
  // float32s (0xca and 4 bytes) and a fixint. Its y written as a float64 instead:
  const size_t y = bytes.size() - 21;
  ASSERT_EQ(static_cast<uint8_t>(bytes[y - 6]), 0x96);
  ASSERT_EQ(static_cast<uint8_t>(bytes[y]), 0xca);
  auto with_y = [&](double v) { return std::string(bytes).replace(y, 5, Float64(v)); };
  NodeMessage m;
  std::string error;
  const std::string largest = with_y(std::numeric_limits<float>::max());
  ASSERT_TRUE(DecodeNodeMessage(largest.data(), largest.size(), &m, &error)) << error;
  EXPECT_EQ(m.frame.cameras[0].blobs[0].y, std::numeric_limits<float>::max());
  // Beyond a float32's range it would read as infinity, which no node sends.
  EXPECT_EQ(Decode(with_y(3.5e38)), "cameras[0].blobs[0].y: beyond a float32's range");
  EXPECT_EQ(Decode(with_y(-1e300)), "cameras[0].blobs[0].y: beyond a float32's range");
}

// ---------------------------------------------------------------------------------------------
// The session's node source against scripted nodes (PUB sockets of this test).

int64_t RealtimeNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

struct ScriptedNode {
  ScriptedNode(zmq::context_t* ctx, std::string name) : pub(*ctx, zmq::socket_type::pub) {
    node = std::move(name);
    pub.set(zmq::sockopt::linger, 0);
    pub.bind("tcp://127.0.0.1:*");
    endpoint = pub.get(zmq::sockopt::last_endpoint);
  }
  void Raw(const std::string& bytes) { pub.send(zmq::buffer(bytes), zmq::send_flags::dontwait); }
  // One frame set of `cameras`: camera c's one blob at x = 1000 c + frame.
  void Frame(int64_t frame, const std::vector<int>& cameras, int64_t clock_skew_ns = 0) {
    NodeFrame f;
    f.node = node;
    f.seq = seq++;
    f.frame = frame;
    f.sent_clock_ns = RealtimeNs() + clock_skew_ns;
    for (int c : cameras) {
      NodeCameraFrame cf;
      cf.name = "cam" + std::to_string(c);
      cf.frame_id = static_cast<uint64_t>(frame);
      cf.grab_clock_ns = f.sent_clock_ns;
      Observation o;
      o.x = static_cast<float>(1000 * c + frame);
      o.y = 5;
      cf.blobs.push_back(o);
      f.cameras.push_back(cf);
    }
    Raw(EncodeNodeFrame(f));
  }
  zmq::socket_t pub;
  std::string node, endpoint;
  uint64_t seq = 0;
};

class NodeSourceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    config_ = Config::Load(std::string(YUBI_SOURCE_DIR) + "/configs/demo_nodes.yaml");
    config_.nodes[0].endpoint = a_.endpoint;
    config_.nodes[1].endpoint = b_.endpoint;
    config_.nodes[0].name = "a";
    config_.nodes[1].name = "b";
    source_ = OpenNodeSource(config_, FrameSetSourceOptions());
    EXPECT_TRUE(source_->Start().empty());
  }
  // Sends frame `frame` from the nodes asked, then polls; returns the sets that came out.
  std::vector<FrameSet> Step(int64_t frame, bool from_a, bool from_b, int64_t a_skew = 0) {
    if (from_a) a_.Frame(frame, {0, 1, 2}, a_skew);
    if (from_b) b_.Frame(frame, {3, 4, 5});
    std::vector<FrameSet> out;
    source_->Poll(8000000, &out);
    return out;
  }
  const SourceStatus::Node& NodeStatusOf(const SourceStatus& s, const std::string& name) {
    for (const auto& n : s.nodes)
      if (n.name == name) return n;
    ADD_FAILURE() << "no node " << name;
    return s.nodes.at(0);
  }

  zmq::context_t ctx_{1};
  ScriptedNode a_{&ctx_, "a"}, b_{&ctx_, "b"};
  Config config_;
  std::unique_ptr<FrameSetSource> source_;
  int64_t frame_ = 0;
};

TEST_F(NodeSourceTest, AssemblesSetsAcrossNodesByFrameId) {
  ASSERT_EQ(source_->cameras(), 6);
  int whole = 0;
  for (; frame_ < 200 && whole < 30; ++frame_) {
    for (const FrameSet& s : Step(frame_, true, true)) {
      if (s.present < 6) continue;
      ++whole;
      for (int c = 0; c < 6; ++c) {
        ASSERT_TRUE(s.cameras[c]);
        // Camera c of the rig holds camera c's blob of that very frame.
        ASSERT_EQ(s.cameras[c]->blobs.size(), 1u);
        EXPECT_EQ(s.cameras[c]->blobs[0].x, static_cast<float>(1000 * c + s.frame));
      }
    }
  }
  EXPECT_GE(whole, 30);
  const SourceStatus st = source_->status();
  ASSERT_EQ(st.nodes.size(), 2u);
  EXPECT_TRUE(NodeStatusOf(st, "a").live);
  EXPECT_EQ(NodeStatusOf(st, "a").cameras, (std::vector<std::string>{"cam0", "cam1", "cam2"}));
  EXPECT_EQ(NodeStatusOf(st, "b").cameras, (std::vector<std::string>{"cam3", "cam4", "cam5"}));
  EXPECT_EQ(st.camera_node[4], "b");
  EXPECT_EQ(NodeStatusOf(st, "a").errors, 0u);
}

TEST_F(NodeSourceTest, FaultsAreReportedAndTheOtherNodeGoesOn) {
  // Joined.
  for (int whole = 0; frame_ < 200 && whole < 5; ++frame_)
    for (const FrameSet& s : Step(frame_, true, true)) whole += s.present == 6;
  // Garbage, another schema version, a camera of a's claimed by b, a lost message of a's.
  a_.Raw("\xc1 not msgpack");
  std::string v2 = EncodeNodeFrame(SampleFrame());
  v2[1] = 2;
  b_.Raw(v2);
  NodeFrame claim;
  claim.node = "b";
  claim.seq = b_.seq++;
  claim.cameras.push_back({"cam0", 0, -1, 0, {}});
  b_.Raw(EncodeNodeFrame(claim));
  ++a_.seq;
  int whole = 0;
  for (int i = 0; i < 20; ++i, ++frame_)
    for (const FrameSet& s : Step(frame_, true, true)) whole += s.present == 6;
  EXPECT_GE(whole, 15) << "the session goes on";
  SourceStatus st = source_->status();
  EXPECT_EQ(NodeStatusOf(st, "a").lost_messages, 1u);
  EXPECT_GE(NodeStatusOf(st, "a").errors, 1u);
  EXPECT_NE(NodeStatusOf(st, "a").last_error.find("message refused: not MessagePack"),
            std::string::npos)
      << NodeStatusOf(st, "a").last_error;
  EXPECT_EQ(NodeStatusOf(st, "b").errors, 2u);
  EXPECT_NE(NodeStatusOf(st, "b").last_error.find("camera 'cam0' is node 'a''s"), std::string::npos)
      << NodeStatusOf(st, "b").last_error;
  EXPECT_EQ(NodeStatusOf(st, "b").cameras.size(), 3u);

  // b stops: shown silent, its cameras lost, a's sets go on.
  int only_a = 0;
  const auto quiet_until = std::chrono::steady_clock::now() + std::chrono::milliseconds(400);
  while (std::chrono::steady_clock::now() < quiet_until)
    for (const FrameSet& s : Step(frame_++, true, false)) only_a += s.present == 3 && s.cameras[0];
  EXPECT_GE(only_a, 10);
  st = source_->status();
  EXPECT_FALSE(NodeStatusOf(st, "b").live);
  EXPECT_TRUE(NodeStatusOf(st, "a").live);
  EXPECT_EQ(st.cameras[3].state, CameraState::kLost);
  EXPECT_EQ(st.cameras[3].error, "node 'b' is silent");

  // b comes back and rejoins.
  whole = 0;
  for (int i = 0; i < 40 && whole < 5; ++i, ++frame_)
    for (const FrameSet& s : Step(frame_, true, true)) whole += s.present == 6;
  EXPECT_GE(whole, 5);
  st = source_->status();
  EXPECT_TRUE(NodeStatusOf(st, "b").live);
  EXPECT_EQ(NodeStatusOf(st, "b").rejoins, 1u);
}

TEST_F(NodeSourceTest, ClockOffsetAndJumpAreDetected) {
  // a's clock is 50 ms behind for a second, then jumps back to agree.
  const auto run = [&](int64_t skew, double seconds) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) (void)Step(frame_++, true, true, skew);
  };
  run(-50000000, 1.15);
  SourceStatus st = source_->status();
  EXPECT_FALSE(NodeStatusOf(st, "a").clock_ok);
  EXPECT_NEAR(NodeStatusOf(st, "a").clock_offset_us, 50000, 2000);
  EXPECT_TRUE(NodeStatusOf(st, "b").clock_ok);
  EXPECT_NEAR(NodeStatusOf(st, "b").clock_offset_us, 0, 2000);
  run(0, 1.15);
  st = source_->status();
  EXPECT_EQ(NodeStatusOf(st, "a").clock_jumps, 1u);
  EXPECT_TRUE(NodeStatusOf(st, "a").clock_ok);
  EXPECT_EQ(NodeStatusOf(st, "b").clock_jumps, 0u);
}

}  // namespace
}  // namespace yubi
