#pragma once

// A small client for the yubi stream and control endpoints (docs/protocol.md). ZeroMQ and the JSON
// parser stay inside the library.

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace yubi::client {

// CURVE keys (Z85, 40 characters) for a service that is not on loopback.
struct CurveKeys {
  std::string server_public;
  std::string client_public;
  std::string client_secret;
  bool enabled() const { return !server_public.empty(); }
};

struct Point {
  std::string label;  // J1…J9 for markers and joints; empty for unlabelled points
  std::array<double, 3> pos{};
  double residual_mm = 0;
  int cameras = 0;
};

// One `frame` message, parsed.
struct FrameMessage {
  int64_t frame = 0;
  int64_t timestamp_ns = 0;
  int64_t latency_us = 0;
  int cameras_expected = 0, cameras_present = 0;
  std::vector<Point> markers;    // measured, labelled
  std::vector<Point> unlabeled;  // measured, not a marker of the set
  std::vector<Point> joints;     // the model's estimates
  std::string json;              // the message as received
  const Point* marker(const std::string& label) const;
  const Point* joint(const std::string& label) const;
};

class Subscriber {
 public:
  // Connects to a PUB endpoint and subscribes to `topic` ("" for all).
  explicit Subscriber(const std::string& endpoint, const std::string& topic = "frame",
                      const CurveKeys& keys = {});
  ~Subscriber();
  // Waits up to timeout_ms for a message; false on timeout.
  bool Receive(int timeout_ms, std::string* topic, std::string* json);
  // Receives the next `frame` message (other topics are skipped); nullopt on timeout.
  std::optional<FrameMessage> ReceiveFrame(int timeout_ms);

  // Throws std::runtime_error for a message that is not a yubi.frame/1 frame.
  static FrameMessage ParseFrame(const std::string& json);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

class Controller {
 public:
  explicit Controller(const std::string& endpoint, const CurveKeys& keys = {});
  ~Controller();
  // Sends a request ({"cmd": ...}) and returns the reply; throws std::runtime_error on timeout (the
  // connection is then reset so the next request can go out).
  std::string Request(const std::string& json, int timeout_ms = 3000);
  std::string Command(const std::string& cmd, int timeout_ms = 3000) {
    return Request("{\"cmd\":\"" + cmd + "\"}", timeout_ms);
  }

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace yubi::client
