// yubi node: a camera node (docs/nodes.md).
#include <csignal>
#include <memory>

#include "server/node.h"
#include "tools/yubi/commands.h"

namespace yubi::tools {
namespace {

struct NodeArgs {
  std::string config;
  std::string pub;
  std::string ctl;
  std::string name;
  int64_t frames = 0;
  int record_video_every = 0;
  bool quiet = false;
};

CameraNode* g_node = nullptr;
void OnSignal(int) {
  if (g_node) g_node->RequestStop();
}

void RunNode(const NodeArgs& a) {
  CameraNodeOptions o;
  o.pub = a.pub;
  o.ctl = a.ctl;
  o.name = a.name;
  o.frames = a.frames;
  o.record_video_every = a.record_video_every;
  o.quiet = a.quiet;
  CameraNode node(Config::Load(a.config), o);
  g_node = &node;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
  node.Run();
  g_node = nullptr;
}

}  // namespace

void AddNodeCommand(CLI::App& app) {
  auto args = std::make_shared<NodeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "node", "A camera node: its cameras' 2-D observations, published for a session's yubi serve");
  cmd->add_option("--config", args->config, "The node's session config (its cameras, the rig)")
      ->check(CLI::ExistingFile)
      ->required();
  cmd->add_option("--pub", args->pub, "Endpoint to publish on (default: the config's server.pub)");
  cmd->add_option("--ctl", args->ctl,
                  "Control endpoint for the session's requests (default: the config's server.ctl "
                  "if it names one, else none)");
  cmd->add_option("--name", args->name, "The node's name in its messages (default: config stem)");
  cmd->add_option("--frames", args->frames, "Stop after this many frame sets")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 40));
  cmd->add_option("--record-video-every", args->record_video_every,
                  "A recording the session asks for keeps every k-th frame in each camera's video "
                  "(default: decided from a measured encode budget)")
      ->check(CLI::Range(0, 1000000));
  cmd->add_flag("--quiet", args->quiet, "No status line");
  cmd->callback([args] { RunNode(*args); });
}

}  // namespace yubi::tools
