// yubi serve: the live service. yubi sub / yubi ctl: its command-line clients.
#include <cstdio>
#include <memory>
#include <nlohmann/json.hpp>

#include "client/yubi_client.h"
#include "server/service.h"
#include "tools/yubi/commands.h"

namespace yubi::tools {
namespace {

constexpr const char* kDefaultHttp = "127.0.0.1:7780";

struct ServeArgs {
  std::string config;
  std::string source;
  int64_t frames = 0;
  std::string pub, ctl;
  bool fast = false;
  std::string record;
  bool record_video = false;
  bool record_raw = false;
  int record_video_every = 0;
  bool allow_incomplete = false;
  bool from_blobs = false;
  bool from_regions = false;
  bool quiet = false;
  std::string http = kDefaultHttp;
  std::string http_token;
  bool paused = false;
};

void RunServe(const ServeArgs& a) {
  Config config = Config::Load(a.config);
  ServiceOptions o;
  o.source = a.source;
  o.source_paced = !a.fast;
  o.frames = a.frames;
  o.pub = a.pub;
  o.ctl = a.ctl;
  o.record_dir = a.record;
  o.record_video = a.record_video;
  o.record_raw = a.record_raw;
  o.record_video_every = a.record_video_every;
  o.source_allow_incomplete = a.allow_incomplete;
  o.source_from_blobs = a.from_blobs;
  o.source_from_regions = a.from_regions;
  o.status_line = !a.quiet;
  if (a.http != "off") {
    o.http = a.http;
    o.http_default = a.http == kDefaultHttp;
    o.http_root = YUBI_VIEWER_DIR;
    o.http_token = a.http_token;
  }
  o.paused = a.paused;
  Service service(std::move(config), o);
  StopServiceOnSignals(&service);
  service.Run();
}

struct ClientArgs {
  std::string endpoint;
  std::string topic = "frame";
  int64_t count = 0;
  double timeout_s = 0;
  std::string server_key, public_key, secret_key;
  std::vector<std::string> command;
};

client::CurveKeys Keys(const ClientArgs& a) { return {a.server_key, a.public_key, a.secret_key}; }

void RunSub(const ClientArgs& a) {
  client::Subscriber sub(a.endpoint, a.topic == "all" ? "" : a.topic, Keys(a));
  std::string topic, json;
  int64_t n = 0;
  const auto start = std::chrono::steady_clock::now();
  while (a.count <= 0 || n < a.count) {
    if (sub.Receive(200, &topic, &json)) {
      std::printf("%s\n", json.c_str());
      std::fflush(stdout);
      ++n;
    }
    if (a.timeout_s > 0 &&
        std::chrono::steady_clock::now() - start > std::chrono::duration<double>(a.timeout_s)) {
      if (n == 0)
        throw std::runtime_error(a.endpoint + ": no message within " + std::to_string(a.timeout_s) +
                                 " s (is yubi serve running?)");
      break;
    }
  }
}

void RunCtl(const ClientArgs& a) {
  if (a.command.empty())
    throw InputError("ctl: give a command: status, record-start DIR, record-stop, shutdown");
  const std::string& cmd = a.command[0];
  std::string request;
  if (cmd == "record-start") {
    if (a.command.size() < 2) throw InputError("ctl: record-start needs the folder to record into");
    // The folder goes in as a JSON string.
    std::string dir;
    for (char c : a.command[1]) {
      if (c == '"' || c == '\\') dir += '\\';
      dir += c;
    }
    const bool video = a.command.size() > 2 && a.command[2] == "video";
    request = "{\"cmd\":\"record-start\",\"dir\":\"" + dir + "\"" +
              (video ? ",\"video\":true" : "") + "}";
  } else if (cmd == "status" || cmd == "record-stop" || cmd == "shutdown") {
    request = "{\"cmd\":\"" + cmd + "\"}";
  } else if (cmd == "camera-start" || cmd == "camera-stop" || cmd == "camera-set") {
    // camera-set CAMERA [exposure_us=US] [gain_db=DB]
    if (a.command.size() < 2) throw InputError("ctl: " + cmd + " needs the camera's name");
    nlohmann::json q = {{"cmd", cmd}, {"camera", a.command[1]}};
    for (size_t i = 2; i < a.command.size() && cmd == "camera-set"; ++i) {
      const std::string& kv = a.command[i];
      const size_t eq = kv.find('=');
      const std::string key = kv.substr(0, eq);
      if (eq == std::string::npos || (key != "exposure_us" && key != "gain_db"))
        throw InputError("ctl: camera-set takes exposure_us=US and gain_db=DB, not '" + kv + "'");
      try {
        size_t used = 0;
        q[key] = std::stod(kv.substr(eq + 1), &used);
        if (used != kv.size() - eq - 1) throw std::invalid_argument(kv);
      } catch (const std::exception&) {
        throw InputError("ctl: camera-set: '" + kv + "' is not a number");
      }
    }
    request = q.dump();
  } else {
    throw InputError("ctl: unknown command '" + cmd +
                     "' (expected status, record-start DIR, record-stop, shutdown, camera-set "
                     "CAMERA exposure_us=US gain_db=DB, camera-start CAMERA, camera-stop CAMERA)");
  }
  client::Controller ctl(a.endpoint, Keys(a));
  const std::string reply =
      ctl.Request(request, a.timeout_s > 0 ? static_cast<int>(a.timeout_s * 1000)
                           // Finishing a recording (and the nodes' videos) may take a while.
                           : cmd.rfind("record-", 0) == 0 ? 90000
                                                          : 10000);
  std::printf("%s\n", reply.c_str());
  if (reply.find("\"ok\":false") != std::string::npos)
    throw std::runtime_error("the service refused: " + reply);
}

void AddKeys(CLI::App* cmd, ClientArgs* a) {
  cmd->add_option("--server-key", a->server_key, "The service's CURVE public key (Z85)");
  cmd->add_option("--public-key", a->public_key, "This client's CURVE public key (Z85)");
  cmd->add_option("--secret-key", a->secret_key, "This client's CURVE secret key (Z85)");
}

}  // namespace

void AddServeCommand(CLI::App& app) {
  auto args = std::make_shared<ServeArgs>();
  CLI::App* cmd = app.add_subcommand(
      "serve", "The live service: cameras to labelled markers and joints over ZeroMQ");
  cmd->add_option("--config", args->config, "Session config")
      ->check(CLI::ExistingFile)
      ->default_val(std::string(YUBI_DEFAULT_CONFIG));
  cmd->add_option("--source", args->source, "Replay this recording instead of the cameras");
  cmd->add_option("--frames", args->frames, "Stop after this many frame sets")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 40));
  cmd->add_option("--pub", args->pub, "Stream endpoint (default tcp://127.0.0.1:7720)");
  cmd->add_option("--ctl", args->ctl, "Control endpoint (default tcp://127.0.0.1:7721)");
  cmd->add_flag("--fast", args->fast, "Replay as fast as possible, not at the recording's pace");
  cmd->add_option("--record", args->record, "Start recording into this folder at once");
  cmd->add_flag("--record-video", args->record_video,
                "Keep images so recordings can include video");
  cmd->add_flag("--record-raw", args->record_raw, "Recorded video is raw grey (.avi), not FFV1");
  cmd->add_option("--record-video-every", args->record_video_every,
                  "Keep every k-th frame in recorded video (default: what a measured encode "
                  "budget allows)")
      ->check(CLI::Range(1, 1 << 20));
  cmd->add_flag("--from-blobs", args->from_blobs,
                "Replay the --source recording's 2-D observations, not its video (the default when "
                "its video lacks frames and it has no marker regions)");
  cmd->add_flag("--from-regions", args->from_regions,
                "Detect on the --source recording's marker regions, not its video (the default "
                "when its video lacks frames): the config's detection, at full rate")
      ->excludes("--from-blobs");
  cmd->add_flag("--allow-incomplete", args->allow_incomplete,
                "Replay a --source recording whose writer did not finish (a crash): what it holds");
  cmd->add_flag("--paused", args->paused,
                "Start the --source replay paused (step and resume it from the viewer or with "
                "the control requests step and resume)")
      ->needs("--source");
  cmd->add_flag("--quiet", args->quiet, "No status line");
  cmd->add_option("--http", args->http,
                  "Serve the live viewer on HOST:PORT (off: no viewer); beyond loopback it needs "
                  "an access token, printed at start")
      ->capture_default_str();
  cmd->add_option("--http-token", args->http_token,
                  "The viewer's access token (default: a random one beyond loopback)");
  cmd->callback([args] { RunServe(*args); });
}

void AddSubCommand(CLI::App& app) {
  auto args = std::make_shared<ClientArgs>();
  args->endpoint = "tcp://127.0.0.1:7720";
  CLI::App* cmd = app.add_subcommand("sub", "Print the stream, one JSON object a line");
  cmd->add_option("--endpoint", args->endpoint, "Stream endpoint")->capture_default_str();
  cmd->add_option("--topic", args->topic, "frame, status or all")
      ->check(CLI::IsMember({"frame", "status", "all"}));
  cmd->add_option("--count", args->count, "Stop after this many messages")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 40));
  cmd->add_option("--timeout", args->timeout_s, "Give up after this many seconds")
      ->check(CLI::Range(0.0, 1e6));
  AddKeys(cmd, args.get());
  cmd->callback([args] { RunSub(*args); });
}

void AddCtlCommand(CLI::App& app) {
  auto args = std::make_shared<ClientArgs>();
  args->endpoint = "tcp://127.0.0.1:7721";
  CLI::App* cmd = app.add_subcommand(
      "ctl",
      "Talk to a running service: status | record-start DIR [video] | record-stop | shutdown | "
      "camera-set CAMERA [exposure_us=US] [gain_db=DB] | camera-start CAMERA | camera-stop CAMERA");
  cmd->add_option("--endpoint", args->endpoint, "Control endpoint")->capture_default_str();
  cmd->add_option("--timeout", args->timeout_s,
                  "Seconds to wait for the reply (default 10; 90 for record-start and record-stop)")
      ->check(CLI::Range(0.0, 1e6));
  AddKeys(cmd, args.get());
  cmd->add_option("command", args->command, "The command and its argument");
  cmd->callback([args] { RunCtl(*args); });
}

}  // namespace yubi::tools
