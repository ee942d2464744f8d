// Camera nodes over real network paths: two `yubi node` processes, each in a network namespace of
// its own joined to the session's by a veth link, CURVE-encrypted and authenticated. The frame sets
// the session assembles across the nodes give the synthetic world's markers (its ground truth); a
// node killed is shown silent while the other goes on, and it rejoins when started again. Runs only
// as root inside a private network namespace (ctest wraps it in `unshare -n`).
#include <gtest/gtest.h>
#include <net/if.h>

#include <zmq.h>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <thread>

#include "client/yubi_client.h"
#include "server/node.h"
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
    const std::string here = "yn" + std::to_string(i) + "s", there = "yn" + std::to_string(i) + "n";
    const std::string net = "10.78." + std::to_string(i) + ".";
    address = net + "2";
    Sh(ip + " netns add " + name);
    Sh(ip + " link add " + here + " type veth peer name " + there + " netns " + name);
    Sh(ip + " addr add " + net + "1/24 dev " + here);
    Sh(ip + " link set " + here + " up");
    Sh(ip + " -n " + name + " addr add " + address + "/24 dev " + there);
    Sh(ip + " -n " + name + " link set " + there + " up");
    Sh(ip + " -n " + name + " link set lo up");
  }
  ~NodeNet() { (void)std::system((ip_ + " netns del " + name + " >/dev/null 2>&1").c_str()); }
  std::string ip_, name, address;
};

// `yubi node` in a namespace.
class NodeProcess {
 public:
  NodeProcess(const std::string& ip, const std::string& netns, const std::string& config,
              const fs::path& log)
      : log_(log) {
    pid_ = fork();
    if (pid_ == 0) {
      std::vector<std::string> all = {ip,     "netns",    "exec", netns,    testing::Yubi(),
                                      "node", "--config", config, "--quiet"};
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
  ~NodeProcess() { Kill(); }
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

struct Keys {
  std::string pub, secret;
};
Keys NewKeys() {
  char p[41], s[41];
  EXPECT_EQ(zmq_curve_keypair(p, s), 0);
  return {p, s};
}

TEST(NodeServe, NodesOverVethAssembleTheWorldAndAKilledNodeRejoins) {
  const std::string ip = IpCommand();
  if (geteuid() != 0 || ip.empty())
    GTEST_SKIP() << "needs root and iproute2's ip (network namespaces and veth links)";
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
                        << keys.secret << "\", curve_client_keys: [\"" << session.pub << "\"]}\n";
    return path;
  };
  testing::HalfDemoRig(dir);
  const std::string cfg_a =
      node_config("a", "[{name: cam0}, {name: cam1}, {name: cam2}]", net_a.address, node_a);
  const std::string cfg_b =
      node_config("b", "[{name: cam3}, {name: cam4}, {name: cam5}]", net_b.address, node_b);
  const std::string cfg = testing::TestConfig(
      dir,
      "nodes:\n  - {name: a, endpoint: \"tcp://" + net_a.address + ":7790\", curve_server_key: \"" +
          node_a.pub + "\"}\n  - {name: b, endpoint: \"tcp://" + net_b.address +
          ":7790\", curve_server_key: \"" + node_b.pub + "\"}\n" + "server: {curve_secret_key: \"" +
          session.secret + "\", curve_client_keys: [\"" + client.pub + "\"]}\n",
      "session.yaml", 60);

  NodeProcess a(ip, net_a.name, cfg_a, dir / "a.log");
  auto b = std::make_unique<NodeProcess>(ip, net_b.name, cfg_b, dir / "b.log");
  testing::ServeProcess serve({"--config", cfg}, 17560);
  const client::CurveKeys keys{session.pub, client.pub, client.secret};
  const auto status = [&] {
    client::Controller c(serve.ctl(), keys);
    return json::parse(c.Command("status", 3000));
  };
  const auto wait_for = [&](double seconds, const std::function<bool(const json&)>& done) {
    json s;
    const auto end = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
      try {
        s = status();
      } catch (const std::exception&) {
        continue;
      }
      if (done(s)) break;
    }
    return s;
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
    // Node cameras show the world's frame (id mod a minute of frames).
    const FrameTruth t = truth.Truth(f["frame"].get<int64_t>() % SharedSyntheticWorldFrames(60));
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

}  // namespace
}  // namespace yubi
