#include "server/service.h"

#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>
#include <zmq.hpp>

#include "model/features.h"
#include "model/joints.h"
#include "model/model.h"
#include "server/control.h"
#include "server/frame_source.h"
#include "server/recorder.h"
#include "server/sinks.h"
#include "server/stream_json.h"
#include "server/viewer.h"
#include "tracking/frame_tracker.h"
#include "tracking/marker_set.h"

namespace yubi {
namespace {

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

}  // namespace

// Source → tracker → model → sinks, on one frame loop; control requests on their own thread.
struct Service::Impl : ControlHandler {
  Config config;
  ServiceOptions options;
  std::atomic<bool> stop{false};

  zmq::context_t ctx{1};            // outlives the sockets below
  std::unique_ptr<ZapHandler> zap;  // with CURVE, made before the sockets it guards
  std::unique_ptr<ControlServer> control;
  bool curve = false;

  // Which frames' images the cameras copy for a recording's video (the recorder sets it).
  std::shared_ptr<std::atomic<int>> image_every = std::make_shared<std::atomic<int>>(0);
  // The margin of the marker regions the cameras extract for a recording (0: none).
  std::shared_ptr<std::atomic<int>> region_margin = std::make_shared<std::atomic<int>>(0);
  // The cameras' grey images the viewer's pages ask for (with a viewer only).
  std::shared_ptr<CameraImageTap> camera_images;
  std::mutex status_mu;  // the latest status, shared with the control thread
  std::string status_json = "{}";
  LatencyWindow latency;
  std::atomic<int64_t> published{0};

  mutable std::mutex source_mu;  // guards the pointer (not the source) for stats()
  std::unique_ptr<FrameSetSource> source;
  std::unique_ptr<FrameTracker> tracker;
  std::unique_ptr<RegressionModel> model;
  FeatureOptions features;
  HandJoints hand;  // this frame's joints, measured or model-filled
  Rig rig;

  // The sinks, in the order every set goes to them: the stream, then the recorder (which takes the
  // set's results). The recorder exists from the start: control requests reach it at any time.
  std::unique_ptr<PublisherSink> publisher;
  std::unique_ptr<ViewerSink> viewer;  // before the recorder, which takes the set's results
  RecorderSink recorder{
      [this](const std::string& dir, bool video) { return MakeRecorder(dir, video); }};
  std::vector<FrameSetSink*> sinks;

  void Setup();
  std::unique_ptr<LiveRecorder> MakeRecorder(const std::string& dir, bool video);
  ServiceStatus CurrentStatus(double fps) const;
  void LoadModel();
  void MainLoop();
  void CloseSockets();

  // ControlHandler: the control requests (from the control thread).
  std::string Status() override {
    std::lock_guard<std::mutex> lock(status_mu);
    return status_json;
  }
  std::string RecordStart(const std::string& dir, bool video) override {
    // A session whose cameras are all on camera nodes records no video itself: the nodes do.
    const bool own_cameras = !config.cameras.empty() || !options.source.empty();
    if (video && own_cameras && !options.record_video)
      throw InputError("video recording needs the service started with --record-video");
    if (video && !own_cameras &&
        std::none_of(config.nodes.begin(), config.nodes.end(),
                     [](const NodeConfig& n) { return !n.control.empty(); }))
      throw InputError(
          "video recording: the session's cameras are all on camera nodes, and none has a "
          "control endpoint (nodes[].control) to record its video");
    return recorder.Start(dir, video && own_cameras);
  }
  // (A request may come before the source is made, or without one: control requests alone.)
  FrameSetSource* Source() const {
    std::lock_guard<std::mutex> lock(source_mu);
    return source.get();
  }
  CameraReply ControlCamera(const CameraRequest& request) override {
    if (FrameSetSource* s = Source()) return s->ControlCamera(request);
    CameraReply r;
    r.error = "camera '" + request.camera + "': the service has no cameras yet";
    return r;
  }
  std::vector<std::pair<std::string, std::string>> AskNodes(
      const std::function<std::string(const std::string& node)>& make, int timeout_ms) override {
    FrameSetSource* s = Source();
    return s ? s->AskNodes(make, timeout_ms) : std::vector<std::pair<std::string, std::string>>{};
  }
  std::optional<RecordingStatus> RecordStop() override { return recorder.Stop(); }
  void Shutdown() override { stop = true; }
  // A replay held by the frame loop (its cameras wait for it), or let through `steps` sets at a
  // time.
  std::atomic<bool> hold{false};
  std::atomic<int> steps{0};
  std::atomic<int64_t> last_frame{-1};  // the last set handed to the sinks
  int64_t Pause(bool pause) override {
    if (options.source.empty()) throw InputError("pause needs a replay (--source)");
    hold = pause;
    if (!pause) steps = 0;
    return last_frame.load();
  }
  int64_t Step(int frames) override {
    if (options.source.empty()) throw InputError("step needs a replay (--source)");
    hold = true;
    steps += frames;
    // The reply names the frame the step reaches (the frame loop takes it within a poll).
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(500);
    while (steps > 0 && !stop && std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    return last_frame.load();
  }
  bool paused() override { return hold.load(); }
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

  FrameSetSourceOptions so;
  so.recording = options.source;
  so.paced = options.source_paced;
  so.allow_incomplete = options.source_allow_incomplete;
  so.from_blobs = options.source_from_blobs;
  so.from_regions = options.source_from_regions;
  CapturePipelineOptions& po = so.pipeline;
  po.keep_images = options.record_video;
  po.image_every = image_every;
  if (options.max_lag_ns >= 0) po.max_lag_ns = options.max_lag_ns;
  po.region_margin = region_margin;
  if (!options.http.empty()) {
    camera_images = std::make_shared<CameraImageTap>(static_cast<int>(config.cameras.size()));
    po.camera_images = camera_images;
  }
  {
    auto src = OpenFrameSetSource(config, so);
    // A replay runs on the recording's cameras, rig and rate.
    rig = src->rig();
    config.fps = src->fps();
    std::lock_guard<std::mutex> lock(source_mu);
    source = std::move(src);
  }
  FrameTrackerOptions ft;
  ft.reconstruction = config.reconstruction;
  ft.marker_set_path = config.marker_set_path;
  tracker = std::make_unique<FrameTracker>(rig, ft);
  LoadModel();

  // Sockets: ZAP first (libzmq asks it about every CURVE connection), then PUB and REP.
  if (curve) zap = std::make_unique<ZapHandler>(&ctx, config.server.curve_client_keys);
  FrameJsonOptions fj;
  fj.angles = features.angles;
  fj.model = model != nullptr;
  publisher = std::make_unique<PublisherSink>(&ctx, config.server, fj);
  if (!options.http.empty()) {
    ViewerOptions vo;
    vo.http = options.http;
    vo.root = options.http_root;
    vo.token = options.http_token;
    if (vo.token.empty() && !IsLoopbackHttp(vo.http)) vo.token = MakeAccessToken();
    vo.replay = !options.source.empty();
    vo.paused = [this] { return hold.load(); };
    vo.camera_images = camera_images;
    try {
      viewer = std::make_unique<ViewerSink>(
          vo, rig, config.marker_set_path, fj,
          [this](const std::string& r) { return AnswerControlRequest(r, this); });
      std::fprintf(stderr, "yubi serve: viewer at %s\n", viewer->url().c_str());
    } catch (const InputError& e) {
      // The command's default address taken (another service): the service runs without it.
      if (!options.http_default) throw;
      std::fprintf(stderr, "yubi serve: warning: no viewer: %s\n", e.what());
    }
  }
  sinks = {publisher.get()};
  if (viewer) sinks.push_back(viewer.get());
  sinks.push_back(&recorder);
  control = std::make_unique<ControlServer>(
      &ctx, config.server, [this](const std::string& r) { return AnswerControlRequest(r, this); });
}

void Service::Impl::CloseSockets() {
  control.reset();
  viewer.reset();  // its page's requests reach into the rest
  zap.reset();
  sinks.clear();
  publisher.reset();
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

ServiceStatus Service::Impl::CurrentStatus(double fps) const {
  ServiceStatus st;
  st.source = source->status();
  st.frames = published.load();
  st.latency_us = latency.Percentiles();
  st.fps = fps;
  st.pub = config.server.pub;
  st.ctl = config.server.ctl;
  st.recording = recorder.status();
  return st;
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
                     set.name + "' (" + config.marker_set_path + ") has no " + MarkerList(missing));
  if ((model->input_markers() & ~labels).any() && model->fallback)
    std::fprintf(stderr,
                 "yubi serve: marker set '%s' has no %s: the joints come from the model's "
                 "fallback (angles: %s) every frame\n",
                 set.name.c_str(), MarkerList(model->input_markers() & ~labels).c_str(),
                 AngleConventionName(model->fallback->angle_convention));
}

void Service::Impl::MainLoop() {
  std::vector<FrameSet> sets;
  std::deque<FrameSet> held;  // a paused replay's sets polled but not yet stepped to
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
    bool from_hold = !held.empty();
    if (!hold || held.empty()) source->Poll(hold ? 5000000 : 20000000, &sets);
    if (hold) {
      // Paused: the sets wait here (and the replay's cameras for the frame loop); a step lets
      // the next one through.
      for (FrameSet& s : sets) held.push_back(std::move(s));
      sets.clear();
      if (steps > 0 && !held.empty()) {
        sets.push_back(std::move(held.front()));
        held.pop_front();
      }
    } else if (!held.empty()) {
      for (FrameSet& s : sets) held.push_back(std::move(s));
      sets.assign(std::make_move_iterator(held.begin()), std::make_move_iterator(held.end()));
      held.clear();
    }
    for (FrameSet& set : sets) {
      for (size_t c = 0; c < ptrs.size(); ++c)
        ptrs[c] = set.cameras[c] ? &set.cameras[c]->blobs : nullptr;
      tracker->Process(set.frame, set.timestamp_ns, ptrs, &markers);
      // The model fills hidden joint markers, so the stream and a recording both carry them.
      EstimateHandJoints(model.get(), &markers, &hand);
      TrackedFrameSet tracked;
      tracked.set = &set;
      tracked.markers = &markers;
      tracked.hand = &hand;
      tracked.latency_us = (MonotonicNs() - set.last_arrival_ns) / 1000;
      for (FrameSetSink* sink : sinks) sink->Consume(tracked);
      // A set that waited for a step has no latency of the pipeline's.
      if (!from_hold && !hold) latency.Add(tracked.latency_us);
      last_frame = set.frame;
      if (hold && steps > 0) --steps;
      ++window_frames;
      last_markers = markers.points.size();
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
      const std::string status = StatusJson(CurrentStatus(fps));
      {
        std::lock_guard<std::mutex> lock(status_mu);
        status_json = status;
      }
      for (FrameSetSink* sink : sinks) sink->Status(status);
    }
    if (tty && now >= next_line) {
      next_line = now + 500000000LL;
      int streaming = 0;
      for (const auto& s : source->status().cameras)
        streaming += s.state == CameraState::kStreaming;
      const auto p = latency.Percentiles();
      std::fprintf(
          stderr,
          "\rcameras %d/%zu | %.1f fps | points %zu | latency p50 %.2f ms p99 %.2f ms | %s  ",
          streaming, rig.cameras.size(), fps, last_markers, p[0] / 1000.0, p[1] / 1000.0,
          config.server.pub.c_str());
      std::fflush(stderr);
    }
    if (source->finished() && held.empty()) break;
  }
  if (tty) std::fprintf(stderr, "\n");
}

Service::Service(Config config, ServiceOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->config = std::move(config);
  impl_->options = std::move(options);
}

Service::~Service() {
  // The control thread first: it reaches into the rest.
  impl_->CloseSockets();
}

void Service::RequestStop() { impl_->stop = true; }

std::string Service::AnswerControl(const std::string& request) {
  return AnswerControlRequest(request, impl_.get());
}

ServiceStats Service::stats() const {
  const Impl& m = *impl_;
  ServiceStats s;
  s.published = m.published.load();
  const auto p = m.latency.Percentiles();
  s.latency_p50_us = p[0];
  s.latency_p99_us = p[1];
  s.latency_max_us = p[2];
  std::lock_guard<std::mutex> lock(m.source_mu);
  if (m.source) {
    const SourceStatus st = m.source->status();
    s.incomplete_sets = st.incomplete_sets;
    s.late = st.late;
    s.dropped_sets = st.dropped_sets;
    for (const CameraStats& c : st.cameras) {
      s.dropped_results += c.dropped;
      s.camera_frames += c.frames;
    }
  }
  return s;
}

int Service::Run() {
  Impl& m = *impl_;
  m.Setup();
  // A recording from the start has its marker regions from the cameras' first frame on.
  if (!m.options.record_dir.empty()) m.region_margin->store(std::max(4, m.config.detection.margin));
  const auto failures = m.source->Start();
  for (const auto& f : failures) std::fprintf(stderr, "yubi serve: camera failed: %s\n", f.c_str());
  if (static_cast<int>(failures.size()) == m.source->cameras()) {
    m.CloseSockets();
    throw InputError("no camera could be started");
  }
  if (!m.options.record_dir.empty()) m.recorder.Start(m.options.record_dir, m.options.record_video);
  if (m.options.paused) m.Pause(true);
  m.MainLoop();
  m.source->Stop();
  m.recorder.Stop();  // finalises a recording in progress
  m.CloseSockets();
  // A replay that a damaged recording cut short (read without --allow-incomplete) fails, once
  // everything it did replay was handed out and recorded.
  if (!m.options.source.empty())
    for (const CameraStats& c : m.source->status().cameras)
      if (c.cut_short) throw InputError(c.error + " (replay the rest with --allow-incomplete)");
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
