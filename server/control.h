#pragma once

#include <atomic>
#include <functional>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>
#include <zmq.hpp>

#include "server/config.h"
#include "server/frame_source.h"
#include "server/stream_json.h"

namespace yubi {

// The control protocol (docs/protocol.md): what a request asks of the service.
class ControlHandler {
 public:
  virtual ~ControlHandler() = default;
  // The latest status object (yubi.status/1).
  virtual std::string Status() = 0;
  // Starts a recording into `dir`; returns its folder. Throws (the message is the error reply).
  virtual std::string RecordStart(const std::string& dir, bool video) = 0;
  // Stops the recording and finalises it; nullopt when none runs. Throws when it cannot finish.
  virtual std::optional<RecordingStatus> RecordStop() = 0;
  virtual void Shutdown() = 0;
  // Pauses or resumes a replay (`pause`, `resume`), or lets `frames` more frame sets through a
  // paused one (`step`); returns the last frame set handed to the sinks. Throws (the message is the
  // error reply) when the session is not a replay.
  virtual int64_t Pause(bool pause) { throw std::runtime_error("pause needs a replay (--source)"); }
  virtual int64_t Step(int frames) { throw std::runtime_error("step needs a replay (--source)"); }
  virtual bool paused() { return false; }
  // camera-set, camera-start, camera-stop: carried out where the camera runs (its thread here, or
  // its camera node). Never throws: a failure is the reply's error.
  virtual CameraReply ControlCamera(const CameraRequest& request) {
    CameraReply r;
    r.error = "this service has no cameras to control";
    return r;
  }
  // A session with camera nodes: sends make(node) to every node with a control endpoint (all at
  // once), and returns each node's name and JSON reply, or an error reply for a node that does not
  // answer within timeout_ms (record-start / record-stop with video).
  static constexpr int kNodeRecordTimeoutMs = 60000;  // a node's video may take a while to finish
  virtual std::vector<std::pair<std::string, std::string>> AskNodes(
      const std::function<std::string(const std::string& node)>& make, int timeout_ms) {
    return {};
  }
};

// The reply to one single-frame request of any bytes, with the request's effects. Never throws:
// whatever a request holds is answered (malformed requests and failures as {"ok": false, ...}).
std::string AnswerControlRequest(const std::string& request, ControlHandler* handler);

// Binds a server socket of the service (PUB or REP), a CURVE server when the config has keys.
// Throws InputError naming the endpoint when it cannot be bound.
void BindServerSocket(zmq::socket_t* socket, const ServerConfig& server,
                      const std::string& endpoint);

// ZAP (RFC 27) for CURVE: admits exactly the config's client keys (libzmq alone would admit any).
// Made before the sockets it guards are bound; answers on its own thread until destroyed.
class ZapHandler {
 public:
  ZapHandler(zmq::context_t* ctx, const std::vector<std::string>& client_keys_z85);
  ~ZapHandler();

 private:
  void Run();
  zmq::socket_t socket_;
  std::vector<std::string> allowed_;  // raw 32-byte keys
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

// The control endpoint: a REP socket answering every request on its own thread with `answer`
// (a request in several frames is answered as malformed). Throws InputError when it cannot bind.
class ControlServer {
 public:
  ControlServer(zmq::context_t* ctx, const ServerConfig& server,
                std::function<std::string(const std::string&)> answer);
  ~ControlServer();  // stops
  void Stop();

 private:
  void Run();
  zmq::socket_t socket_;
  std::function<std::string(const std::string&)> answer_;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace yubi
