#include "server/node.h"

#include <time.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <future>
#include <mutex>
#include <nlohmann/json.hpp>
#include <set>
#include <zmq.hpp>

#include "server/control.h"
#include "server/node_wire.h"
#include "server/pipeline.h"
#include "server/recorder.h"
#include "server/sinks.h"
#include "util/error.h"

namespace yubi {
namespace {

// How long the session waits for a node's answer to a camera request: longer than the node waits
// for its camera's thread (2 s), shorter than `yubi ctl` waits for the session (10 s). (Recording
// requests: ControlHandler::kNodeRecordTimeoutMs.)
constexpr int kNodeControlTimeoutMs = 3000;

int64_t RealtimeNs() {
  timespec ts;
  clock_gettime(CLOCK_REALTIME, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1000000000LL + ts.tv_nsec;
}

constexpr int64_t kSecondNs = 1000000000LL;
// A node's clock offset that moves by more than this from one second to the next has jumped.
constexpr int64_t kClockJumpNs = 1000000;
// Frame-id sync: a node's clock further than this from the session's is reported (not used).
constexpr int64_t kClockReportNs = 10000000;
// A session that falls behind loses a node's oldest messages instead of queueing seconds of them:
// 64 messages (a quarter second at 240 Hz) wait in each of the node's and the session's socket,
// and the kernel's socket buffers hold 256 KiB more.
constexpr int kNodeHighWaterMark = 64;
constexpr int kNodeSocketBuffer = 256 * 1024;
constexpr int64_t kMaxMessageBytes = 1 << 22;  // a node message larger than this is refused

CameraState StateFromName(const std::string& s) {
  for (CameraState st : {CameraState::kClosed, CameraState::kOpen, CameraState::kConfigured,
                         CameraState::kStreaming, CameraState::kStopped, CameraState::kLost})
    if (s == CameraStateName(st)) return st;
  return CameraState::kLost;
}

}  // namespace

int64_t SharedSyntheticEpochNs() {
  const int64_t rt = RealtimeNs();
  const int64_t day = rt - rt % (86400 * kSecondNs);
  return MonotonicNs() - (rt - day);
}

int64_t SharedSyntheticWorldFrames(double fps) {
  return std::max<int64_t>(1, std::llround(60 * fps));
}

// ---------------------------------------------------------------------------------------------
// The node.

namespace {

// A node's control endpoint (its config's server.ctl): the session's requests for the node's
// cameras (camera-set, camera-start, camera-stop), a recording of the node's own cameras on this
// computer (record-start with video, record-stop), status and shutdown, in the control protocol
// of docs/protocol.md.
struct NodeControl : ControlHandler {
  NodeControl(std::string name, const Config& config, FrameSetSource* source,
              CapturePipelineOptions pipeline, int video_every, std::atomic<bool>* stop)
      : name_(std::move(name)),
        source_(source),
        stop_(stop),
        recorder([=](const std::string& dir, bool video) {
          LiveRecorderOptions ro;
          ro.video = video;
          ro.video_every = video_every;
          ro.markers = false;  // the node labels nothing
          ro.kind = "node";
          ro.config_path = config.path;
          ro.image_every = pipeline.image_every;
          ro.region_margin = pipeline.region_margin;
          ro.regions_margin_px = std::max(4, config.detection.margin);
          return std::make_unique<LiveRecorder>(dir, source->rig(), config.fps,
                                                config.marker_set_name, ro);
        }) {}

  // The node's last status (its loop's snapshot, about every status_interval_s): the source's
  // counters are the loop's to read.
  std::string Status() override {
    nlohmann::json j;
    {
      std::lock_guard<std::mutex> lock(status_mu_);
      j["node"] = name_;
      j["frames_sent"] = status_.frames_sent;
      j["cameras"] = nlohmann::json::array();
      for (const NodeCameraStatus& c : status_.cameras)
        j["cameras"].push_back({{"name", c.name},
                                {"state", c.state},
                                {"frames", c.frames},
                                {"fps", c.fps},
                                {"error", c.error}});
    }
    const auto rec = recorder.status();
    j["recording"] = rec ? nlohmann::json(rec->dir) : nlohmann::json(nullptr);
    return j.dump();
  }
  void SetStatus(const NodeStatus& s) {
    std::lock_guard<std::mutex> lock(status_mu_);
    status_ = s;
  }
  std::string RecordStart(const std::string& dir, bool video) override {
    return recorder.Start(dir, video);
  }
  std::optional<RecordingStatus> RecordStop() override { return recorder.Stop(); }
  void Shutdown() override { *stop_ = true; }
  CameraReply ControlCamera(const CameraRequest& request) override {
    CameraReply r = source_->ControlCamera(request);
    r.node = name_;
    return r;
  }
  bool recording() const { return recorder.status().has_value(); }

  std::string name_;
  FrameSetSource* source_;
  std::atomic<bool>* stop_;
  RecorderSink recorder;
  std::mutex status_mu_;
  NodeStatus status_;  // under status_mu_
};

}  // namespace

CameraNode::CameraNode(Config config, CameraNodeOptions options)
    : config_(std::move(config)), options_(std::move(options)) {}

CameraNode::~CameraNode() = default;

int CameraNode::Run() {
  if (!options_.pub.empty()) config_.server.pub = options_.pub;
  if (options_.name.empty()) options_.name = std::filesystem::path(config_.path).stem().string();
  if (!config_.nodes.empty())
    throw InputError(config_.path + ": nodes: a node's config lists its own cameras, not nodes");
  if (config_.cameras.empty()) throw InputError(config_.path + ": cameras: the node has none");
  const ServerConfig& server = config_.server;
  const bool curve = !server.curve_secret_key.empty();
  if (!IsLoopbackEndpoint(server.pub) && !curve)
    throw InputError(config_.path + ": server: publishing on " + server.pub +
                     " beyond loopback needs CURVE keys (server.curve_secret_key, and the "
                     "session's public key in server.curve_client_keys)");
  if (curve && server.curve_client_keys.empty())
    throw InputError(config_.path +
                     ": server: curve_client_keys is empty: no session could connect");

  zmq::context_t ctx(1);
  std::unique_ptr<ZapHandler> zap;
  if (curve) zap = std::make_unique<ZapHandler>(&ctx, server.curve_client_keys);
  zmq::socket_t pub(ctx, zmq::socket_type::pub);
  pub.set(zmq::sockopt::sndhwm, kNodeHighWaterMark);
  pub.set(zmq::sockopt::sndbuf, kNodeSocketBuffer);
  pub.set(zmq::sockopt::linger, 0);
  BindServerSocket(&pub, server, server.pub);

  FrameSetSourceOptions so;
  so.synthetic_epoch_ns = SharedSyntheticEpochNs();
  so.synthetic_world_frames = SharedSyntheticWorldFrames(config_.fps);
  const bool controlled = config_.server.ctl_given || !options_.ctl.empty();
  if (!options_.ctl.empty()) config_.server.ctl = options_.ctl;
  if (controlled) {
    if (config_.server.ctl == config_.server.pub)
      throw InputError(config_.path + ": server: the control endpoint must differ from pub (" +
                       config_.server.pub + ")");
    if (!IsLoopbackEndpoint(config_.server.ctl) && !curve)
      throw InputError(config_.path + ": server: control on " + config_.server.ctl +
                       " beyond loopback needs CURVE keys (server.curve_secret_key)");
    // The session may ask for a recording of the node's video: the cameras copy the images the
    // recorder's video keeps (none until then).
    so.pipeline.keep_images = true;
    so.pipeline.image_every = std::make_shared<std::atomic<int>>(0);
    so.pipeline.region_margin = std::make_shared<std::atomic<int>>(0);
  }
  std::unique_ptr<FrameSetSource> source = OpenFrameSetSource(config_, so);
  const auto failures = source->Start();
  for (const auto& f : failures) std::fprintf(stderr, "yubi node: camera failed: %s\n", f.c_str());
  if (static_cast<int>(failures.size()) == source->cameras()) {
    source->Stop();
    throw InputError("no camera could be started");
  }
  std::unique_ptr<NodeControl> handler;
  std::unique_ptr<ControlServer> control;
  if (controlled) {
    handler = std::make_unique<NodeControl>(options_.name, config_, source.get(), so.pipeline,
                                            options_.record_video_every, &stop_);
    try {
      control = std::make_unique<ControlServer>(
          &ctx, config_.server,
          [h = handler.get()](const std::string& r) { return AnswerControlRequest(r, h); });
    } catch (...) {
      source->Stop();
      throw;
    }
  }
  const Rig& rig = source->rig();
  const bool tty = !options_.quiet && isatty(STDERR_FILENO);
  std::vector<FrameSet> sets;
  NodeFrame msg;
  msg.node = options_.name;
  uint64_t sent = 0, bytes = 0;
  int64_t frames = 0;
  // The first status once the cameras run: a node is live from its first frames.
  int64_t next_status = MonotonicNs() + static_cast<int64_t>(server.status_interval_s * 1e9);
  const auto send = [&pub](const std::string& payload) {
    try {
      return pub.send(zmq::buffer(payload), zmq::send_flags::dontwait).has_value();
    } catch (const zmq::error_t&) {
      return false;  // interrupted (a signal): counted as not sent
    }
  };
  while (!stop_) {
    sets.clear();
    source->Poll(20000000, &sets);
    const bool recording = handler && handler->recording();
    for (FrameSet& set : sets) {
      // The node's monotonic clock to its (PTP-disciplined) wall clock.
      const int64_t to_clock = RealtimeNs() - MonotonicNs();
      msg.cameras.clear();
      for (size_t c = 0; c < set.cameras.size(); ++c) {
        if (!set.cameras[c]) continue;
        CameraResult& r = *set.cameras[c];
        NodeCameraFrame cf;
        cf.name = rig.cameras[c].name;
        cf.frame_id = r.frame_id;
        cf.device_timestamp_ns = r.device_timestamp_ns;
        cf.grab_clock_ns = r.arrival_ns + to_clock;
        // A recording on the node keeps the set (its observations too).
        if (recording)
          cf.blobs = r.blobs;
        else
          cf.blobs = std::move(r.blobs);
        msg.cameras.push_back(std::move(cf));
      }
      msg.seq = sent;
      msg.frame = set.frame;
      msg.node_latency_ns = MonotonicNs() - set.last_arrival_ns;
      msg.sent_clock_ns = RealtimeNs();
      const std::string payload = EncodeNodeFrame(msg);
      ++sent;  // a message the socket turns away is a gap the session sees
      if (send(payload)) bytes += payload.size();
      if (recording) {
        TrackedFrameSet t;
        t.set = &set;
        handler->recorder.Consume(t);
      }
      if (options_.frames > 0 && ++frames >= options_.frames) stop_ = true;
    }
    const int64_t now = MonotonicNs();
    if (now >= next_status) {
      next_status = now + static_cast<int64_t>(server.status_interval_s * 1e9);
      NodeStatus st;
      st.node = options_.name;
      st.frames_sent = sent;
      st.sent_clock_ns = RealtimeNs();
      int streaming = 0;
      for (const CameraStats& s : source->status().cameras) {
        st.cameras.push_back({s.name, CameraStateName(s.state), s.frames, s.dropped, s.incomplete,
                              s.timeouts, s.lost, s.fps, s.error});
        streaming += s.state == CameraState::kStreaming;
      }
      (void)send(EncodeNodeStatus(st));
      if (handler) handler->SetStatus(st);
      if (tty) {
        std::fprintf(stderr, "\rnode %s | cameras %d/%d | sets %llu | %.0f bytes/set | %s  ",
                     options_.name.c_str(), streaming, source->cameras(),
                     static_cast<unsigned long long>(sent),
                     sent ? static_cast<double>(bytes) / static_cast<double>(sent) : 0.0,
                     server.pub.c_str());
        std::fflush(stderr);
      }
    }
  }
  if (tty) std::fprintf(stderr, "\n");
  control.reset();  // no request reaches the cameras from here on
  if (handler) {
    try {
      (void)handler->recorder.Stop();  // finalises a recording in progress
    } catch (const std::exception& e) {
      std::fprintf(stderr, "yubi node: the recording could not be finished: %s\n", e.what());
    }
  }
  source->Stop();
  return 0;
}

// ---------------------------------------------------------------------------------------------
// The session's side.

namespace {

class NodeSource : public FrameSetSource {
 public:
  NodeSource(const Config& config, const FrameSetSourceOptions& options);
  std::vector<std::string> Start() override;
  void Stop() override;
  void Poll(int64_t timeout_ns, std::vector<FrameSet>* out) override;
  bool finished() const override { return false; }
  const Rig& rig() const override { return rig_; }
  double fps() const override { return fps_; }
  int cameras() const override { return static_cast<int>(rig_.cameras.size()); }
  SourceStatus status() const override;
  CameraReply ControlCamera(const CameraRequest& request) override;
  std::vector<std::pair<std::string, std::string>> AskNodes(
      const std::function<std::string(const std::string& node)>& make, int timeout_ms) override;

 private:
  struct Link {
    NodeConfig config;
    std::unique_ptr<zmq::socket_t> socket;
    SourceStatus::Node status;  // the counters status() shows (under mu_)
    int64_t last_message_ns = -1;
    bool have_seq = false;
    uint64_t next_seq = 0;
    // Clock: receive minus send, its minimum over each second.
    int64_t window_start_ns = -1;
    int64_t window_min_ns = INT64_MAX;
    bool have_offset = false;
    int64_t offset_ns = 0;
    std::vector<int64_t> latencies_ns;  // node latency, the last ones
    size_t latency_next = 0;
    int64_t fps_window_start_ns = -1;
    uint64_t fps_window_messages = 0;
    NodeStatus last;                 // the node's last status message
    std::set<std::string> reported;  // errors already written to stderr
  };
  void Receive(Link* link, const zmq::message_t& m, int64_t now);
  void OnFrame(Link* link, NodeFrame& f, int64_t now);
  void Error(Link* link, const std::string& what);
  void UpdateLiveness(int64_t now);
  // One control request to the node's control endpoint and its reply (an error reply when the
  // node has no control endpoint or does not answer within timeout_ms).
  std::string Ask(const Link& link, const std::string& request, int timeout_ms) const;

  Config config_;
  std::string public_key_;  // the session's CURVE public key (with CURVE)
  double fps_;
  Rig rig_;
  std::unique_ptr<FrameSetSource> local_;  // this computer's cameras, or null
  std::vector<int> local_to_rig_;          // [local camera] → rig camera
  std::map<std::string, int> camera_index_;
  std::vector<int> owner_;  // [rig camera] → link index, -1: none yet, -2: this computer's
  FrameSyncOptions sync_options_;
  FrameSync sync_;
  zmq::context_t ctx_{1};
  std::vector<Link> links_;
  std::vector<FrameSet> local_sets_;
  mutable std::mutex mu_;  // status counters of links_ and owner_, read by status()
};

Config LocalOnly(const Config& c) {
  Config local = c;
  local.nodes.clear();
  return local;
}

FrameSyncOptions NodeSyncOptions(const Config& c) {
  FrameSyncOptions o = c.sync_set ? c.sync : SyncOptionsFor(c);
  // Results from nodes carry the node's synchronised wall-clock time (or the camera's IEEE 1588
  // time) in device_timestamp_ns: the session's arrival time says nothing across computers.
  if (o.mode == FrameSyncOptions::Mode::kTimestamp) o.use_device_timestamps = true;
  return o;
}

NodeSource::NodeSource(const Config& config, const FrameSetSourceOptions& options)
    : config_(config),
      fps_(config.fps),
      sync_options_(NodeSyncOptions(config)),
      sync_(static_cast<int>(config.rig.cameras.size()), sync_options_) {
  // The config's cameras first, then the rig's others (the nodes').
  rig_.quality = config.rig.quality;
  for (const CameraConfig& cc : config.cameras) rig_.cameras.push_back(*config.rig.Get(cc.name));
  for (const PinholeCamera& cam : config.rig.cameras)
    if (std::none_of(config.cameras.begin(), config.cameras.end(),
                     [&](const CameraConfig& cc) { return cc.name == cam.name; }))
      rig_.cameras.push_back(cam);
  for (size_t i = 0; i < rig_.cameras.size(); ++i)
    camera_index_[rig_.cameras[i].name] = static_cast<int>(i);
  owner_.assign(rig_.cameras.size(), -1);
  if (!config.cameras.empty()) {
    FrameSetSourceOptions lo = options;
    lo.synthetic_epoch_ns = SharedSyntheticEpochNs();
    lo.synthetic_world_frames = SharedSyntheticWorldFrames(config.fps);
    local_ = OpenFrameSetSource(LocalOnly(config), lo);
    for (const PinholeCamera& cam : local_->rig().cameras) {
      local_to_rig_.push_back(camera_index_.at(cam.name));
      owner_[local_to_rig_.back()] = -2;
    }
  }
  const bool curve = !config.server.curve_secret_key.empty();
  std::string public_key;
  if (curve) {
    char pk[41];
    if (zmq_curve_public(pk, config.server.curve_secret_key.c_str()) != 0)
      throw InputError(config.path + ": server: curve_secret_key is not a Z85 CURVE key");
    public_key = pk;
  }
  public_key_ = public_key;
  links_.resize(config.nodes.size());
  for (size_t i = 0; i < config.nodes.size(); ++i) {
    Link& l = links_[i];
    l.config = config.nodes[i];
    l.status.name = l.config.name;
    l.status.endpoint = l.config.endpoint;
    l.socket = std::make_unique<zmq::socket_t>(ctx_, zmq::socket_type::sub);
    l.socket->set(zmq::sockopt::rcvhwm, kNodeHighWaterMark);
    l.socket->set(zmq::sockopt::rcvbuf, kNodeSocketBuffer);
    l.socket->set(zmq::sockopt::maxmsgsize, kMaxMessageBytes);
    l.socket->set(zmq::sockopt::linger, 0);
    l.socket->set(zmq::sockopt::reconnect_ivl, 100);
    l.socket->set(zmq::sockopt::reconnect_ivl_max, 1000);
    if (!l.config.curve_server_key.empty()) {
      l.socket->set(zmq::sockopt::curve_serverkey, l.config.curve_server_key);
      l.socket->set(zmq::sockopt::curve_publickey, public_key);
      l.socket->set(zmq::sockopt::curve_secretkey, config.server.curve_secret_key);
    }
    l.socket->set(zmq::sockopt::subscribe, "");
    try {
      l.socket->connect(l.config.endpoint);
    } catch (const zmq::error_t& e) {
      throw InputError(config.path + ": nodes: node '" + l.config.name + "': cannot connect to " +
                       l.config.endpoint + ": " + e.what());
    }
  }
}

std::vector<std::string> NodeSource::Start() {
  std::vector<std::string> failures;
  if (local_) {
    failures = local_->Start();
    // Only a session with no node and no camera left has nothing to run on.
    if (!links_.empty() && static_cast<int>(failures.size()) == local_->cameras())
      failures.pop_back();
  }
  return failures;
}

void NodeSource::Stop() {
  if (local_) local_->Stop();
}

std::string NodeSource::Ask(const Link& link, const std::string& request, int timeout_ms) const {
  const auto error = [&](const std::string& what) {
    return nlohmann::json{{"ok", false}, {"error", "node '" + link.config.name + "': " + what}}
        .dump();
  };
  if (link.config.control.empty())
    return error("no control endpoint (nodes[].control in the session's config)");
  try {
    // A REQ socket per request: one that timed out cannot be used again.
    zmq::socket_t req(const_cast<zmq::context_t&>(ctx_), zmq::socket_type::req);
    req.set(zmq::sockopt::linger, 0);
    req.set(zmq::sockopt::sndtimeo, timeout_ms);
    req.set(zmq::sockopt::rcvtimeo, timeout_ms);
    req.set(zmq::sockopt::maxmsgsize, kMaxMessageBytes);
    if (!link.config.curve_server_key.empty()) {
      req.set(zmq::sockopt::curve_serverkey, link.config.curve_server_key);
      req.set(zmq::sockopt::curve_publickey, public_key_);
      req.set(zmq::sockopt::curve_secretkey, config_.server.curve_secret_key);
    }
    req.connect(link.config.control);
    if (!req.send(zmq::buffer(request), zmq::send_flags::none))
      return error("its control endpoint " + link.config.control + " took no request");
    zmq::message_t reply;
    if (!req.recv(reply, zmq::recv_flags::none))
      return error("no answer from " + link.config.control + " within " +
                   std::to_string(timeout_ms) + " ms");
    return reply.to_string();
  } catch (const zmq::error_t& e) {
    return error(link.config.control + ": " + e.what());
  }
}

std::vector<std::pair<std::string, std::string>> NodeSource::AskNodes(
    const std::function<std::string(const std::string& node)>& make, int timeout_ms) {
  // Every node at once: an unreachable one costs its timeout once, not once per node.
  std::vector<std::pair<std::string, std::future<std::string>>> asked;
  for (const Link& l : links_)
    if (!l.config.control.empty())
      asked.emplace_back(l.config.name, std::async(std::launch::async,
                                                   [this, &l, timeout_ms, q = make(l.config.name)] {
                                                     return Ask(l, q, timeout_ms);
                                                   }));
  std::vector<std::pair<std::string, std::string>> replies;
  for (auto& [name, f] : asked) replies.emplace_back(name, f.get());
  return replies;
}

CameraReply NodeSource::ControlCamera(const CameraRequest& request) {
  CameraReply r;
  const auto it = camera_index_.find(request.camera);
  if (it == camera_index_.end()) {
    r.error = "no camera '" + request.camera + "' in the session's rig";
    return r;
  }
  int owner;
  {
    std::lock_guard<std::mutex> lock(mu_);
    owner = owner_[it->second];
  }
  if (owner == -2) return local_->ControlCamera(request);
  if (owner < 0) {
    r.error = "camera '" + request.camera + "': no node has sent it yet";
    return r;
  }
  const Link& link = links_[owner];
  r.node = link.config.name;
  nlohmann::json q = {{"cmd", CameraRequestCommand(request.action)}, {"camera", request.camera}};
  if (request.exposure_us > 0) q["exposure_us"] = request.exposure_us;
  if (request.gain_db >= 0) q["gain_db"] = request.gain_db;
  const std::string answer = Ask(link, q.dump(), kNodeControlTimeoutMs);
  try {
    const nlohmann::json a = nlohmann::json::parse(answer);
    r.ok = a.value("ok", false);
    r.error = a.value("error", std::string());
    r.state = a.value("state", std::string());
    r.exposure_us = a.value("exposure_us", 0.0);
    r.gain_db = a.value("gain_db", -1.0);
  } catch (const nlohmann::json::exception& e) {
    r.ok = false;
    r.error =
        "node '" + link.config.name + "' answered with what is not a control reply: " + e.what();
  }
  return r;
}

void NodeSource::Error(Link* link, const std::string& what) {
  const std::string msg =
      "node '" + link->config.name + "' (" + link->config.endpoint + "): " + what;
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++link->status.errors;
    link->status.last_error = msg;
  }
  // Each kind of fault is written once; the counts go on in status.
  if (link->reported.size() < 64 && link->reported.insert(what.substr(0, 40)).second)
    std::fprintf(stderr, "yubi serve: %s\n", msg.c_str());
}

void NodeSource::Receive(Link* link, const zmq::message_t& m, int64_t now) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    ++link->status.messages;
    link->status.bytes += m.size();
    if (!link->status.live && link->last_message_ns >= 0) {
      ++link->status.rejoins;
      std::fprintf(stderr, "yubi serve: node '%s' is back\n", link->config.name.c_str());
    }
    link->status.live = true;
  }
  link->last_message_ns = now;
  if (m.more()) {
    Error(link, "a message in several frames (not yubi.node)");
    return;
  }
  NodeMessage msg;
  std::string error;
  if (!DecodeNodeMessage(m.data(), m.size(), &msg, &error)) {
    Error(link, "message refused: " + error);
    return;
  }
  if (msg.kind == NodeMessage::Kind::kStatus) {
    std::lock_guard<std::mutex> lock(mu_);
    link->last = std::move(msg.status);
    return;
  }
  OnFrame(link, msg.frame, now);
}

void NodeSource::OnFrame(Link* link, NodeFrame& f, int64_t now) {
  const int self = static_cast<int>(link - links_.data());
  // Gaps in the sequence: messages the link or a full queue lost (a restarted node starts again).
  if (link->have_seq && f.seq > link->next_seq) {
    std::lock_guard<std::mutex> lock(mu_);
    link->status.lost_messages += f.seq - link->next_seq;
  }
  link->have_seq = true;
  link->next_seq = f.seq + 1;
  // Clock: receive minus send is the offset between the clocks plus the link's delay; its minimum
  // over a second is the offset plus the shortest delay.
  const int64_t offset = RealtimeNs() - f.sent_clock_ns;
  if (link->window_start_ns < 0) link->window_start_ns = now;
  link->window_min_ns = std::min(link->window_min_ns, offset);
  const int64_t limit = sync_options_.mode == FrameSyncOptions::Mode::kTimestamp
                            ? std::max<int64_t>(sync_options_.tolerance_ns, 1000000)
                            : kClockReportNs;
  if (now - link->window_start_ns >= kSecondNs) {
    std::lock_guard<std::mutex> lock(mu_);
    const double span_s = (now - link->window_start_ns) * 1e-9;
    if (link->have_offset) {
      const int64_t step = link->window_min_ns - link->offset_ns;
      if (std::llabs(step) > kClockJumpNs) {
        ++link->status.clock_jumps;
        std::fprintf(stderr, "yubi serve: node '%s': its clock jumped by %.3f ms\n",
                     link->config.name.c_str(), step * 1e-6);
      } else {
        const double ppm = step * 1e-3 / span_s;  // µs per second
        link->status.clock_drift_ppm = 0.8 * link->status.clock_drift_ppm + 0.2 * ppm;
      }
    }
    link->have_offset = true;
    link->offset_ns = link->window_min_ns;
    link->status.clock_offset_us = link->offset_ns * 1e-3;
    const bool ok = std::llabs(link->offset_ns) <= limit;
    if (link->status.clock_ok && !ok)
      std::fprintf(stderr,
                   "yubi serve: node '%s': its clock is %.3f ms from this one's (more than %.3f "
                   "ms)%s\n",
                   link->config.name.c_str(), link->offset_ns * 1e-6, limit * 1e-6,
                   sync_options_.mode == FrameSyncOptions::Mode::kTimestamp
                       ? ": its cameras are left out until it agrees"
                       : "");
    link->status.clock_ok = ok;
    link->window_start_ns = now;
    link->window_min_ns = INT64_MAX;
  }
  // Latency on the node and message rate.
  if (link->latencies_ns.size() < 256) {
    link->latencies_ns.push_back(f.node_latency_ns);
  } else {
    link->latencies_ns[link->latency_next++ % 256] = f.node_latency_ns;
  }
  if (link->fps_window_start_ns < 0) link->fps_window_start_ns = now;
  ++link->fps_window_messages;
  if (now - link->fps_window_start_ns >= kSecondNs) {
    std::vector<int64_t> v = link->latencies_ns;
    std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
    std::lock_guard<std::mutex> lock(mu_);
    link->status.fps = link->fps_window_messages * 1e9 / (now - link->fps_window_start_ns);
    link->status.node_latency_us = v[v.size() / 2] * 1e-3;
    link->fps_window_start_ns = now;
    link->fps_window_messages = 0;
  }
  const bool timestamps = sync_options_.mode == FrameSyncOptions::Mode::kTimestamp;
  for (NodeCameraFrame& c : f.cameras) {
    const auto it = camera_index_.find(c.name);
    if (it == camera_index_.end()) {
      Error(link, "camera '" + c.name + "' is not in the rig (" + config_.rig_path + ")");
      continue;
    }
    const int cam = it->second;
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (owner_[cam] == -1) {
        owner_[cam] = self;
        link->status.cameras.push_back(c.name);
      }
    }
    if (owner_[cam] != self) {
      Error(link, "camera '" + c.name + "' is " +
                      (owner_[cam] == -2 ? std::string("this computer's")
                                         : "node '" + links_[owner_[cam]].config.name + "''s") +
                      ": its frames from this node are left out");
      continue;
    }
    if (timestamps && !link->status.clock_ok) {
      std::lock_guard<std::mutex> lock(mu_);
      ++link->status.clock_rejected;
      continue;
    }
    CameraResult r;
    r.camera = cam;
    r.frame_id = c.frame_id;
    r.device_timestamp_ns =
        timestamps && !(config_.sync.use_device_timestamps && c.device_timestamp_ns >= 0)
            ? c.grab_clock_ns
            : c.device_timestamp_ns;
    r.arrival_ns = now;  // latency is measured from the node message's arrival
    r.processed_ns = now;
    r.blobs = std::move(c.blobs);
    sync_.Add(std::move(r), now);
  }
}

void NodeSource::UpdateLiveness(int64_t now) {
  std::lock_guard<std::mutex> lock(mu_);
  for (Link& l : links_) {
    const bool live =
        l.last_message_ns >= 0 && now - l.last_message_ns <= sync_options_.absent_after_ns;
    if (l.status.live && !live)
      std::fprintf(stderr, "yubi serve: node '%s' (%s) is silent: the others go on\n",
                   l.config.name.c_str(), l.config.endpoint.c_str());
    l.status.live = live;
    l.status.silent_s = l.last_message_ns < 0 ? -1 : (now - l.last_message_ns) * 1e-9;
  }
}

void NodeSource::Poll(int64_t timeout_ns, std::vector<FrameSet>* out) {
  const int64_t deadline = MonotonicNs() + timeout_ns;
  std::vector<zmq::pollitem_t> items;
  for (Link& l : links_) items.push_back({l.socket->handle(), 0, ZMQ_POLLIN, 0});
  while (true) {
    int64_t now = MonotonicNs();
    // Short waits: the sync's deadlines are met within a couple of milliseconds.
    const int64_t wait_ms = local_ ? 0 : std::clamp<int64_t>((deadline - now) / 1000000, 0, 2);
    try {
      if (!items.empty()) zmq::poll(items.data(), items.size(), std::chrono::milliseconds(wait_ms));
      now = MonotonicNs();
      for (size_t i = 0; i < links_.size(); ++i) {
        if (!(items[i].revents & ZMQ_POLLIN)) continue;
        zmq::message_t m;
        // Everything waiting, but not without end (a flood): the sync gets its turn.
        for (int k = 0; k < 256 && links_[i].socket->recv(m, zmq::recv_flags::dontwait); ++k) {
          Receive(&links_[i], m, now);
          while (m.more() && links_[i].socket->recv(m, zmq::recv_flags::dontwait)) {
          }
        }
      }
    } catch (const zmq::error_t& e) {
      if (e.num() != EINTR) throw;
      return;  // a signal: the service is asked to stop
    }
    if (local_) {
      local_sets_.clear();
      local_->Poll(1000000, &local_sets_);
      now = MonotonicNs();
      for (FrameSet& s : local_sets_)
        for (size_t c = 0; c < s.cameras.size(); ++c) {
          if (!s.cameras[c]) continue;
          CameraResult r = std::move(*s.cameras[c]);
          r.camera = local_to_rig_[c];
          if (sync_options_.mode == FrameSyncOptions::Mode::kTimestamp &&
              !(config_.sync.use_device_timestamps && r.device_timestamp_ns >= 0))
            r.device_timestamp_ns = r.arrival_ns + (RealtimeNs() - MonotonicNs());
          sync_.Add(std::move(r), now);
        }
    }
    UpdateLiveness(now);
    sync_.Collect(now, out);
    if (!out->empty() || now >= deadline) return;
  }
}

SourceStatus NodeSource::status() const {
  SourceStatus s;
  s.cameras.resize(rig_.cameras.size());
  s.detection.resize(rig_.cameras.size());
  s.camera_node.resize(rig_.cameras.size());
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    s.cameras[c].name = rig_.cameras[c].name;
    s.cameras[c].error = "no node has sent it";
  }
  if (local_) {
    const SourceStatus ls = local_->status();
    for (size_t i = 0; i < local_to_rig_.size() && i < ls.cameras.size(); ++i) {
      s.cameras[local_to_rig_[i]] = ls.cameras[i];
      if (i < ls.detection.size()) s.detection[local_to_rig_[i]] = ls.detection[i];
    }
    s.dropped_sets = ls.dropped_sets;
  }
  std::lock_guard<std::mutex> lock(mu_);
  for (size_t c = 0; c < rig_.cameras.size(); ++c) {
    if (owner_[c] < 0) continue;
    const Link& l = links_[owner_[c]];
    s.camera_node[c] = l.config.name;
    CameraStats& cs = s.cameras[c];
    cs.error.clear();
    for (const NodeCameraStatus& n : l.last.cameras) {
      if (n.name != cs.name) continue;
      cs.state = StateFromName(n.state);
      cs.frames = n.frames;
      cs.dropped = n.dropped;
      cs.incomplete = n.incomplete;
      cs.timeouts = n.timeouts;
      cs.lost = n.lost;
      cs.fps = n.fps;
      cs.error = n.error;
    }
    if (!l.status.live) {
      cs.state = CameraState::kLost;
      cs.fps = 0;
      cs.error = "node '" + l.config.name + "' is silent";
    }
  }
  for (const Link& l : links_) s.nodes.push_back(l.status);
  s.incomplete_sets = sync_.incomplete_sets();
  s.late = sync_.late_total();
  return s;
}

}  // namespace

std::unique_ptr<FrameSetSource> OpenNodeSource(const Config& config,
                                               const FrameSetSourceOptions& options) {
  return std::make_unique<NodeSource>(config, options);
}

}  // namespace yubi
