// Camera nodes over real network paths: two `yubi node` processes, each in a network namespace of
// its own joined to the session's by a veth link, CURVE-encrypted and authenticated. The frame sets
// the session assembles across the nodes give the synthetic world's markers (its ground truth); a
// link that loses packets (nftables) or delays them (a relay standing in for netem) costs only its
// node's frames; a node killed is shown silent while the other goes on, and it rejoins when
// started again. A node of GigE Vision cameras (Aravis' fake camera inside its namespace) streams
// into the session's sets. Runs only as root inside a private network namespace (ctest wraps it in
// `unshare -n`).
#include <gtest/gtest.h>
#include <net/if.h>

#include <zmq.h>
#include <algorithm>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <map>
#include <nlohmann/json.hpp>
#include <thread>

#include "client/yubi_client.h"
#include "server/node.h"
#include "sim/synthetic_camera.h"
#include "sim/world.h"
#include "tests/serve_util.h"
#include "util/testing/network.h"
#include "util/yaml.h"

namespace fs = std::filesystem;
using nlohmann::json;

namespace yubi {
namespace {

std::string IpCommand() {
  for (const char* p : {"/usr/sbin/ip", "/sbin/ip", "/usr/bin/ip", "/bin/ip"})
    if (access(p, X_OK) == 0) return p;
  return "";
}

void Sh(const std::string& cmd) {
  ASSERT_EQ(std::system((cmd + " >/dev/null 2>&1").c_str()), 0) << cmd;
}

// A network namespace joined to this one by a veth link: 10.78.<i>.1 here, 10.78.<i>.2 there.
struct NodeNet {
  NodeNet(const std::string& ip, int i) : ip_(ip) {
    name = "yubi-node" + std::to_string(i) + "-" + std::to_string(getpid());
    here = "yn" + std::to_string(i) + "s";
    const std::string there = "yn" + std::to_string(i) + "n";
    const std::string net = "10.78." + std::to_string(i) + ".";
    address = net + "2";
    here_address = net + "1";
    device = there;
    Sh(ip + " netns add " + name);
    Sh(ip + " link add " + here + " type veth peer name " + there + " netns " + name);
    Sh(ip + " addr add " + net + "1/24 dev " + here);
    Sh(ip + " link set " + here + " up");
    Sh(ip + " -n " + name + " addr add " + address + "/24 dev " + there);
    Sh(ip + " -n " + name + " link set " + there + " up");
    Sh(ip + " -n " + name + " link set lo up");
  }
  ~NodeNet() {
    // The link first: a namespace goes away in the background, its veth with it.
    (void)std::system((ip_ + " link del " + here + " >/dev/null 2>&1").c_str());
    (void)std::system((ip_ + " netns del " + name + " >/dev/null 2>&1").c_str());
  }
  // Packet loss on the link (this kernel has no netem): nftables in the node's namespace drops
  // `percent` % of the packets at random each way through the node's end of the veth (netdev
  // ingress and egress hooks), the node's messages and the session's acknowledgements alike.
  void Lose(int percent, const fs::path& dir) const {
    const fs::path rules = dir / (name + ".nft");
    std::ofstream(rules) << "table netdev yubi_link {\n"
                         << "  chain in { type filter hook ingress device " << device
                         << " priority 0; numgen random mod 100 < " << percent
                         << " counter drop; }\n"
                         << "  chain out { type filter hook egress device " << device
                         << " priority 0; numgen random mod 100 < " << percent
                         << " counter drop; }\n}\n";
    Sh(ip_ + " netns exec " + name + " nft -f " + rules.string());
  }
  void Heal() const { Sh(ip_ + " netns exec " + name + " nft delete table netdev yubi_link"); }
  // The packets the rules have dropped, both ways.
  int64_t Dropped() const {
    FILE* p =
        popen((ip_ + " netns exec " + name + " nft list table netdev yubi_link").c_str(), "r");
    if (p == nullptr) return -1;
    std::string text;
    char buf[512];
    while (fgets(buf, sizeof buf, p)) text += buf;
    pclose(p);
    int64_t n = 0;
    for (size_t at = text.find("packets "); at != std::string::npos;
         at = text.find("packets ", at + 8))
      n += std::stoll(text.substr(at + 8));
    return n;
  }
  std::string ip_, name, address, here_address, here, device;
};

// A program run in a namespace (`ip netns exec`, which becomes the program), its output in a log.
class NsProcess {
 public:
  NsProcess(const std::string& ip, const std::string& netns, const std::vector<std::string>& args,
            const fs::path& log)
      : log_(log) {
    pid_ = fork();
    if (pid_ == 0) {
      std::vector<std::string> all = {ip, "netns", "exec", netns};
      all.insert(all.end(), args.begin(), args.end());
      std::vector<char*> argv;
      for (auto& a : all) argv.push_back(a.data());
      argv.push_back(nullptr);
      FILE* f = fopen(log.c_str(), "a");
      dup2(fileno(f), 1);
      dup2(fileno(f), 2);
      execv(argv[0], argv.data());
      _exit(127);
    }
  }
  ~NsProcess() { Kill(); }
  void Kill() {
    if (pid_ <= 0) return;
    kill(pid_, SIGKILL);
    waitpid(pid_, nullptr, 0);
    pid_ = -1;
  }
  std::string Log() const {
    std::ifstream in(log_);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  }

 private:
  pid_t pid_ = -1;
  fs::path log_;
};

// `yubi node` in a namespace.
class NodeProcess : public NsProcess {
 public:
  NodeProcess(const std::string& ip, const std::string& netns, const std::string& config,
              const fs::path& log)
      : NsProcess(ip, netns, {testing::Yubi(), "node", "--config", config, "--quiet"}, log) {}
};

// Delay and jitter on a link: this kernel has no netem, so tests/link_relay.py stands in for it, a
// TCP relay on the session's end of the link that holds each chunk it forwards for a delay drawn
// from [low, high] ms, in order.
class LinkRelay {
 public:
  LinkRelay(const std::string& listen, const std::string& target) {
    // A relay that died (its port taken) makes writes to it fail, not kill the test.
    std::signal(SIGPIPE, SIG_IGN);
    relay_ = popen(("exec /usr/bin/python3 " + std::string(YUBI_SOURCE_DIR) +
                    "/tests/link_relay.py " + listen + " " + target)
                       .c_str(),
                   "w");
  }
  ~LinkRelay() {
    if (relay_) pclose(relay_);  // its standard input closed: it ends
  }
  bool ok() const { return relay_ != nullptr; }
  void Delay(double low_ms, double high_ms) {
    std::fprintf(relay_, "%g %g\n", low_ms, high_ms);
    std::fflush(relay_);
  }

 private:
  FILE* relay_ = nullptr;
};

struct Keys {
  std::string pub, secret;
};
Keys NewKeys() {
  char p[41], s[41];
  EXPECT_EQ(zmq_curve_keypair(p, s), 0);
  return {p, s};
}

// The session's status over its control socket.
struct SessionStatus {
  std::string ctl;
  client::CurveKeys keys;
  json Get() const {
    client::Controller c(ctl, keys);
    return json::parse(c.Command("status", 3000));
  }
  // Polls until done(status) or the time is up; the last status.
  json WaitFor(double seconds, const std::function<bool(const json&)>& done) const {
    json s;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      try {
        s = Get();
      } catch (const std::exception&) {
        continue;
      }
      if (done(s)) break;
    }
    return s;
  }
};

int64_t RealtimeNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

// What the session did over a few seconds: sets and incomplete sets a second (its status), the
// share of the frames a subscriber got with every camera, and their latency from exposure to the
// subscriber (a node's synthetic camera exposes frame k at k/fps after the start of the UTC day).
struct Window {
  double seconds = 0, sets_per_s = 0, incomplete_per_s = 0, late_per_s = 0, whole = 0, p50_ms = 0,
         p99_ms = 0;
  json before, after;  // the status at its start and end
  std::string Show() const {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "%.1f sets/s, %.1f incomplete/s, %.1f late/s, %.0f %% whole, latency p50 %.1f "
                  "ms p99 %.1f ms",
                  sets_per_s, incomplete_per_s, late_per_s, 100 * whole, p50_ms, p99_ms);
    return buf;
  }
};
Window Measure(const SessionStatus& status, client::Subscriber* sub, double seconds, double fps) {
  std::string topic, text;
  while (sub->Receive(0, &topic, &text)) {  // what waited from before
  }
  Window w;
  w.before = status.Get();
  const auto t0 = std::chrono::steady_clock::now();
  const auto end = t0 + std::chrono::duration<double>(seconds);
  std::vector<double> latency_ms;
  int whole = 0;
  while (std::chrono::steady_clock::now() < end) {
    if (!sub->Receive(100, &topic, &text)) continue;
    const int64_t now = RealtimeNs();
    const json f = json::parse(text);
    const int64_t day = now - now % (86400LL * 1000000000LL);
    const double exposed = day + f["frame"].get<int64_t>() * 1e9 / fps;
    latency_ms.push_back((now - exposed) * 1e-6);
    whole += f["cameras"]["present"] == f["cameras"]["expected"];
  }
  w.after = status.Get();
  const double dt = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  w.seconds = dt;
  const auto rate = [&](const char* key) {
    return (w.after["pipeline"][key].get<double>() - w.before["pipeline"][key].get<double>()) / dt;
  };
  w.sets_per_s = rate("frames");
  w.incomplete_per_s = rate("incomplete_sets");
  w.late_per_s = rate("late");
  if (!latency_ms.empty()) {
    std::sort(latency_ms.begin(), latency_ms.end());
    w.whole = static_cast<double>(whole) / latency_ms.size();
    w.p50_ms = latency_ms[latency_ms.size() / 2];
    w.p99_ms = latency_ms[latency_ms.size() * 99 / 100];
  }
  return w;
}

std::string NftCommand() {
  for (const char* p : {"/usr/sbin/nft", "/sbin/nft", "/usr/bin/nft"})
    if (access(p, X_OK) == 0) return p;
  return "";
}

TEST(NodeServe, NodesOverVethAssembleTheWorldRideOutALossyLinkAndAKilledNodeRejoins) {
  const std::string ip = IpCommand();
  if (geteuid() != 0 || ip.empty() || NftCommand().empty())
    GTEST_SKIP() << "needs root, iproute2's ip (network namespaces and veth links) and nftables' "
                    "nft (packet loss)";
  if (!testing::OnlyLoopback())
    GTEST_SKIP()
        << "needs a private network namespace: unshare -n sh -c 'ip link set lo up; exec TEST'";
  const fs::path dir = fs::temp_directory_path() / ("yubi_nodes_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  NodeNet net_a(ip, 1), net_b(ip, 2);
  if (::testing::Test::HasFatalFailure()) return;
  const Keys session = NewKeys(), node_a = NewKeys(), node_b = NewKeys(), client = NewKeys();

  // The half-size demo rig, its world, and the detection the service tests use; 60 Hz.
  const std::string world = "synthetic: {motion: free, seed: 3, subject: " + testing::Configs() +
                            "/subjects/default.yaml}\n";
  const auto node_config = [&](const std::string& name, const std::string& cams,
                               const std::string& address, const Keys& keys) {
    const std::string path = (dir / (name + ".yaml")).string();
    std::ofstream(path) << "format: yubi.config/1\nrig: rig.yaml\nfps: 60\ncameras: " << cams
                        << "\n"
                        << world << "detection: {threshold: 40, min_area: 1}\n"
                        << "server: {pub: \"tcp://" << address << ":7790\", curve_secret_key: \""
                        << keys.secret << "\", curve_client_keys: [\"" << session.pub
                        << "\"], status_interval_s: 0.25}\n";
    return path;
  };
  testing::HalfDemoRig(dir);
  const std::string cfg_a =
      node_config("a", "[{name: cam0}, {name: cam1}, {name: cam2}]", net_a.address, node_a);
  const std::string cfg_b =
      node_config("b", "[{name: cam3}, {name: cam4}, {name: cam5}]", net_b.address, node_b);
  // b's link goes through the relay (no delay until the test asks for one). The session's status
  // is a snapshot taken every status_interval_s: 50 ms, so that rates measured from it over a
  // couple of seconds are exact to a few per cent.
  LinkRelay relay(net_b.here_address + ":7791", net_b.address + ":7790");
  ASSERT_TRUE(relay.ok());
  const std::string cfg = testing::TestConfig(
      dir,
      "nodes:\n  - {name: a, endpoint: \"tcp://" + net_a.address + ":7790\", curve_server_key: \"" +
          node_a.pub + "\"}\n  - {name: b, endpoint: \"tcp://" + net_b.here_address +
          ":7791\", curve_server_key: \"" + node_b.pub + "\"}\n" + "server: {curve_secret_key: \"" +
          session.secret + "\", curve_client_keys: [\"" + client.pub +
          "\"], status_interval_s: 0.05}\n",
      "session.yaml", 60);

  NodeProcess a(ip, net_a.name, cfg_a, dir / "a.log");
  auto b = std::make_unique<NodeProcess>(ip, net_b.name, cfg_b, dir / "b.log");
  testing::ServeProcess serve({"--config", cfg}, 17560);
  const client::CurveKeys keys{session.pub, client.pub, client.secret};
  const SessionStatus session_status{serve.ctl(), keys};
  const auto status = [&] { return session_status.Get(); };
  const auto wait_for = [&](double seconds, const std::function<bool(const json&)>& done) {
    return session_status.WaitFor(seconds, done);
  };
  // Both nodes live and every camera of both streaming (a node may send its status a while
  // before its cameras have started), and sets coming.
  json s = wait_for(30, [](const json& s) {
    return s.contains("nodes") && s["nodes"]["a"]["live"] == true &&
           s["nodes"]["b"]["live"] == true && s["cameras_streaming"].get<int>() == 6 &&
           s["pipeline"]["frames"].get<int64_t>() > 60;
  });
  ASSERT_TRUE(s.contains("nodes") && s["nodes"]["b"]["live"] == true)
      << s.dump() << "\n"
      << serve.Log() << a.Log() << b->Log();
  EXPECT_EQ(s["nodes"]["a"]["cameras"], json({"cam0", "cam1", "cam2"}));
  EXPECT_EQ(s["cameras"]["cam4"]["node"], "b");
  EXPECT_EQ(s["cameras"]["cam4"]["state"], "streaming") << s.dump();
  EXPECT_EQ(s["nodes"]["a"]["errors"], 0) << s.dump();

  // The sets put together from both nodes give the world's markers where they are.
  Rig rig = Rig::Load((dir / "rig.yaml").string());
  const YamlNode yaml = YamlNode::LoadFile(cfg_a);
  const SyntheticWorld truth(rig, SimOptions::FromYaml(yaml["synthetic"]), 60);
  client::Subscriber sub(serve.pub(), "frame", keys);
  int whole = 0, compared = 0;
  std::vector<double> errors;
  std::string topic, text;
  for (int i = 0; i < 400 && whole < 40; ++i) {
    if (!sub.Receive(500, &topic, &text)) continue;
    const json f = json::parse(text);
    if (f["cameras"]["present"] != 6) continue;
    ++whole;
    // Node cameras show a minute of the world's motion forwards, then backwards.
    const FrameTruth t =
        truth.Truth(CycledWorldFrame(f["frame"].get<int64_t>(), SharedSyntheticWorldFrames(60)));
    for (const json& m : f["markers"]) {
      if (m["source"] != "measured") continue;
      for (const SceneMarker& sm : t.scene.markers) {
        if (sm.label != m["label"]) continue;
        const Eigen::Vector3d p(m["pos"][0], m["pos"][1], m["pos"][2]);
        errors.push_back((p - sm.position).norm());
        ++compared;
      }
    }
  }
  EXPECT_GE(whole, 40);
  ASSERT_GE(compared, 200);
  std::sort(errors.begin(), errors.end());
  EXPECT_LT(errors[errors.size() / 2], 1.0) << "median 3-D error (mm)";
  EXPECT_LT(errors[errors.size() * 95 / 100], 3.0) << "95th percentile 3-D error (mm)";

  // A link that loses packets, each way (nftables), then one that delays them (the relay). TCP
  // sends lost packets again, so b's messages come late and in bursts; a's sets go on at the frame
  // rate. Healed, the sets come whole again.
  const Window calm = Measure(session_status, &sub, 2, 60);
  const auto delta = [](const Window& w, const char* node, const char* key) {
    return w.after["nodes"][node][key].get<double>() - w.before["nodes"][node][key].get<double>();
  };
  const auto b_delta = [&](const Window& w, const char* key) { return delta(w, "b", key); };
  const auto show = [&](const Window& w) {
    char rates[80];
    std::snprintf(rates, sizeof rates, ", messages/s a %.1f b %.1f",
                  delta(w, "a", "messages") / w.seconds, delta(w, "b", "messages") / w.seconds);
    return w.Show() + rates + ", b lost " +
           std::to_string(static_cast<int64_t>(b_delta(w, "lost_messages"))) +
           " messages, b's clock offset " +
           std::to_string(w.after["nodes"]["b"]["clock"]["offset_us"].get<double>() * 1e-3) + " ms";
  };
  const double b_bytes_per_s = b_delta(calm, "bytes") / calm.seconds;
  std::printf("calm: %s, b sends %.0f bytes/s\n", show(calm).c_str(), b_bytes_per_s);
  std::map<int, Window> lossy;
  for (int percent : {10, 50}) {
    net_b.Lose(percent, dir);
    lossy[percent] = Measure(session_status, &sub, 3, 60);
    const int64_t dropped = net_b.Dropped();
    net_b.Heal();
    std::printf("%d %% loss on b's link (%lld packets dropped): %s\n", percent,
                static_cast<long long>(dropped), show(lossy[percent]).c_str());
    EXPECT_GT(dropped, percent) << "the rules dropped b's packets";
    EXPECT_GT(lossy[percent].sets_per_s, 54) << "a's sets go on: " << lossy[percent].Show();
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
  }
  // 10 %: TCP's retransmissions on a short link take a few tens of milliseconds, mostly within
  // the sync's deadline (three frame periods): the sets stay whole, some later.
  EXPECT_GT(lossy[10].whole, 0.9) << lossy[10].Show();
  EXPECT_GT(lossy[10].p99_ms, calm.p50_ms + 5) << lossy[10].Show();
  // 50 %: resent packets are lost again; b's frames wait up to the deadline.
  EXPECT_GT(lossy[50].p99_ms, 30) << lossy[50].Show();
  // A link with 60-100 ms of delay: b's frames come after the deadline, so the sets go out on
  // time without them (incomplete, b's frames late), and b's clock offset reads the delay.
  relay.Delay(60, 100);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const Window delayed = Measure(session_status, &sub, 2, 60);
  relay.Delay(0, 0);
  std::printf("60-100 ms of delay on b's link: %s\n", show(delayed).c_str());
  EXPECT_GT(delayed.sets_per_s, 54) << "a's sets go on: " << delayed.Show();
  EXPECT_GT(delayed.incomplete_per_s, 40) << delayed.Show();
  EXPECT_GT(delayed.late_per_s, 3 * 40) << delayed.Show();
  EXPECT_GT(delayed.p50_ms, 40) << "the sets wait for b up to the deadline: " << delayed.Show();
  EXPECT_GT(delayed.after["nodes"]["b"]["clock"]["offset_us"].get<double>(), 50000)
      << delayed.after.dump();
  EXPECT_EQ(delayed.after["nodes"]["b"]["live"], true) << delayed.after.dump();
  // The link healed: once b's clock offset reads the short link again (the frames the relay held
  // have come, on a loaded machine a while later), the sets are whole again.
  s = wait_for(15, [](const json& s) {
    return std::abs(s["nodes"]["b"]["clock"]["offset_us"].get<double>()) < 5000;
  });
  EXPECT_LT(std::abs(s["nodes"]["b"]["clock"]["offset_us"].get<double>()), 5000) << s.dump();
  // A loaded machine (CI runs a browser test beside this one) can hold a second's sets back: the
  // link has healed when, within 15 s, a 2 s window is whole again.
  Window healed;
  for (int attempt = 0; attempt < 7; ++attempt) {
    std::this_thread::sleep_for(std::chrono::milliseconds(500));
    healed = Measure(session_status, &sub, 2, 60);
    std::printf("healed (window %d): %s\n", attempt + 1, show(healed).c_str());
    if (healed.whole > 0.9 && healed.incomplete_per_s < 3) break;
  }
  EXPECT_GT(healed.whole, 0.9) << healed.Show();
  EXPECT_LT(healed.incomplete_per_s, 3) << healed.Show();
  EXPECT_GT(healed.sets_per_s, 54) << healed.Show();

  // b killed: silent, its cameras lost; a's frames go on.
  b->Kill();
  s = wait_for(10, [](const json& s) { return s["nodes"]["b"]["live"] == false; });
  ASSERT_EQ(s["nodes"]["b"]["live"], false) << s.dump();
  EXPECT_EQ(s["cameras"]["cam3"]["state"], "lost");
  const int64_t messages = s["nodes"]["a"]["messages"];
  std::this_thread::sleep_for(std::chrono::seconds(1));
  s = status();
  EXPECT_GT(s["nodes"]["a"]["messages"].get<int64_t>(), messages + 30) << "a's sets go on";
  EXPECT_EQ(s["nodes"]["a"]["live"], true);

  // b started again: it rejoins, and whole sets come again.
  b = std::make_unique<NodeProcess>(ip, net_b.name, cfg_b, dir / "b.log");
  s = wait_for(20, [](const json& s) {
    return s["nodes"]["b"]["live"] == true && s["cameras"]["cam3"]["state"] == "streaming";
  });
  EXPECT_EQ(s["nodes"]["b"]["live"], true) << s.dump() << b->Log();
  EXPECT_GE(s["nodes"]["b"]["rejoins"].get<int>(), 1);
  // (The frames of the time b was away wait in the subscriber first.)
  bool whole_again = false;
  const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(15);
  while (!whole_again && std::chrono::steady_clock::now() < until)
    if (sub.Receive(200, &topic, &text)) whole_again = json::parse(text)["cameras"]["present"] == 6;
  EXPECT_TRUE(whole_again);

  client::Controller(serve.ctl(), keys).Command("shutdown");
  EXPECT_EQ(serve.Wait(30), 0) << serve.Log();
  fs::remove_all(dir);
}

// A node of GigE Vision cameras: Aravis' fake camera (real GVCP and GVSP) on the loopback of the
// node's own namespace, two of them, opened by address by the node's aravis backend, beside a node
// of synthetic cameras. Free-running cameras: the session puts sets together by timestamp. The
// fake camera's image is a ramp, not the hand: what counts is that its frames stream and go into
// the sets.
TEST(NodeServe, GigECamerasInANodesNamespaceStreamIntoTheSessionsSets) {
  const std::string ip = IpCommand();
  const std::string fake = "/usr/bin/arv-fake-gv-camera-0.8";
  if (geteuid() != 0 || ip.empty() || access(fake.c_str(), X_OK) != 0)
    GTEST_SKIP() << "needs root, iproute2's ip and Aravis' arv-fake-gv-camera-0.8 (aravis-tools)";
  if (!testing::OnlyLoopback())
    GTEST_SKIP()
        << "needs a private network namespace: unshare -n sh -c 'ip link set lo up; exec TEST'";
  const fs::path dir = fs::temp_directory_path() / ("yubi_gige_nodes_" + std::to_string(getpid()));
  fs::remove_all(dir);
  fs::create_directories(dir);
  NodeNet net_a(ip, 3), net_g(ip, 4);
  if (::testing::Test::HasFatalFailure()) return;
  Sh(ip + " -n " + net_g.name + " addr add 127.0.0.2/8 dev lo");  // the second camera's address
  const Keys session = NewKeys(), node_a = NewKeys(), node_g = NewKeys(), client = NewKeys();
  const auto node_keys = [&](const std::string& address, const Keys& keys) {
    return "server: {pub: \"tcp://" + address + ":7790\", curve_secret_key: \"" + keys.secret +
           "\", curve_client_keys: [\"" + session.pub + "\"], status_interval_s: 0.25}\n";
  };
  // 25 Hz, free-running: a set's members lie within half a frame period.
  const std::string sync =
      "sync: {mode: timestamp, tolerance_ms: 20, deadline_ms: 80, absent_after_ms: 500}\n";
  const std::string cfg = testing::TestConfig(
      dir,
      "nodes:\n  - {name: a, endpoint: \"tcp://" + net_a.address + ":7790\", curve_server_key: \"" +
          node_a.pub + "\"}\n  - {name: g, endpoint: \"tcp://" + net_g.address +
          ":7790\", curve_server_key: \"" + node_g.pub + "\"}\n" + sync +
          "server: {curve_secret_key: \"" + session.secret + "\", curve_client_keys: [\"" +
          client.pub + "\"], status_interval_s: 0.05}\n",
      "session.yaml", 25);
  // The rig: three of the half-size demo's cameras, and the GigE cameras at the size they are
  // asked for (320×240: a node refuses frames of another size than its rig's).
  Rig rig = Rig::Load((dir / "rig.yaml").string());
  rig.cameras.resize(5);
  for (int k : {3, 4}) {
    PinholeCamera& g = rig.cameras[k];
    g.name = "gige" + std::to_string(k - 3);
    g.fx *= 320.0 / g.width;
    g.fy *= 240.0 / g.height;
    g.width = 320;
    g.height = 240;
    g.cx = 159.5;
    g.cy = 119.5;
  }
  rig.Save((dir / "rig.yaml").string());
  const std::string head = "format: yubi.config/1\nrig: rig.yaml\nfps: 25\n" + sync +
                           "detection: {threshold: 40, min_area: 1}\n";
  const std::string cfg_a = (dir / "a.yaml").string(), cfg_g = (dir / "g.yaml").string();
  std::ofstream(cfg_a) << head << "cameras: [{name: cam0}, {name: cam1}, {name: cam2}]\n"
                       << "synthetic: {motion: free, seed: 3, subject: " << testing::Configs()
                       << "/subjects/default.yaml}\n"
                       << node_keys(net_a.address, node_a);
  std::ofstream(cfg_g) << head << "cameras:\n"
                       << "  - {name: gige0, backend: aravis, id: 127.0.0.1, width: 320, height: "
                          "240, fps: 25}\n"
                       << "  - {name: gige1, backend: aravis, id: 127.0.0.2, width: 320, height: "
                          "240, fps: 25}\n"
                       << node_keys(net_g.address, node_g);

  // The cameras, inside the node's namespace only.
  NsProcess cam0(ip, net_g.name, {fake, "-i", "127.0.0.1", "-s", "YUBIG0"}, dir / "cam0.log");
  NsProcess cam1(ip, net_g.name, {fake, "-i", "127.0.0.2", "-s", "YUBIG1"}, dir / "cam1.log");
  std::this_thread::sleep_for(std::chrono::milliseconds(800));
  NodeProcess a(ip, net_a.name, cfg_a, dir / "a.log");
  NodeProcess g(ip, net_g.name, cfg_g, dir / "g.log");
  testing::ServeProcess serve({"--config", cfg}, 17570);
  const client::CurveKeys keys{session.pub, client.pub, client.secret};
  const SessionStatus status{serve.ctl(), keys};
  json s = status.WaitFor(30, [](const json& s) {
    return s.contains("nodes") && s["nodes"]["g"]["live"] == true &&
           s["cameras_streaming"].get<int>() == 5 && s["cameras"]["gige1"]["frames"] > 25;
  });
  ASSERT_TRUE(s.contains("nodes") && s["nodes"]["g"]["live"] == true)
      << s.dump() << "\n"
      << serve.Log() << g.Log() << cam0.Log();
  // (In the order the node first sent them.)
  std::vector<std::string> g_cameras = s["nodes"]["g"]["cameras"];
  std::sort(g_cameras.begin(), g_cameras.end());
  EXPECT_EQ(g_cameras, (std::vector<std::string>{"gige0", "gige1"})) << s.dump();
  for (const char* c : {"gige0", "gige1"}) {
    EXPECT_EQ(s["cameras"][c]["node"], "g");
    EXPECT_EQ(s["cameras"][c]["state"], "streaming") << s.dump() << g.Log();
  }
  EXPECT_EQ(s["nodes"]["g"]["errors"], 0) << s.dump();
  EXPECT_TRUE(s["nodes"]["g"]["clock"]["ok"].get<bool>()) << s.dump();

  // Over two seconds: the GigE cameras' frames count up at their rate, and the sets the session
  // sends hold them with a's (a's three cameras expose together, so a set of four or five has a
  // GigE camera's frame in it).
  client::Subscriber sub(serve.pub(), "frame", keys);
  const int64_t frames0 = s["cameras"]["gige0"]["frames"], sets0 = s["pipeline"]["frames"];
  std::string topic, text;
  int received = 0, with_gige = 0, whole = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (std::chrono::steady_clock::now() < end) {
    if (!sub.Receive(100, &topic, &text)) continue;
    const json f = json::parse(text);
    ++received;
    with_gige += f["cameras"]["present"] >= 4;
    whole += f["cameras"]["present"] == 5;
  }
  s = status.Get();
  const int64_t gige_frames = s["cameras"]["gige0"]["frames"].get<int64_t>() - frames0;
  const double gige_fps = s["cameras"]["gige0"]["fps"];
  const double sets_per_s = (s["pipeline"]["frames"].get<int64_t>() - sets0) / 2.0;
  std::printf(
      "GigE node: gige0 %.1f frames/s, %.1f sets/s, %d sets received, %d with a GigE "
      "camera, %d whole\n",
      gige_fps, sets_per_s, received, with_gige, whole);
  EXPECT_NEAR(gige_fps, 25, 5) << s.dump();
  EXPECT_GT(gige_frames, 10) << s.dump();
  EXPECT_EQ(s["cameras"]["gige0"]["state"], "streaming");
  EXPECT_GT(received, 30);
  EXPECT_GT(with_gige, received / 2) << s.dump();
  EXPECT_GT(whole, received / 4) << s.dump();
  EXPECT_EQ(s["nodes"]["g"]["errors"], 0) << s.dump();

  client::Controller(serve.ctl(), keys).Command("shutdown");
  EXPECT_EQ(serve.Wait(30), 0) << serve.Log();
  fs::remove_all(dir);
}

}  // namespace
}  // namespace yubi
