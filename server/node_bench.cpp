// Camera nodes: the wire (encode + decode of one node's frame set) and the session's side
// (receive, decode and assemble frame sets from 4 nodes over TCP loopback) per camera count.
// The whole path with node processes is measured by tools/node_bench.py (docs/benchmarks.md).
#include <benchmark/benchmark.h>
#include <time.h>

#include <algorithm>
#include <zmq.hpp>

#include "server/node.h"
#include "server/node_wire.h"

namespace yubi {
namespace {

constexpr int kBlobsPerCamera = 12;  // nine markers, reflections

NodeFrame MakeFrame(const std::string& node, int first_camera, int cameras, int64_t frame) {
  NodeFrame f;
  f.node = node;
  f.frame = frame;
  f.seq = static_cast<uint64_t>(frame);
  for (int c = first_camera; c < first_camera + cameras; ++c) {
    NodeCameraFrame cf;
    cf.name = "cam" + std::to_string(c);
    cf.frame_id = static_cast<uint64_t>(frame);
    cf.device_timestamp_ns = frame * 4166667;
    cf.grab_clock_ns = 1765000000000000000LL + frame * 4166667;
    for (int b = 0; b < kBlobsPerCamera; ++b) {
      Observation o;
      o.x = 100.123f + 37.7f * b;
      o.y = 900.456f - 21.3f * b;
      o.area = 40.5f;
      o.peak = 200;
      o.roundness = 0.95f;
      cf.blobs.push_back(o);
    }
    f.cameras.push_back(std::move(cf));
  }
  return f;
}

// One node's frame set of N cameras, encoded and decoded.
void BM_NodeWireRoundTrip(benchmark::State& state) {
  const int cameras = static_cast<int>(state.range(0));
  const NodeFrame f = MakeFrame("n", 0, cameras, 1234);
  size_t bytes = 0;
  NodeMessage m;
  std::string error;
  for (auto _ : state) {
    const std::string b = EncodeNodeFrame(f);
    bytes = b.size();
    if (!DecodeNodeMessage(b.data(), b.size(), &m, &error)) state.SkipWithError(error.c_str());
    benchmark::DoNotOptimize(m);
  }
  state.counters["bytes_per_camera_frame"] = static_cast<double>(bytes) / cameras;
  state.counters["bytes_per_message"] = static_cast<double>(bytes);
}
BENCHMARK(BM_NodeWireRoundTrip)->Arg(6)->Arg(12);

// The session's side: 4 nodes (PUB sockets of this process over TCP loopback) send each frame's
// sets as fast as the session takes them; the session receives, decodes and assembles N cameras'
// sets. Counters: sets a second the session side alone sustains (one core), and the time from the
// last node's send to the set coming out (p50, p99).
void BM_NodeSourceAssemble(benchmark::State& state) {
  const int cameras = static_cast<int>(state.range(0));
  constexpr int kNodes = 4;
  Config config;
  config.path = "bench";
  config.fps = 240;
  PinholeCamera cam;
  cam.width = 1280;
  cam.height = 1024;
  cam.fx = cam.fy = 1000;
  for (int c = 0; c < cameras; ++c) {
    cam.name = "cam" + std::to_string(c);
    config.rig.cameras.push_back(cam);
  }
  zmq::context_t ctx(1);
  std::vector<std::unique_ptr<zmq::socket_t>> pubs;
  for (int n = 0; n < kNodes; ++n) {
    pubs.push_back(std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::pub));
    pubs.back()->set(zmq::sockopt::sndhwm, 100000);
    pubs.back()->bind("tcp://127.0.0.1:*");
    config.nodes.push_back(
        {"n" + std::to_string(n), pubs.back()->get(zmq::sockopt::last_endpoint), "", ""});
  }
  auto source = OpenNodeSource(config, FrameSetSourceOptions());
  (void)source->Start();
  std::vector<FrameSet> out;
  int64_t frame = 0;
  const auto send = [&](int64_t f) {
    for (int n = 0; n < kNodes; ++n) {
      const int first = n * cameras / kNodes, last = (n + 1) * cameras / kNodes;
      NodeFrame nf = MakeFrame("n" + std::to_string(n), first, last - first, f);
      timespec ts;
      clock_gettime(CLOCK_REALTIME, &ts);
      nf.sent_clock_ns = ts.tv_sec * 1000000000LL + ts.tv_nsec;
      const std::string b = EncodeNodeFrame(nf);
      pubs[n]->send(zmq::buffer(b), zmq::send_flags::none);
    }
  };
  // Joined: until whole sets come out.
  for (int i = 0; i < 2000; ++i) {
    send(frame++);
    out.clear();
    source->Poll(5000000, &out);
    if (!out.empty() && out.back().present == cameras) break;
  }
  std::vector<int64_t> latency;
  int64_t whole = 0, sets = 0;
  for (auto _ : state) {
    const int64_t sent = MonotonicNs();
    send(frame++);
    out.clear();
    while (out.empty()) source->Poll(20000000, &out);
    latency.push_back(MonotonicNs() - sent);
    for (const FrameSet& s : out) {
      ++sets;
      whole += s.present == cameras;
    }
  }
  std::sort(latency.begin(), latency.end());
  state.counters["sets_per_s"] =
      benchmark::Counter(static_cast<double>(sets), benchmark::Counter::kIsRate);
  state.counters["whole_sets_pct"] = sets ? 100.0 * whole / sets : 0;
  if (!latency.empty()) {
    state.counters["p50_us"] = latency[latency.size() / 2] * 1e-3;
    state.counters["p99_us"] = latency[latency.size() * 99 / 100] * 1e-3;
  }
  source->Stop();
}
BENCHMARK(BM_NodeSourceAssemble)->Arg(6)->Arg(12)->Arg(24)->Arg(48)->UseRealTime();

}  // namespace
}  // namespace yubi
