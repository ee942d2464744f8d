#include "server/control.h"

#include <algorithm>
#include <filesystem>
#include <nlohmann/json.hpp>

#include "util/error.h"

namespace yubi {
namespace {

constexpr size_t kMaxControlBytes = 64 * 1024;

// Serialises a reply. Text that came from outside (a request's bytes quoted in an error) may not be
// valid UTF-8: it is replaced, never thrown on.
std::string Dump(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string Error(const std::string& e) { return Dump({{"ok", false}, {"error", e}}); }

// A camera node's reply as a JSON object; what is not one becomes an error reply naming the node.
nlohmann::json NodeReply(const std::string& node, const std::string& answer) {
  nlohmann::json a = nlohmann::json::parse(answer, nullptr, /*allow_exceptions=*/false);
  if (a.is_discarded() || !a.is_object())
    return {{"ok", false},
            {"error", "node '" + node + "' answered with what is not a JSON object"}};
  return a;
}

std::string Handle(const std::string& request, ControlHandler* handler) {
  using nlohmann::json;
  json req;
  try {
    req = json::parse(request);
  } catch (const json::exception& e) {
    return Error(std::string("malformed request (not JSON): ") + e.what());
  }
  if (!req.is_object() || !req.contains("cmd") || !req["cmd"].is_string())
    return Error("malformed request: expected {\"cmd\": \"...\"}");
  const std::string cmd = req["cmd"];
  if (cmd == "status") {
    json s = json::parse(handler->Status());
    s["ok"] = true;
    return Dump(s);
  }
  if (cmd == "record-start") {
    if (!req.contains("dir") || !req["dir"].is_string() || req["dir"].get<std::string>().empty())
      return Error("record-start needs \"dir\": the folder to record into");
    if (req.contains("video") && !req["video"].is_boolean())
      return Error("record-start: \"video\" must be true or false");
    const bool video = req.value("video", false);
    std::string dir;
    try {
      dir = handler->RecordStart(req["dir"].get<std::string>(), video);
    } catch (const std::exception& e) {
      return Error(e.what());
    }
    json reply{{"ok", true}, {"dir", dir}, {"video", video}};
    // Camera nodes record their own cameras' video on their own computers, in a folder of the
    // session's recording named by the node (each node's reply says where, or why not).
    if (video) {
      const auto nodes = handler->AskNodes(
          [&](const std::string& node) {
            return Dump(json{{"cmd", "record-start"},
                             {"dir", (std::filesystem::path(dir) / node).string()},
                             {"video", true}});
          },
          ControlHandler::kNodeRecordTimeoutMs);
      for (const auto& [node, answer] : nodes) reply["nodes"][node] = NodeReply(node, answer);
    }
    return Dump(reply);
  }
  if (cmd == "record-stop") {
    // The nodes are asked whatever became of the session's own recording, so that theirs never
    // go on unstopped.
    std::optional<RecordingStatus> r;
    std::string own_error;
    try {
      r = handler->RecordStop();
      if (!r) own_error = "not recording";
    } catch (const std::exception& e) {
      own_error = std::string("recording could not be finished: ") + e.what();
    }
    const auto nodes = handler->AskNodes(
        [](const std::string&) {
          return Dump(json{{"cmd", "record-stop"}});
        },
        ControlHandler::kNodeRecordTimeoutMs);
    json reply = own_error.empty() ? json::parse(RecordStopJson(*r))
                                   : json{{"ok", false}, {"error", own_error}};
    for (const auto& [node, answer] : nodes) {
      json a = NodeReply(node, answer);
      // A node that was not recording (no video was asked) is left out.
      if (!a.value("ok", false) && a.value("error", "") == "not recording") continue;
      reply["nodes"][node] = a;
    }
    return Dump(reply);
  }
  if (cmd == "shutdown") {
    handler->Shutdown();
    return Dump(json{{"ok", true}});
  }
  if (cmd == "pause" || cmd == "resume" || cmd == "step") {
    int frames = 1;
    if (cmd == "step" && req.contains("frames")) {
      if (!req["frames"].is_number_integer() || req["frames"].get<int64_t>() < 1 ||
          req["frames"].get<int64_t>() > 100000)
        return Error("step: \"frames\" must be a whole number from 1 to 100000");
      frames = req["frames"].get<int>();
    }
    int64_t frame = 0;
    try {
      frame = cmd == "step" ? handler->Step(frames) : handler->Pause(cmd == "pause");
    } catch (const std::exception& e) {
      return Error(e.what());
    }
    return Dump(json{{"ok", true}, {"paused", handler->paused()}, {"frame", frame}});
  }
  if (CameraRequest r; ParseCameraRequestCommand(cmd, &r.action)) {
    if (!req.contains("camera") || !req["camera"].is_string() ||
        req["camera"].get<std::string>().empty())
      return Error(cmd + " needs \"camera\": the camera's name in the rig");
    r.camera = req["camera"].get<std::string>();
    if (r.action == CameraRequest::Action::kSet) {
      if (req.contains("exposure_us")) {
        if (!req["exposure_us"].is_number() || !(req["exposure_us"].get<double>() > 0) ||
            req["exposure_us"].get<double>() > 1e7)
          return Error("camera-set: \"exposure_us\" must be a number of microseconds in (0, 1e7]");
        r.exposure_us = req["exposure_us"].get<double>();
      }
      if (req.contains("gain_db")) {
        if (!req["gain_db"].is_number() || !(req["gain_db"].get<double>() >= 0) ||
            req["gain_db"].get<double>() > 100)
          return Error("camera-set: \"gain_db\" must be a number of dB in [0, 100]");
        r.gain_db = req["gain_db"].get<double>();
      }
      if (r.exposure_us <= 0 && r.gain_db < 0)
        return Error("camera-set needs \"exposure_us\" or \"gain_db\"");
    }
    const CameraReply a = handler->ControlCamera(r);
    if (!a.ok) {
      json e{{"ok", false}, {"error", a.error}};
      if (!a.node.empty()) e["node"] = a.node;  // where it failed
      return Dump(e);
    }
    json reply{{"ok", true},
               {"camera", r.camera},
               {"state", a.state},
               {"exposure_us", a.exposure_us},
               {"gain_db", a.gain_db}};
    if (!a.node.empty()) reply["node"] = a.node;
    return Dump(reply);
  }
  return Error("unknown command '" + cmd +
               "' (expected status, record-start, record-stop, shutdown, pause, resume, step, "
               "camera-set, camera-start, camera-stop)");
}

std::string BindError(const std::string& endpoint, const zmq::error_t& e) {
  std::string msg = endpoint + ": cannot bind: " + e.what();
  if (e.num() == EADDRINUSE) msg += " (is another yubi serve running on it?)";
  return msg;
}

}  // namespace

std::string AnswerControlRequest(const std::string& request, ControlHandler* handler) {
  // Whatever a request holds, it is answered and the service goes on.
  try {
    return Handle(request, handler);
  } catch (const std::exception& e) {
    return Error(std::string("request failed: ") + e.what());
  }
}

void BindServerSocket(zmq::socket_t* socket, const ServerConfig& server,
                      const std::string& endpoint) {
  if (!server.curve_secret_key.empty()) {
    socket->set(zmq::sockopt::curve_server, 1);
    socket->set(zmq::sockopt::curve_secretkey, server.curve_secret_key);
    socket->set(zmq::sockopt::zap_domain, "yubi");
  }
  try {
    socket->bind(endpoint);
  } catch (const zmq::error_t& e) {
    throw InputError(BindError(endpoint, e));
  }
}

ZapHandler::ZapHandler(zmq::context_t* ctx, const std::vector<std::string>& client_keys_z85)
    : socket_(*ctx, zmq::socket_type::rep) {
  for (const auto& k : client_keys_z85) {
    uint8_t raw[32];
    if (zmq_z85_decode(raw, k.c_str()) != nullptr)
      allowed_.emplace_back(reinterpret_cast<char*>(raw), 32);
  }
  // libzmq asks this socket about every CURVE connection.
  socket_.bind("inproc://zeromq.zap.01");
  socket_.set(zmq::sockopt::rcvtimeo, 200);
  thread_ = std::thread([this] { Run(); });
}

ZapHandler::~ZapHandler() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ZapHandler::Run() {
  // Request: version, request id, domain, address, identity, mechanism, credentials.
  while (!stop_) {
    std::vector<zmq::message_t> parts;
    zmq::message_t m;
    if (!socket_.recv(m)) continue;
    parts.push_back(std::move(m));
    while (parts.back().more()) {
      zmq::message_t next;
      if (!socket_.recv(next)) break;
      parts.push_back(std::move(next));
    }
    const std::string id = parts.size() > 1 ? parts[1].to_string() : "";
    const std::string mechanism = parts.size() > 5 ? parts[5].to_string() : "";
    bool ok = false;
    if (mechanism == "CURVE" && parts.size() > 6 && parts[6].size() == 32) {
      const std::string key = parts[6].to_string();
      ok = std::find(allowed_.begin(), allowed_.end(), key) != allowed_.end();
    }
    socket_.send(zmq::buffer(std::string("1.0")), zmq::send_flags::sndmore);
    socket_.send(zmq::buffer(id), zmq::send_flags::sndmore);
    socket_.send(zmq::buffer(std::string(ok ? "200" : "400")), zmq::send_flags::sndmore);
    socket_.send(zmq::buffer(std::string(ok ? "OK" : "unknown client key")),
                 zmq::send_flags::sndmore);
    socket_.send(zmq::buffer(std::string(ok ? "client" : "")), zmq::send_flags::sndmore);
    socket_.send(zmq::buffer(std::string()), zmq::send_flags::none);
  }
}

ControlServer::ControlServer(zmq::context_t* ctx, const ServerConfig& server,
                             std::function<std::string(const std::string&)> answer)
    : socket_(*ctx, zmq::socket_type::rep), answer_(std::move(answer)) {
  socket_.set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(kMaxControlBytes));
  socket_.set(zmq::sockopt::rcvtimeo, 100);
  socket_.set(zmq::sockopt::linger, 0);
  BindServerSocket(&socket_, server, server.ctl);
  thread_ = std::thread([this] { Run(); });
}

ControlServer::~ControlServer() { Stop(); }

void ControlServer::Stop() {
  stop_ = true;
  if (thread_.joinable()) thread_.join();
}

void ControlServer::Run() {
  while (!stop_) {
    zmq::message_t req;
    zmq::recv_result_t got;
    try {
      got = socket_.recv(req);
    } catch (const zmq::error_t&) {
      continue;
    }
    if (!got) continue;
    // A request in several frames is answered as malformed (REP must still answer once).
    std::string text = req.to_string();
    bool multipart = false;
    while (req.more()) {
      multipart = true;
      zmq::message_t rest;
      if (!socket_.recv(rest)) break;
      req = std::move(rest);
    }
    const std::string reply =
        multipart ? Error("malformed request: one frame expected") : answer_(text);
    try {
      socket_.send(zmq::buffer(reply), zmq::send_flags::none);
    } catch (const zmq::error_t&) {
    }
  }
}

}  // namespace yubi
