#pragma once

// A small client for the yubi stream and control endpoints (docs/protocol.md). ZeroMQ and the JSON
// parser stay inside the library.

#include <array>
#include <cstdint>
#include <limits>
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

inline constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

struct Point {
  std::string label;  // J1…J9 for markers and joints; empty for unlabelled points
  std::array<double, 3> pos{};
  double residual_mm = 0;
  int cameras = 0;
  // Where pos comes from: "measured" (the cameras), "model" (filled by the regression model while
  // the marker is hidden) or "predicted" (the tracker's gap filling).
  std::string source = "measured";
  bool measured() const { return source == "measured"; }
  // Joints only (yubi.frame/2): the model's estimate and its distance from a measured joint; NaN
  // when absent.
  std::array<double, 3> model_pos{kNaN, kNaN, kNaN};
  double model_error_mm = kNaN;
};

// The finger joints' flexion, degrees (docs/protocol.md): NaN where a joint is missing.
struct Flexion {
  double index_mp = kNaN, index_pip = kNaN, index_dip = kNaN;
  double thumb_cm = kNaN, thumb_mp = kNaN, thumb_ip = kNaN;
};

// One `frame` message, parsed.
struct FrameMessage {
  int64_t frame = 0;
  int64_t timestamp_ns = 0;
  int64_t latency_us = 0;
  int cameras_expected = 0, cameras_present = 0;
  // Whole frame sets the service has dropped so far because it was behind (0 from a service that
  // does not send it).
  int64_t dropped_sets = 0;
  int schema_version = 0;        // 1 or 2 (yubi.frame/N)
  std::vector<Point> markers;    // labelled: measured, or filled (Point::source)
  std::vector<Point> unlabeled;  // measured, not a marker of the set
  // J2, J3, J4, J5, J7, J8: measured, or the model's estimate where hidden (Point::source); in
  // yubi.frame/1 the model's estimates.
  std::vector<Point> joints;
  Flexion flexion_deg;               // yubi.frame/2
  bool model_ok = false;             // the model gave an estimate this frame
  bool model_fallback = false;       // ... from its positions-only fallback
  int model_filled = 0;              // markers the model filled this frame
  double model_rms_error_mm = kNaN;  // model vs the measured joints that test it
  std::string json;                  // the message as received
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

  // Throws std::runtime_error for a message that is not a yubi.frame/1 or /2 frame.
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
