#include "server/viewer.h"

#include <libwebsockets.h>

#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <deque>
#include <fstream>
#include <nlohmann/json.hpp>
#include <random>
#include <set>
#include <thread>

#include "capture/frame.h"
#include "tracking/marker_set.h"
#include "util/error.h"

namespace yubi {

bool LatestSlot::Due(int64_t now_ns) const {
  std::lock_guard<std::mutex> lock(mu_);
  return seq_ == 0 || now_ns - last_ns_ >= min_interval_ns_;
}

void LatestSlot::Put(std::shared_ptr<const std::string> message, int64_t now_ns) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    message_.swap(message);  // the old one is freed outside the lock
    ++seq_;
    last_ns_ = now_ns;
  }
  cv_.notify_all();
}

std::shared_ptr<const std::string> LatestSlot::WaitNewer(uint64_t* seq, int64_t timeout_ns) {
  std::unique_lock<std::mutex> lock(mu_);
  if (!cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                    [&] { return closed_ || seq_ > *seq; }) ||
      closed_)
    return nullptr;
  *seq = seq_;
  return message_;
}

uint64_t LatestSlot::seq() const {
  std::lock_guard<std::mutex> lock(mu_);
  return seq_;
}

void LatestSlot::Close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
  }
  cv_.notify_all();
}

bool IsLoopbackHttp(const std::string& http) {
  const size_t colon = http.rfind(':');
  const std::string host = colon == std::string::npos ? http : http.substr(0, colon);
  return host.rfind("127.", 0) == 0 || host == "localhost" || host == "[::1]";
}

std::string MakeAccessToken() {
  std::random_device rd;  // the kernel's random source
  std::string token;
  char buf[9];
  for (int i = 0; i < 4; ++i) {
    std::snprintf(buf, sizeof(buf), "%08x", static_cast<unsigned>(rd()));
    token += buf;
  }
  return token;
}

namespace {

constexpr size_t kMaxRequestBytes = 64 * 1024;

// The control requests a page may make (not shutdown: a viewer watches the service).
const std::set<std::string> kPageRequests = {"status", "record-start", "record-stop",
                                             "pause",  "resume",       "step"};

std::string Fmt(double v, const char* f = "%.2f") {
  char buf[32];
  std::snprintf(buf, sizeof(buf), f, v);
  return buf;
}

std::string Base64(const std::vector<uint8_t>& data) {
  static const char* kDigits = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((data.size() + 2) / 3 * 4);
  for (size_t i = 0; i < data.size(); i += 3) {
    const uint32_t n = (uint32_t{data[i]} << 16) |
                       (i + 1 < data.size() ? uint32_t{data[i + 1]} << 8 : 0) |
                       (i + 2 < data.size() ? uint32_t{data[i + 2]} : 0);
    out += kDigits[(n >> 18) & 63];
    out += kDigits[(n >> 12) & 63];
    out += i + 1 < data.size() ? kDigits[(n >> 6) & 63] : '=';
    out += i + 2 < data.size() ? kDigits[n & 63] : '=';
  }
  return out;
}

// One camera's grey image as the page is sent it: a PNG, base64 in a JSON message.
std::string ImageMessage(const CameraImage& img) {
  const cv::Mat m(img.height, img.width, CV_8UC1, const_cast<uint8_t*>(img.pixels.data()));
  std::vector<uint8_t> png;
  if (img.pixels.empty() || !cv::imencode(".png", m, png, {cv::IMWRITE_PNG_COMPRESSION, 3}))
    return "";
  return "{\"type\":\"image\",\"camera\":" + std::to_string(img.camera) +
         ",\"frame_id\":" + std::to_string(img.frame_id) +
         ",\"width\":" + std::to_string(img.width) + ",\"height\":" + std::to_string(img.height) +
         ",\"scale\":" + std::to_string(img.scale) + ",\"png\":\"" + Base64(png) + "\"}";
}

// What the page is told once, on connecting: the rig, the marker set, the session's kind.
std::string HelloJson(const Rig& rig, const std::string& marker_set_path, bool model, bool replay,
                      double max_hz, bool images) {
  nlohmann::json j;
  j["type"] = "hello";
  j["schema"] = "yubi.viewer/1";
  j["replay"] = replay;
  j["model"] = model;
  j["max_hz"] = max_hz;
  j["images"] = images;
  nlohmann::json cams = nlohmann::json::array();
  for (const PinholeCamera& c : rig.cameras) {
    nlohmann::json cj;
    cj["name"] = c.name;
    cj["width"] = c.width;
    cj["height"] = c.height;
    cj["intrinsics"] = {c.fx, c.fy, c.cx, c.cy};
    std::vector<double> r(9);
    for (int i = 0; i < 9; ++i) r[i] = c.rotation(i / 3, i % 3);
    cj["rotation"] = r;  // cam_from_world, row-major
    cj["translation"] = {c.translation.x(), c.translation.y(), c.translation.z()};
    auto q = rig.camera_quality.find(c.name);
    cj["quality"] =
        q == rig.camera_quality.end() ? nlohmann::json::object() : nlohmann::json(q->second);
    cams.push_back(cj);
  }
  j["rig"]["cameras"] = cams;
  j["rig"]["quality"] = rig.quality;
  nlohmann::json ms;
  ms["markers"] = nlohmann::json::array();
  ms["segments"] = nlohmann::json::array();
  if (!marker_set_path.empty()) {
    const MarkerSet set = MarkerSet::Load(marker_set_path);
    ms["name"] = set.name;
    for (const auto& m : set.markers)
      ms["markers"].push_back({{"label", m.label}, {"name", m.name}});
    for (const auto& s : set.segments) ms["segments"].push_back({s.from, s.to});
  }
  j["marker_set"] = ms;
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

// One browser: what it was sent last, what it asked for, what waits to go to it.
struct Client {
  uint64_t frame_seq = 0, status_seq = 0;
  bool hello_sent = false;
  bool wants_frame = false;         // asked `next` and not yet sent one
  std::deque<std::string> out;      // replies and errors, bounded
  std::string in;                   // a message arriving in fragments
  bool close_after_out = false;     // an oversized message: closed once its error is out
  std::vector<uint64_t> image_seq;  // [camera] the last image sent; empty: none asked
  std::vector<bool> wants_image;    // [camera]
};

constexpr size_t kMaxQueued = 16;  // replies waiting for one browser; more are dropped

}  // namespace

struct ViewerSink::Impl {
  ViewerOptions options;
  Rig rig;
  FrameJsonOptions json;
  Answer answer;
  std::string hello;
  std::vector<std::string> labels;  // the marker set's, by index
  std::string url;
  std::atomic<int> clients{0};
  LatestSlot frames;
  LatestSlot status;
  // The cameras' grey images, encoded off the cameras' threads by `encoder`: [camera] the newest.
  std::vector<std::unique_ptr<LatestSlot>> images;
  std::thread encoder;

  // libwebsockets: one service thread does all of the viewer's network input and output.
  lws_context* ctx = nullptr;
  std::vector<lws_protocols> protocols;
  lws_http_mount mount{};
  std::string iface;
  std::atomic<bool> stop{false};
  std::thread thread;
  std::string buffer;  // LWS_PRE + a message, reused for every write

  explicit Impl(const ViewerOptions& o)
      : options(o), frames(static_cast<int64_t>(1e9 / std::max(1.0, o.max_hz))) {}

  void Queue(Client* c, std::string text) {
    if (c->out.size() < kMaxQueued) c->out.push_back(std::move(text));
  }
  void QueueError(Client* c, const std::string& error) {
    nlohmann::json j = {{"type", "error"}, {"error", error}};
    Queue(c, j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace));
  }
  // Writes one text message; false when the connection failed.
  bool Write(lws* wsi, const std::string& text) {
    buffer.resize(LWS_PRE + text.size());
    std::memcpy(buffer.data() + LWS_PRE, text.data(), text.size());
    return lws_write(wsi, reinterpret_cast<unsigned char*>(buffer.data()) + LWS_PRE, text.size(),
                     LWS_WRITE_TEXT) >= static_cast<int>(text.size());
  }
  // The browser's socket can take a message: the next one due to it, if any.
  int OnWritable(lws* wsi, Client* c);
  // One whole message from a page.
  void OnMessage(Client* c, const std::string& data);
  std::string FrameMessage(const TrackedFrameSet& f) const;
};

namespace {

struct Session {
  Client* client;
};

int Callback(lws* wsi, lws_callback_reasons reason, void* user, void* in, size_t len) {
  auto* m = static_cast<ViewerSink::Impl*>(lws_context_user(lws_get_context(wsi)));
  auto* session = static_cast<Session*>(user);
  switch (reason) {
    case LWS_CALLBACK_FILTER_PROTOCOL_CONNECTION: {
      char uri[64] = "";
      if (lws_hdr_copy(wsi, uri, sizeof(uri), WSI_TOKEN_GET_URI) <= 0 ||
          std::strcmp(uri, "/ws") != 0)
        return 1;
      if (!m->options.token.empty()) {
        char buf[160] = "";
        const char* token = lws_get_urlarg_by_name(wsi, "token=", buf, sizeof(buf));
        if (!token || token != m->options.token) return 1;  // refused before the handshake
      }
      return m->clients.load() >= m->options.max_clients ? 1 : 0;
    }
    case LWS_CALLBACK_ESTABLISHED:
      session->client = new Client();
      m->clients.fetch_add(1);
      lws_callback_on_writable(wsi);  // the hello
      return 0;
    case LWS_CALLBACK_CLOSED:
      if (session && session->client) {
        for (size_t i = 0; i < session->client->wants_image.size(); ++i)
          if (session->client->wants_image[i])
            m->options.camera_images->Request(static_cast<int>(i), -1);
        delete session->client;
        session->client = nullptr;
        m->clients.fetch_sub(1);
      }
      return 0;
    case LWS_CALLBACK_RECEIVE: {
      Client* c = session ? session->client : nullptr;
      if (!c) return -1;
      if (lws_frame_is_binary(wsi)) {
        if (lws_is_final_fragment(wsi))
          m->QueueError(c, "expected a text message holding a JSON object {\"cmd\": ...}");
      } else if (c->in.size() + len > kMaxRequestBytes) {
        if (!c->close_after_out)
          m->QueueError(c, "a message over 65536 bytes: the connection is closed");
        c->close_after_out = true;
        c->in.clear();
      } else if (!c->close_after_out) {
        c->in.append(static_cast<const char*>(in), len);
        if (lws_is_final_fragment(wsi) && !lws_remaining_packet_payload(wsi)) {
          m->OnMessage(c, c->in);
          c->in.clear();
        }
      }
      lws_callback_on_writable(wsi);
      return 0;
    }
    case LWS_CALLBACK_SERVER_WRITEABLE:
      return session && session->client ? m->OnWritable(wsi, session->client) : -1;
    case LWS_CALLBACK_EVENT_WAIT_CANCELLED:
      // A new frame or status: every browser that may want it is asked.
      if (m->ctx) lws_callback_on_writable_all_protocol(m->ctx, &m->protocols[0]);
      return 0;
    default:
      return lws_callback_http_dummy(wsi, reason, user, in, len);
  }
}

}  // namespace

int ViewerSink::Impl::OnWritable(lws* wsi, Client* c) {
  std::string text;
  if (!c->hello_sent) {
    c->hello_sent = true;
    text = hello;
    text.back() = ',';  // the hello is a JSON object: one more field, as it is now
    text +=
        std::string("\"paused\":") + (options.paused && options.paused() ? "true" : "false") + "}";
  } else if (!c->out.empty()) {
    text = std::move(c->out.front());
    c->out.pop_front();
  } else if (c->close_after_out) {
    return -1;
  } else if (auto s = status.WaitNewer(&c->status_seq, 0)) {
    text = *s;
  } else if (c->wants_frame) {
    if (auto f = frames.WaitNewer(&c->frame_seq, 0)) {
      c->wants_frame = false;
      text = *f;
    }
  }
  for (size_t i = 0; text.empty() && i < c->wants_image.size(); ++i)
    if (c->wants_image[i])
      if (auto img = images[i]->WaitNewer(&c->image_seq[i], 0)) text = *img;
  if (text.empty()) return 0;
  if (!Write(wsi, text)) return -1;
  // More to send: asked again once this one is out (never, for a browser that does not read).
  lws_callback_on_writable(wsi);
  return 0;
}

void ViewerSink::Impl::OnMessage(Client* c, const std::string& data) {
  const nlohmann::json req = nlohmann::json::parse(data, nullptr, false);
  if (req.is_discarded() || !req.is_object() || !req.contains("cmd") || !req["cmd"].is_string()) {
    QueueError(c, "malformed request: expected a JSON object {\"cmd\": ...}");
    return;
  }
  const std::string cmd = req["cmd"].get<std::string>();
  if (cmd == "next") {
    // The page has drawn a frame: the newest one after it, as soon as there is one.
    c->wants_frame = true;
    return;
  }
  if (cmd == "image") {
    // A camera's grey image at a low rate, from now on (on) or no more.
    const int n = static_cast<int>(rig.cameras.size());
    if (!req.contains("camera") || !req["camera"].is_number_integer() ||
        req["camera"].get<int64_t>() < 0 || req["camera"].get<int64_t>() >= n ||
        (req.contains("on") && !req["on"].is_boolean())) {
      QueueError(c, "image: expected {\"cmd\": \"image\", \"camera\": 0.." + std::to_string(n - 1) +
                        ", \"on\": true or false}");
      return;
    }
    if (!options.camera_images) {
      QueueError(c, "image: this session has no camera images");
      return;
    }
    const int cam = req["camera"].get<int>();
    const bool on = req.value("on", true);
    if (c->wants_image.empty()) {
      c->wants_image.assign(rig.cameras.size(), false);
      c->image_seq.assign(rig.cameras.size(), 0);
    }
    if (c->wants_image[cam] == on) return;
    c->wants_image[cam] = on;
    c->image_seq[cam] = images[cam]->seq();  // the next one copied, not an old one
    options.camera_images->Request(cam, on ? 1 : -1);
    return;
  }
  if (!kPageRequests.count(cmd)) {
    QueueError(c, "unknown request '" + cmd +
                      "' (expected next, image, status, record-start, record-stop, pause, resume, "
                      "step)");
    return;
  }
  const std::string reply = answer(data);
  Queue(c, "{\"type\":\"reply\",\"cmd\":" +
               nlohmann::json(cmd).dump(-1, ' ', false, nlohmann::json::error_handler_t::replace) +
               ",\"reply\":" + reply + "}");
}

std::string ViewerSink::Impl::FrameMessage(const TrackedFrameSet& f) const {
  std::string out = "{\"type\":\"frame\",\"frame\":";
  out += FrameJson(*f.set, *f.markers, *f.hand, f.latency_us, json);
  // Per camera: its blobs, and every reconstructed point projected into it, with whether the
  // camera saw it and the point's marker-set index (-1: unlabelled).
  out += ",\"views\":[";
  for (size_t c = 0; c < rig.cameras.size(); ++c) {
    if (c) out += ",";
    const CameraResult* r =
        c < f.set->cameras.size() && f.set->cameras[c] ? &*f.set->cameras[c] : nullptr;
    if (!r) {
      out += "null";
      continue;
    }
    out += "{\"blobs\":[";
    bool first = true;
    for (const Observation& o : r->blobs) {
      out += first ? "" : ",";
      first = false;
      out += Fmt(o.x) + "," + Fmt(o.y) + "," + Fmt(o.area, "%.0f");
    }
    out += "],\"proj\":[";
    first = true;
    for (const MarkerPoint& p : f.markers->points) {
      Eigen::Vector2d uv;
      if (!rig.cameras[c].Project(p.position, &uv)) continue;
      int label = -1;
      for (size_t i = 0; i < labels.size(); ++i)
        if (labels[i] == p.label) label = static_cast<int>(i);
      out += first ? "" : ",";
      first = false;
      out += Fmt(uv.x()) + "," + Fmt(uv.y()) + "," + std::to_string(label) + "," +
             ((p.camera_mask >> c) & 1 ? "1" : "0");
    }
    out += "]}";
  }
  out += "]}";
  return out;
}

ViewerSink::ViewerSink(const ViewerOptions& options, const Rig& rig,
                       const std::string& marker_set_path, FrameJsonOptions json, Answer answer)
    : impl_(std::make_unique<Impl>(options)) {
  Impl& m = *impl_;
  m.rig = rig;
  m.json = json;
  m.answer = std::move(answer);
  const size_t colon = options.http.rfind(':');
  const std::string port = colon == std::string::npos ? "" : options.http.substr(colon + 1);
  if (colon == 0 || port.empty() || port.size() > 5 ||
      port.find_first_not_of("0123456789") != std::string::npos || std::stoi(port) > 65535)
    throw InputError("--http " + options.http +
                     ": expected HOST:PORT (for example 127.0.0.1:7780)");
  if (!IsLoopbackHttp(options.http) && options.token.empty())
    throw InputError("--http " + options.http + ": a viewer beyond loopback needs an access token");
  if (!std::ifstream(options.root + "/index.html"))
    throw InputError("the viewer's page is missing: no " + options.root + "/index.html");
  if (options.camera_images &&
      options.camera_images->cameras() != static_cast<int>(rig.cameras.size()))
    m.options.camera_images = nullptr;  // not this rig's cameras
  m.hello = HelloJson(rig, marker_set_path, json.model, options.replay, options.max_hz,
                      m.options.camera_images != nullptr);
  for (size_t i = 0; i < rig.cameras.size(); ++i)
    m.images.push_back(std::make_unique<LatestSlot>());
  if (!marker_set_path.empty())
    for (const auto& mk : MarkerSet::Load(marker_set_path).markers) m.labels.push_back(mk.label);

  const std::string host = options.http.substr(0, colon);
  m.iface = host.size() > 2 && host.front() == '[' ? host.substr(1, host.size() - 2) : host;
  m.protocols.push_back({"yubi.viewer", Callback, sizeof(Session), 4096, 0, nullptr, 0});
  m.protocols.push_back({nullptr, nullptr, 0, 0, 0, nullptr, 0});
  m.mount.mountpoint = "/";
  m.mount.mountpoint_len = 1;
  m.mount.origin = m.options.root.c_str();
  m.mount.def = "index.html";
  m.mount.origin_protocol = LWSMPRO_FILE;
  lws_set_log_level(0, nullptr);  // its errors become ours below
  lws_context_creation_info info{};
  info.port = std::stoi(port);
  info.iface = m.iface == "0.0.0.0" || m.iface.empty() ? nullptr : m.iface.c_str();
  info.protocols = m.protocols.data();
  info.mounts = &m.mount;
  info.user = &m;
  info.options = LWS_SERVER_OPTION_FAIL_UPON_UNABLE_TO_BIND | LWS_SERVER_OPTION_VALIDATE_UTF8;
  if (m.iface.find(':') == std::string::npos) info.options |= LWS_SERVER_OPTION_DISABLE_IPV6;
  m.ctx = lws_create_context(&info);
  if (!m.ctx)
    throw InputError("--http " + options.http +
                     ": cannot serve the viewer (the address is in use, or not this machine's)");
  m.thread = std::thread([&m] {
    while (!m.stop) lws_service(m.ctx, 0);
  });
  if (m.options.camera_images)
    m.encoder = std::thread([&m] {
      uint64_t seq = 0;
      while (!m.stop) {
        bool any = false;
        for (const auto& img : m.options.camera_images->Take(&seq, 200000000)) {
          std::string text = ImageMessage(*img);
          if (text.empty() || img->camera < 0 || img->camera >= static_cast<int>(m.images.size()))
            continue;
          m.images[static_cast<size_t>(img->camera)]->Put(
              std::make_shared<const std::string>(std::move(text)), MonotonicNs());
          any = true;
        }
        if (any) lws_cancel_service(m.ctx);
      }
    });
  m.url = "http://" + options.http + "/";
  if (!options.token.empty()) m.url += "?token=" + options.token;
}

ViewerSink::~ViewerSink() {
  Impl& m = *impl_;
  m.stop = true;
  if (m.encoder.joinable()) {
    m.options.camera_images->Wake();
    m.encoder.join();
  }
  lws_cancel_service(m.ctx);
  m.thread.join();
  lws_context_destroy(m.ctx);
}

void ViewerSink::Consume(const TrackedFrameSet& f) {
  Impl& m = *impl_;
  if (m.clients.load(std::memory_order_relaxed) == 0) return;
  const int64_t now = MonotonicNs();
  if (!m.frames.Due(now)) return;
  m.frames.Put(std::make_shared<const std::string>(m.FrameMessage(f)), now);
  lws_cancel_service(m.ctx);  // wakes the service thread (thread-safe), nothing more
}

void ViewerSink::Status(const std::string& status_json) {
  impl_->status.Put(
      std::make_shared<const std::string>("{\"type\":\"status\",\"status\":" + status_json + "}"),
      MonotonicNs());
  lws_cancel_service(impl_->ctx);
}

std::string ViewerSink::url() const { return impl_->url; }
int ViewerSink::clients() const { return impl_->clients.load(); }

}  // namespace yubi
