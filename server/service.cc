#include "server/service.h"

#include <unistd.h>

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <mutex>
#include <nlohmann/json.hpp>
#include <thread>
#include <zmq.hpp>

#include "model/features.h"
#include "model/joints.h"
#include "model/model.h"
#include "server/pipeline.h"
#include "server/recorder.h"
#include "tracking/frame_tracker.h"
#include "tracking/marker_set.h"

namespace yubi {
namespace {

constexpr size_t kMaxControlBytes = 64 * 1024;
constexpr int kPubHighWaterMark = 256;  // messages per subscriber before PUB drops for it

// Serialises a reply or a stream message. Text that came from outside (a request's bytes quoted in
// an error, a camera name from a config) may not be valid UTF-8: it is replaced, never thrown on.
std::string Dump(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::string Fmt(double v) {
  char buf[32];
  std::snprintf(buf, sizeof(buf), "%.3f", v);
  return buf;
}

// The last latencies, for percentiles.
class LatencyWindow {
 public:
  void Add(int64_t us) {
    std::lock_guard<std::mutex> lock(mu_);
    if (v_.size() < 4096) {
      v_.push_back(us);
    } else {
      v_[next_++ % v_.size()] = us;
    }
  }
  // p50, p99, max
  std::array<int64_t, 3> Percentiles() const {
    std::vector<int64_t> v;
    {
      std::lock_guard<std::mutex> lock(mu_);
      v = v_;
    }
    if (v.empty()) return {0, 0, 0};
    std::sort(v.begin(), v.end());
    return {v[v.size() / 2], v[std::min(v.size() - 1, v.size() * 99 / 100)], v.back()};
  }

 private:
  mutable std::mutex mu_;
  std::vector<int64_t> v_;
  size_t next_ = 0;
};

std::string BindError(const std::string& endpoint, const zmq::error_t& e) {
  std::string msg = endpoint + ": cannot bind: " + e.what();
  if (e.num() == EADDRINUSE) msg += " (is another yubi serve running on it?)";
  return msg;
}

}  // namespace

struct Service::Impl {
  Config config;
  ServiceOptions options;
  std::atomic<bool> stop{false};

  zmq::context_t ctx{1};
  std::unique_ptr<zmq::socket_t> pub;
  std::thread control_thread, zap_thread;
  std::atomic<bool> control_stop{false};
  bool curve = false;

  // Shared with the control thread.
  std::mutex mu;
  std::unique_ptr<LiveRecorder> recorder;
  // Which frames' images the cameras copy for a recording's video (the recorder sets it).
  std::shared_ptr<std::atomic<int>> image_every = std::make_shared<std::atomic<int>>(0);
  // The margin of the marker regions the cameras extract for a recording (0: none).
  std::shared_ptr<std::atomic<int>> region_margin = std::make_shared<std::atomic<int>>(0);
  std::string status_json = "{}";
  LatencyWindow latency;
  std::atomic<int64_t> published{0};

  std::shared_ptr<const RecordingReader> source;
  mutable std::mutex pipeline_mu;  // guards the pointer (not the pipeline) for stats()
  std::unique_ptr<CapturePipeline> pipeline;
  std::unique_ptr<FrameTracker> tracker;
  std::unique_ptr<RegressionModel> model;
  FeatureOptions features;
  HandJoints hand;  // this frame's joints, measured or model-filled
  Rig rig;

  void Setup();
  void ControlLoop(zmq::socket_t* rep);
  void ZapLoop(zmq::socket_t* zap);
  std::string HandleControl(const std::string& request);
  std::string AnswerControl(const std::string& request);
  std::unique_ptr<LiveRecorder> MakeRecorder(const std::string& dir, bool video);
  std::string StatusJson();
  std::string FrameJson(const FrameSet& set, const MarkerFrame& markers, const HandJoints& hand,
                        int64_t latency_us);
  void LoadModel();
  void MainLoop();
};

void Service::Impl::Setup() {
  if (!options.pub.empty()) config.server.pub = options.pub;
  if (!options.ctl.empty()) config.server.ctl = options.ctl;
  if (config.server.pub == config.server.ctl)
    throw InputError("the stream and control endpoints must differ (" + config.server.pub + ")");
  curve = !config.server.curve_secret_key.empty();
  if (NeedsCurve(config.server) && !curve)
    throw InputError(config.path + ": server: binding " + config.server.pub + " / " +
                     config.server.ctl +
                     " beyond loopback needs CURVE keys (server.curve_secret_key and "
                     "server.curve_client_keys)");
  if (curve && config.server.curve_client_keys.empty())
    throw InputError(config.path + ": server: curve_client_keys is empty: no client could connect");

  CameraSources sources;
  if (!options.source.empty()) {
    RecordingReader::Options ro;
    ro.allow_incomplete = options.source_allow_incomplete;
    source = std::make_shared<const RecordingReader>(RecordingReader::Open(options.source, ro));
    if (!source->info().rig)
      throw InputError(options.source + "/session.yaml: the recording has no rig to replay it with");
    // The recording's cameras and rig replace the config's.
    config.rig = *source->info().rig;
    config.cameras.clear();
    for (const auto& c : source->info().cameras) {
      CameraConfig cc;
      cc.name = c.name;
      cc.backend = "playback";
      config.cameras.push_back(cc);
    }
    config.fps = source->info().fps;
    config.sync_set = false;
    sources.recording = source;
    sources.playback_paced = options.source_paced;
    // A video that lacks frames (decimated, cut by a crash) cannot replay them: the marker regions
    // (detected again) or the observations can.
    const bool video_short = !source->video_complete();
    sources.playback_from_regions =
        !options.source_from_blobs &&
        (options.source_from_regions || (video_short && source->has_regions()));
    sources.playback_from_blobs =
        !sources.playback_from_regions &&
        (options.source_from_blobs || (source->has_blobs() && video_short));
  } else {
    bool any_synthetic = false;
    for (const auto& c : config.cameras) any_synthetic = any_synthetic || c.backend == "synthetic";
    if (any_synthetic) {
      auto world = std::make_shared<SyntheticWorld>(config.CameraRig(), config.synthetic, config.fps);
      sources.world = world;
      sources.synthetic_paced = config.synthetic_paced;
      sources.synthetic_prerender = config.synthetic_prerender;

    }
  }
  rig = config.CameraRig();
  CapturePipelineOptions po;
  po.keep_images = options.record_video;
  po.image_every = image_every;
  po.region_margin = region_margin;
  if (options.max_lag_ns >= 0) po.max_lag_ns = options.max_lag_ns;
  {
    auto p = std::make_unique<CapturePipeline>(config, sources, po);
    std::lock_guard<std::mutex> lock(pipeline_mu);
    pipeline = std::move(p);
  }
  FrameTrackerOptions ft;
  ft.reconstruction = config.reconstruction;
  ft.marker_set_path = config.marker_set_path;
  tracker = std::make_unique<FrameTracker>(rig, ft);
  LoadModel();

  // Sockets: ZAP first (libzmq asks it about every CURVE connection), then PUB and REP.
  if (curve) {
    auto zap = std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::rep);
    zap->bind("inproc://zeromq.zap.01");
    zap->set(zmq::sockopt::rcvtimeo, 200);
    zap_thread = std::thread([this, z = zap.release()] {
      ZapLoop(z);
      delete z;
    });
  }
  pub = std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::pub);
  pub->set(zmq::sockopt::sndhwm, kPubHighWaterMark);
  pub->set(zmq::sockopt::linger, 0);
  if (curve) {
    pub->set(zmq::sockopt::curve_server, 1);
    pub->set(zmq::sockopt::curve_secretkey, config.server.curve_secret_key);
    pub->set(zmq::sockopt::zap_domain, "yubi");
  }
  try {
    pub->bind(config.server.pub);
  } catch (const zmq::error_t& e) {
    throw InputError(BindError(config.server.pub, e));
  }
  auto rep = std::make_unique<zmq::socket_t>(ctx, zmq::socket_type::rep);
  rep->set(zmq::sockopt::maxmsgsize, static_cast<int64_t>(kMaxControlBytes));
  rep->set(zmq::sockopt::rcvtimeo, 100);
  rep->set(zmq::sockopt::linger, 0);
  if (curve) {
    rep->set(zmq::sockopt::curve_server, 1);
    rep->set(zmq::sockopt::curve_secretkey, config.server.curve_secret_key);
    rep->set(zmq::sockopt::zap_domain, "yubi");
  }
  try {
    rep->bind(config.server.ctl);
  } catch (const zmq::error_t& e) {
    throw InputError(BindError(config.server.ctl, e));
  }
  control_thread = std::thread([this, r = rep.release()] {
    ControlLoop(r);
    delete r;
  });
}

void Service::Impl::ZapLoop(zmq::socket_t* zap) {
  // ZAP (RFC 27): version, request id, domain, address, identity, mechanism, credentials.
  std::vector<std::string> allowed;
  for (const auto& k : config.server.curve_client_keys) {
    uint8_t raw[32];
    if (zmq_z85_decode(raw, k.c_str()) != nullptr) allowed.emplace_back(reinterpret_cast<char*>(raw), 32);
  }
  while (!control_stop) {
    std::vector<zmq::message_t> parts;
    zmq::message_t m;
    if (!zap->recv(m)) continue;
    parts.push_back(std::move(m));
    while (parts.back().more()) {
      zmq::message_t next;
      if (!zap->recv(next)) break;
      parts.push_back(std::move(next));
    }
    const std::string version = parts.size() > 0 ? parts[0].to_string() : "";
    const std::string id = parts.size() > 1 ? parts[1].to_string() : "";
    const std::string mechanism = parts.size() > 5 ? parts[5].to_string() : "";
    bool ok = false;
    if (mechanism == "CURVE" && parts.size() > 6 && parts[6].size() == 32) {
      const std::string key = parts[6].to_string();
      ok = std::find(allowed.begin(), allowed.end(), key) != allowed.end();
    }
    zap->send(zmq::buffer(std::string("1.0")), zmq::send_flags::sndmore);
    zap->send(zmq::buffer(id), zmq::send_flags::sndmore);
    zap->send(zmq::buffer(std::string(ok ? "200" : "400")), zmq::send_flags::sndmore);
    zap->send(zmq::buffer(std::string(ok ? "OK" : "unknown client key")), zmq::send_flags::sndmore);
    zap->send(zmq::buffer(std::string(ok ? "client" : "")), zmq::send_flags::sndmore);
    zap->send(zmq::buffer(std::string()), zmq::send_flags::none);
    (void)version;
  }
}

std::string Service::Impl::HandleControl(const std::string& request) {
  using nlohmann::json;
  auto error = [](const std::string& e) { return Dump(json{{"ok", false}, {"error", e}}); };
  json req;
  try {
    req = json::parse(request);
  } catch (const json::exception& e) {
    return error(std::string("malformed request (not JSON): ") + e.what());
  }
  if (!req.is_object() || !req.contains("cmd") || !req["cmd"].is_string())
    return error("malformed request: expected {\"cmd\": \"...\"}");
  const std::string cmd = req["cmd"];
  if (cmd == "status") {
    std::lock_guard<std::mutex> lock(mu);
    json s = json::parse(status_json);
    s["ok"] = true;
    return Dump(s);
  }
  if (cmd == "record-start") {
    if (!req.contains("dir") || !req["dir"].is_string() || req["dir"].get<std::string>().empty())
      return error("record-start needs \"dir\": the folder to record into");
    const bool video = req.value("video", false);
    if (video && !options.record_video)
      return error("video recording needs the service started with --record-video");
    {
      std::lock_guard<std::mutex> lock(mu);
      if (recorder) return error("already recording into " + recorder->dir());
    }
    // Made outside the lock the frame loop takes for every set: opening the files takes a while.
    std::unique_ptr<LiveRecorder> r;
    try {
      r = MakeRecorder(req["dir"].get<std::string>(), video);
    } catch (const std::exception& e) {
      return error(e.what());
    }
    const std::string dir = r->dir();
    std::lock_guard<std::mutex> lock(mu);
    if (recorder) return error("already recording into " + recorder->dir());
    recorder = std::move(r);
    return Dump(json{{"ok", true}, {"dir", dir}, {"video", video}});
  }
  if (cmd == "record-stop") {
    std::unique_ptr<LiveRecorder> r;
    {
      std::lock_guard<std::mutex> lock(mu);
      r = std::move(recorder);
    }
    if (!r) return error("not recording");
    try {
      r->Finish();
    } catch (const std::exception& e) {
      return error(std::string("recording could not be finished: ") + e.what());
    }
    // Counted from what was written: the same numbers as the files.
    const RecordingSummary s = r->summary();
    json cams = json::object();
    int64_t skipped = 0;
    for (const auto& c : s.cameras) {
      cams[c.name] = {{"ok", c.ok}, {"dropped", c.dropped}, {"video", c.video}, {"skipped", c.skipped}};
      skipped += c.skipped;
    }
    return Dump(json{{"ok", true},
                     {"dir", r->dir()},
                     {"frames", s.sets},
                     {"dropped_sets", s.dropped_sets},
                     {"video_every", s.video_every},
                     {"video_hz", s.video_hz},
                     {"video_budget", s.video_budget},
                     {"skipped_images", skipped},
                     {"dropped_images", skipped},  // the name of schema 1's field: kept for clients
                     {"cameras", cams}});
  }
  if (cmd == "shutdown") {
    stop = true;
    return Dump(json{{"ok", true}});
  }
  return error("unknown command '" + cmd + "' (expected status, record-start, record-stop, shutdown)");
}

std::unique_ptr<LiveRecorder> Service::Impl::MakeRecorder(const std::string& dir, bool video) {
  LiveRecorderOptions ro;
  ro.video = video;
  ro.codec = options.record_raw ? VideoCodec::kRaw : VideoCodec::kFfv1;
  ro.video_every = options.record_video_every;
  ro.config_path = config.path;
  ro.image_every = image_every;
  ro.region_margin = region_margin;
  ro.regions_margin_px = std::max(4, config.detection.margin);
  return std::make_unique<LiveRecorder>(dir, rig, config.fps, config.marker_set_name, ro);
}

void Service::Impl::ControlLoop(zmq::socket_t* rep) {
  while (!control_stop) {
    zmq::message_t req;
    zmq::recv_result_t got;
    try {
      got = rep->recv(req);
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
      if (!rep->recv(rest)) break;
      req = std::move(rest);
    }
    std::string reply;
    if (multipart) {
      reply = Dump({{"ok", false}, {"error", "malformed request: one frame expected"}});
    } else {
      reply = AnswerControl(text);
    }
    try {
      rep->send(zmq::buffer(reply), zmq::send_flags::none);
    } catch (const zmq::error_t&) {
    }
  }
}

std::string Service::Impl::StatusJson() {
  using nlohmann::json;
  json cams = json::object();
  int streaming = 0;
  const auto detection = pipeline->detection();
  size_t index = 0;
  for (const CameraStats& s : pipeline->stats()) {
    const CapturePipeline::DetectionTotals& d = detection.at(index++);
    streaming += s.state == CameraState::kStreaming;
    cams[s.name] = {{"state", CameraStateName(s.state)},
                    {"fps", std::round(s.fps * 10) / 10},
                    {"frames", s.frames},
                    {"dropped", s.dropped},
                    {"incomplete", s.incomplete},
                    {"lost", s.lost},
                    {"wrong_size", s.wrong_size},
                    {"shed", s.shed},
                    {"error", s.error},
                    {"detection",
                     {{"threshold", d.threshold},
                      {"background", std::round(double(d.background) * 10) / 10},
                      {"noise", std::round(double(d.noise) * 100) / 100},
                      {"rejected",
                       {{"area", d.rejected_area},
                        {"shape", d.rejected_shape},
                        {"contrast", d.rejected_contrast},
                        {"mask", d.rejected_mask},
                        {"over_max", d.dropped_over_max}}},
                      {"run_limit_frames", d.run_limit_frames}}}};
  }
  const auto p = latency.Percentiles();
  json j = {{"schema", "yubi.status/1"},
            {"cameras", cams},
            {"cameras_streaming", streaming},
            {"pipeline",
             {{"frames", published.load()},
              {"incomplete_sets", pipeline->sync().incomplete_sets()},
              {"dropped_sets", pipeline->dropped_sets()},
              {"late", pipeline->sync().late_total()},
              {"latency_us", {{"p50", p[0]}, {"p99", p[1]}, {"max", p[2]}}}}},
            {"endpoints", {{"pub", config.server.pub}, {"ctl", config.server.ctl}}}};
  if (recorder) {
    const RecordingSummary rs = recorder->summary();
    int64_t video = 0, skipped = 0, regions = 0;
    for (const auto& c : rs.cameras) {
      video += c.video;
      skipped += c.skipped;
      regions += c.regions;
    }
    j["recording"] = {{"dir", recorder->dir()},       {"frames", rs.sets},
                      {"video_every", rs.video_every}, {"video_frames", video},
                      {"skipped_images", skipped},     {"dropped_sets", rs.dropped_sets},
                      {"region_frames", regions}};
    if (const std::string e = recorder->error(); !e.empty()) j["recording"]["error"] = e;
  }
  return Dump(j);
}

void Service::Impl::LoadModel() {
  if (config.model_path.empty()) return;
  model = std::make_unique<RegressionModel>(RegressionModel::Load(config.model_path));
  features.frame = model->frame;
  features.angles = model->angle_convention;
  if (model->frame == ModelFrame::kWorld) {
    std::fprintf(stderr,
                 "yubi serve: warning: %s is a world-frame model: its coefficients belong to the "
                 "frame and subject it was fitted in (the paper's table 1: the paper's lab), not "
                 "to this rig's world; fit the subject's own (yubi calibrate subject)\n",
                 config.model_path.c_str());
  }
  if (config.marker_set_path.empty()) return;
  // The model must find its markers among the session's labels.
  const MarkerSet set = MarkerSet::Load(config.marker_set_path);
  std::bitset<kNumJoints> labels;
  for (int j = 0; j < kNumJoints; ++j) labels.set(j, set.Find(JointLabel(j)) >= 0);
  const std::bitset<kNumJoints> frame_missing = FrameMarkers(model->frame) & ~labels;
  if (frame_missing.any())
    throw InputError(config.model_path + ": the model's " + ModelFrameName(model->frame) +
                     " frame is defined by " + MarkerList(FrameMarkers(model->frame)) +
                     ", but the session's marker set '" + set.name + "' (" +
                     config.marker_set_path + ") has no " + MarkerList(frame_missing));
  const std::bitset<kNumJoints> missing = model->minimal_markers() & ~labels;
  if (missing.any())
    throw InputError(config.model_path + ": the model's inputs need " +
                     MarkerList(model->minimal_markers()) + ", but the session's marker set '" +
                     set.name + "' (" + config.marker_set_path + ") has no " +
                     MarkerList(missing));
  if ((model->input_markers() & ~labels).any())
    std::fprintf(stderr,
                 "yubi serve: marker set '%s' has no %s: the joints come from the model's "
                 "positions-only fallback every frame\n",
                 set.name.c_str(), MarkerList(model->input_markers() & ~labels).c_str());
}

std::string Service::Impl::FrameJson(const FrameSet& set, const MarkerFrame& m,
                                     const HandJoints& hand, int64_t latency_us) {
  // Built by hand: this runs for every frame set, and an allocation-light writer keeps latency low.
  std::string out;
  out.reserve(2048);
  out += "{\"schema\":\"yubi.frame/2\",\"frame\":" + std::to_string(set.frame) +
         ",\"timestamp_ns\":" + std::to_string(set.timestamp_ns) +
         ",\"latency_us\":" + std::to_string(latency_us) +
         ",\"cameras\":{\"expected\":" + std::to_string(set.cameras.size()) +
         ",\"present\":" + std::to_string(set.present) + "}" +
         ",\"dropped_sets\":" + std::to_string(set.dropped_sets);
  auto num = [&](double v) { out += std::isfinite(v) ? Fmt(v) : std::string("null"); };
  auto vec = [&](const Eigen::Vector3d& p) {
    out += "[" + Fmt(p.x()) + "," + Fmt(p.y()) + "," + Fmt(p.z()) + "]";
  };
  auto residual = [&](const MarkerPoint& p) {
    out += ",\"residual_mm\":";
    num(p.residual_mm);
    out += ",\"cameras\":" + std::to_string(p.cameras);
  };
  auto source = [&](PointSource s) {
    out += std::string(",\"source\":\"") + PointSourceName(s) + "\"";
  };
  out += ",\"markers\":[";
  bool first = true;
  for (const MarkerPoint& p : m.points) {
    if (p.label == "unlabeled") continue;
    out += first ? "" : ",";
    first = false;
    out += "{\"label\":\"" + p.label + "\",\"pos\":";
    vec(p.position);
    residual(p);
    if (p.filled) out += ",\"filled\":true";
    source(p.filled && p.source == PointSource::kMeasured ? PointSource::kPredicted : p.source);
    out += "}";
  }
  out += "],\"unlabeled\":[";
  first = true;
  for (const MarkerPoint& p : m.points) {
    if (p.label != "unlabeled") continue;
    out += first ? "" : ",";
    first = false;
    out += "{\"pos\":";
    vec(p.position);
    residual(p);
    out += "}";
  }
  out += "]";
  // Fingertips and their angles from the measured markers only.
  const LabelledMarkers& lm = hand.markers;
  auto measured = [&](int j) { return lm.Has(j) && hand.source[j] == PointSource::kMeasured; };
  out += ",\"fingertips\":{";
  first = true;
  for (const auto& [tip, base] : {std::pair<int, int>{0, 1}, std::pair<int, int>{8, 7}}) {
    if (!measured(tip)) continue;
    out += first ? "" : ",";
    first = false;
    out += std::string("\"") + JointLabel(tip) + "\":{\"pos\":";
    vec(lm.pos[tip]);
    if (measured(base)) {
      out += ",\"angles_deg\":";
      vec(PlaneAngles(lm.pos[tip] - lm.pos[base], features.angles));
    }
    out += "}";
  }
  // Every joint the model estimates: measured where the cameras saw it, else the model's estimate.
  const JointEstimate& est = hand.estimate;
  out += "},\"joints\":[";
  first = true;
  for (int k = 0; k < kNumOutputJoints; ++k) {
    const int j = kOutputJoints[k] - 1;
    if (!lm.Has(j)) continue;
    out += first ? "" : ",";
    first = false;
    out += std::string("{\"label\":\"") + JointLabel(j) + "\",\"pos\":";
    vec(lm.pos[j]);
    source(hand.source[j]);
    if (est.ok) {
      out += ",\"model_pos\":";
      vec(est.joints[k]);
      if (std::isfinite(hand.error_mm[k])) {
        out += ",\"model_error_mm\":";
        num(hand.error_mm[k]);
      }
    }
    out += "}";
  }
  out += "]";
  if (model && !est.ok) out += std::string(",\"joints_missing\":\"") + est.reason + "\"";
  out += ",\"flexion_deg\":{";
  for (int i = 0; i < kNumFlexions; ++i) {
    out += i ? ",\"" : "\"";
    out += FlexionName(i);
    out += "\":";
    num(hand.flexion_deg[i]);
  }
  out += "}";
  if (model) {
    out += ",\"model\":{\"ok\":";
    out += est.ok ? "true" : "false";
    out += ",\"fallback\":";
    out += est.fallback ? "true" : "false";
    out += ",\"filled\":" + std::to_string(hand.filled) + ",\"rms_error_mm\":";
    num(hand.rms_error_mm);
    out += "}";
  }
  out += "}";
  return out;
}

void Service::Impl::MainLoop() {
  std::vector<FrameSet> sets;
  std::vector<const std::vector<Observation>*> ptrs(rig.cameras.size());
  MarkerFrame markers;
  int64_t next_status = MonotonicNs();
  int64_t next_line = next_status;
  const bool tty = options.status_line && isatty(STDERR_FILENO);
  int64_t window_start = MonotonicNs(), window_frames = 0;
  double fps = 0;
  size_t last_markers = 0;
  while (!stop) {
    sets.clear();
    pipeline->Poll(20000000, &sets);
    for (FrameSet& set : sets) {
      for (size_t c = 0; c < ptrs.size(); ++c) ptrs[c] = set.cameras[c] ? &set.cameras[c]->blobs : nullptr;
      tracker->Process(set.frame, set.timestamp_ns, ptrs, &markers);
      // The model fills hidden joint markers, so the stream and a recording both carry them.
      EstimateHandJoints(model.get(), &markers, &hand);
      const int64_t latency_us = (MonotonicNs() - set.last_arrival_ns) / 1000;
      const std::string json = FrameJson(set, markers, hand, latency_us);
      pub->send(zmq::buffer(std::string("frame")), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
      pub->send(zmq::buffer(json), zmq::send_flags::dontwait);
      latency.Add(latency_us);
      ++window_frames;
      last_markers = markers.points.size();
      {
        std::lock_guard<std::mutex> lock(mu);
        if (recorder) recorder->Add(std::move(set), &markers);
      }
      if (options.frames > 0 && published.fetch_add(1) + 1 >= options.frames) {
        stop = true;
        break;
      } else if (options.frames <= 0) {
        ++published;
      }
    }
    const int64_t now = MonotonicNs();
    if (now - window_start >= 1000000000LL) {
      fps = window_frames * 1e9 / (now - window_start);
      window_start = now;
      window_frames = 0;
    }
    if (now >= next_status) {
      next_status = now + static_cast<int64_t>(config.server.status_interval_s * 1e9);
      std::string status;
      {
        std::lock_guard<std::mutex> lock(mu);
        status_json = StatusJson();
        auto j = nlohmann::json::parse(status_json);
        j["pipeline"]["fps"] = std::round(fps * 10) / 10;
        status_json = Dump(j);
        status = status_json;
      }
      pub->send(zmq::buffer(std::string("status")), zmq::send_flags::sndmore | zmq::send_flags::dontwait);
      pub->send(zmq::buffer(status), zmq::send_flags::dontwait);
    }
    if (tty && now >= next_line) {
      next_line = now + 500000000LL;
      int streaming = 0;
      for (const auto& s : pipeline->stats()) streaming += s.state == CameraState::kStreaming;
      const auto p = latency.Percentiles();
      std::fprintf(stderr, "\rcameras %d/%zu | %.1f fps | points %zu | latency p50 %.2f ms p99 %.2f ms | %s  ",
                   streaming, rig.cameras.size(), fps, last_markers, p[0] / 1000.0, p[1] / 1000.0,
                   config.server.pub.c_str());
      std::fflush(stderr);
    }
    if (pipeline->finished()) break;
  }
  if (tty) std::fprintf(stderr, "\n");
}

Service::Service(Config config, ServiceOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->config = std::move(config);
  impl_->options = std::move(options);
}

Service::~Service() {
  impl_->control_stop = true;
  if (impl_->control_thread.joinable()) impl_->control_thread.join();
  if (impl_->zap_thread.joinable()) impl_->zap_thread.join();
}

void Service::RequestStop() { impl_->stop = true; }

std::string Service::Impl::AnswerControl(const std::string& request) {
  // Whatever a request holds, it is answered and the service goes on.
  try {
    return HandleControl(request);
  } catch (const std::exception& e) {
    return Dump({{"ok", false}, {"error", std::string("request failed: ") + e.what()}});
  }
}

std::string Service::AnswerControl(const std::string& request) {
  return impl_->AnswerControl(request);
}

ServiceStats Service::stats() const {
  const Impl& m = *impl_;
  ServiceStats s;
  s.published = m.published.load();
  const auto p = m.latency.Percentiles();
  s.latency_p50_us = p[0];
  s.latency_p99_us = p[1];
  s.latency_max_us = p[2];
  std::lock_guard<std::mutex> lock(m.pipeline_mu);
  if (m.pipeline) {
    s.incomplete_sets = m.pipeline->sync().incomplete_sets();
    s.late = m.pipeline->sync().late_total();
    s.dropped_sets = m.pipeline->dropped_sets();
    for (const CameraStats& c : m.pipeline->stats()) {
      s.dropped_results += c.dropped;
      s.camera_frames += c.frames;
    }
  }
  return s;
}

int Service::Run() {
  Impl& m = *impl_;
  m.Setup();
  const auto failures = m.pipeline->Start();
  for (const auto& f : failures) std::fprintf(stderr, "yubi serve: camera failed: %s\n", f.c_str());
  if (static_cast<int>(failures.size()) == m.pipeline->cameras()) {
    m.control_stop = true;
    throw InputError("no camera could be started");
  }
  if (!m.options.record_dir.empty()) {
    std::lock_guard<std::mutex> lock(m.mu);
    m.recorder = m.MakeRecorder(m.options.record_dir, m.options.record_video);
  }
  m.MainLoop();
  m.pipeline->Stop();
  {
    std::unique_ptr<LiveRecorder> r;
    {
      std::lock_guard<std::mutex> lock(m.mu);
      r = std::move(m.recorder);
    }
    if (r) r->Finish();
  }
  // A last status, then the sockets close.
  m.control_stop = true;
  if (m.control_thread.joinable()) m.control_thread.join();
  if (m.zap_thread.joinable()) m.zap_thread.join();
  m.pub.reset();
  return 0;
}

namespace {
Service* g_service = nullptr;
void OnSignal(int) {
  if (g_service) g_service->RequestStop();
}
}  // namespace

void StopServiceOnSignals(Service* service) {
  g_service = service;
  std::signal(SIGINT, OnSignal);
  std::signal(SIGTERM, OnSignal);
}

}  // namespace yubi
