#include "client/yubi_client.h"

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <zmq.hpp>

namespace yubi::client {
namespace {

void ApplyCurve(zmq::socket_t& s, const CurveKeys& k) {
  if (!k.enabled()) return;
  s.set(zmq::sockopt::curve_serverkey, k.server_public);
  s.set(zmq::sockopt::curve_publickey, k.client_public);
  s.set(zmq::sockopt::curve_secretkey, k.client_secret);
}

// A number, or NaN for null or absent.
double Number(const nlohmann::json& o, const char* key) {
  return o.contains(key) && o[key].is_number() ? o[key].get<double>() : kNaN;
}

std::vector<Point> Points(const nlohmann::json& a) {
  std::vector<Point> out;
  if (!a.is_array()) return out;
  for (const auto& p : a) {
    Point q;
    q.label = p.value("label", "");
    const auto& pos = p.at("pos");
    for (int i = 0; i < 3; ++i) q.pos[i] = pos.at(i).get<double>();
    if (p.contains("residual_mm") && p["residual_mm"].is_number()) q.residual_mm = p["residual_mm"];
    q.cameras = p.value("cameras", 0);
    if (p.contains("source") && p["source"].is_string()) q.source = p["source"];
    if (p.contains("model_pos") && p["model_pos"].is_array())
      for (int i = 0; i < 3; ++i) q.model_pos[i] = p["model_pos"].at(i).get<double>();
    q.model_error_mm = Number(p, "model_error_mm");
    out.push_back(q);
  }
  return out;
}

}  // namespace

const Point* FrameMessage::marker(const std::string& label) const {
  for (const auto& p : markers)
    if (p.label == label) return &p;
  return nullptr;
}
const Point* FrameMessage::joint(const std::string& label) const {
  for (const auto& p : joints)
    if (p.label == label) return &p;
  return nullptr;
}

struct Subscriber::Impl {
  zmq::context_t ctx{1};
  zmq::socket_t sock{ctx, zmq::socket_type::sub};
};

Subscriber::Subscriber(const std::string& endpoint, const std::string& topic, const CurveKeys& keys)
    : impl_(std::make_unique<Impl>()) {
  ApplyCurve(impl_->sock, keys);
  impl_->sock.set(zmq::sockopt::linger, 0);
  impl_->sock.set(zmq::sockopt::subscribe, topic);
  impl_->sock.connect(endpoint);
}

Subscriber::~Subscriber() = default;

bool Subscriber::Receive(int timeout_ms, std::string* topic, std::string* json) {
  zmq::pollitem_t item{impl_->sock.handle(), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms)) <= 0) return false;
  zmq::message_t t, body;
  if (!impl_->sock.recv(t)) return false;
  *topic = t.to_string();
  json->clear();
  if (t.more() && impl_->sock.recv(body)) *json = body.to_string();
  while (body.more()) {  // ignore unexpected extra frames
    zmq::message_t extra;
    if (!impl_->sock.recv(extra)) break;
    body = std::move(extra);
  }
  return true;
}

std::optional<FrameMessage> Subscriber::ReceiveFrame(int timeout_ms) {
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  std::string topic, json;
  while (true) {
    const int left = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                          end - std::chrono::steady_clock::now())
                                          .count());
    if (left < 0 || !Receive(std::max(left, 0), &topic, &json)) return std::nullopt;
    if (topic == "frame") return ParseFrame(json);
  }
}

FrameMessage Subscriber::ParseFrame(const std::string& text) {
  FrameMessage f;
  try {
    const auto j = nlohmann::json::parse(text);
    const std::string schema = j.value("schema", "");
    if (schema == "yubi.frame/1") {
      f.schema_version = 1;
    } else if (schema == "yubi.frame/2") {
      f.schema_version = 2;
    } else {
      throw std::runtime_error("not a yubi.frame/1 or /2 message (schema '" + schema + "')");
    }
    f.frame = j.at("frame");
    f.timestamp_ns = j.at("timestamp_ns");
    f.latency_us = j.at("latency_us");
    f.cameras_expected = j.at("cameras").at("expected");
    f.cameras_present = j.at("cameras").at("present");
    f.dropped_sets = j.value("dropped_sets", int64_t{0});
    f.markers = Points(j.at("markers"));
    f.unlabeled = Points(j.at("unlabeled"));
    f.joints = Points(j.at("joints"));
    if (j.contains("flexion_deg") && j["flexion_deg"].is_object()) {
      const auto& x = j["flexion_deg"];
      f.flexion_deg = {Number(x, "index_mp"), Number(x, "index_pip"), Number(x, "index_dip"),
                       Number(x, "thumb_cm"), Number(x, "thumb_mp"),  Number(x, "thumb_ip")};
    }
    if (j.contains("model") && j["model"].is_object()) {
      const auto& m = j["model"];
      f.model_ok = m.value("ok", false);
      f.model_fallback = m.value("fallback", false);
      f.model_filled = m.value("filled", 0);
      f.model_rms_error_mm = Number(m, "rms_error_mm");
    }
  } catch (const nlohmann::json::exception& e) {
    throw std::runtime_error(std::string("bad frame message: ") + e.what());
  }
  f.json = text;
  return f;
}

struct Controller::Impl {
  std::string endpoint;
  CurveKeys keys;
  zmq::context_t ctx{1};
  std::unique_ptr<zmq::socket_t> sock;
  void Connect() {
    sock = std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::req);
    ApplyCurve(*sock, keys);
    sock->set(zmq::sockopt::linger, 0);
    sock->connect(endpoint);
  }
};

Controller::Controller(const std::string& endpoint, const CurveKeys& keys)
    : impl_(std::make_unique<Impl>()) {
  impl_->endpoint = endpoint;
  impl_->keys = keys;
  impl_->Connect();
}

Controller::~Controller() = default;

std::string Controller::Request(const std::string& json, int timeout_ms) {
  impl_->sock->send(zmq::buffer(json), zmq::send_flags::none);
  zmq::pollitem_t item{impl_->sock->handle(), 0, ZMQ_POLLIN, 0};
  if (zmq::poll(&item, 1, std::chrono::milliseconds(timeout_ms)) <= 0) {
    impl_->Connect();  // a REQ socket that got no answer cannot send again
    throw std::runtime_error(impl_->endpoint + ": no reply within " + std::to_string(timeout_ms) +
                             " ms (is yubi serve running?)");
  }
  zmq::message_t reply;
  if (!impl_->sock->recv(reply)) throw std::runtime_error(impl_->endpoint + ": receive failed");
  return reply.to_string();
}

}  // namespace yubi::client
