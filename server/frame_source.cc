#include "server/frame_source.h"

#include <algorithm>
#include <thread>

#include "server/node.h"
#include "tracking/recording_observations.h"
#include "util/error.h"

namespace yubi {

const char* CameraRequestCommand(CameraRequest::Action action) {
  switch (action) {
    case CameraRequest::Action::kStart:
      return "camera-start";
    case CameraRequest::Action::kStop:
      return "camera-stop";
    case CameraRequest::Action::kSet:
      break;
  }
  return "camera-set";
}

bool ParseCameraRequestCommand(std::string_view cmd, CameraRequest::Action* action) {
  for (CameraRequest::Action a :
       {CameraRequest::Action::kSet, CameraRequest::Action::kStart, CameraRequest::Action::kStop})
    if (cmd == CameraRequestCommand(a)) {
      *action = a;
      return true;
    }
  return false;
}
namespace {

// The cameras of a config (or a recording's, replayed) through detection and frame-set sync.
class PipelineSource : public FrameSetSource {
 public:
  PipelineSource(const Config& config, CameraSources sources, const CapturePipelineOptions& options,
                 bool replay)
      : fps_(config.fps), replay_(replay), pipeline_(config, std::move(sources), options) {}

  std::vector<std::string> Start() override { return pipeline_.Start(); }
  void Stop() override { pipeline_.Stop(); }
  void Poll(int64_t timeout_ns, std::vector<FrameSet>* out) override {
    pipeline_.Poll(timeout_ns, out);
  }
  bool finished() const override { return pipeline_.finished(); }
  const Rig& rig() const override { return pipeline_.rig(); }
  double fps() const override { return fps_; }
  int cameras() const override { return pipeline_.cameras(); }
  SourceStatus status() const override {
    SourceStatus s;
    s.cameras = pipeline_.stats();
    s.detection = pipeline_.detection();
    s.incomplete_sets = pipeline_.sync().incomplete_sets();
    s.late = pipeline_.sync().late_total();
    s.dropped_sets = pipeline_.dropped_sets();
    return s;
  }
  CameraReply ControlCamera(const CameraRequest& request) override {
    if (replay_) return FrameSetSource::ControlCamera(request);
    using Command = AcquisitionThread::Command;
    const Command command = request.action == CameraRequest::Action::kStart  ? Command::kStart
                            : request.action == CameraRequest::Action::kStop ? Command::kStop
                                                                             : Command::kSettings;
    CameraState state = CameraState::kClosed;
    CameraSettings actual;
    const Status st = pipeline_.ControlCamera(request.camera, command, request.exposure_us,
                                              request.gain_db, &state, &actual);
    CameraReply r;
    r.ok = st.ok;
    r.error = st.message;
    r.state = CameraStateName(state);
    r.exposure_us = actual.exposure_us;
    r.gain_db = actual.gain_db;
    return r;
  }

 private:
  double fps_;
  bool replay_;
  CapturePipeline pipeline_;
};

}  // namespace

std::unique_ptr<FrameSetSource> OpenFrameSetSource(const Config& session,
                                                   const FrameSetSourceOptions& options) {
  if (!session.nodes.empty() && options.recording.empty()) return OpenNodeSource(session, options);
  Config config = session;
  CameraSources sources;
  if (!options.recording.empty()) {
    RecordingReader::Options ro;
    ro.allow_incomplete = options.allow_incomplete;
    auto rec =
        std::make_shared<const RecordingReader>(RecordingReader::Open(options.recording, ro));
    if (!rec->info().rig)
      throw InputError(options.recording +
                       "/session.yaml: the recording has no rig to replay it with");
    // The recording's cameras and rig replace the config's.
    config.rig = *rec->info().rig;
    config.cameras.clear();
    for (const auto& c : rec->info().cameras) {
      CameraConfig cc;
      cc.name = c.name;
      cc.backend = "playback";
      config.cameras.push_back(cc);
    }
    config.fps = rec->info().fps;
    config.sync_set = false;
    sources.recording = rec;
    sources.playback_paced = options.paced;
    // A video that lacks frames (decimated, cut by a crash) cannot replay them: the marker regions
    // (detected again) or the observations can.
    const ObservationSource replay = ReplaySource(*rec, options.from_blobs, options.from_regions);
    sources.playback_from_regions = replay == ObservationSource::kRegions;
    sources.playback_from_blobs = replay == ObservationSource::kBlobs;
    // Every camera decodes on its own thread; the cores left over decode each image's slices.
    const int cores = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    sources.playback_decode_threads =
        options.decode_threads > 0
            ? options.decode_threads
            : std::max(1, cores / std::max<int>(1, static_cast<int>(config.cameras.size())));
  } else if (std::any_of(config.cameras.begin(), config.cameras.end(),
                         [](const CameraConfig& c) { return c.backend == "synthetic"; })) {
    sources.world =
        std::make_shared<SyntheticWorld>(config.CameraRig(), config.synthetic, config.fps);
    sources.synthetic_paced = config.synthetic_paced;
    sources.synthetic_prerender = config.synthetic_prerender;
    sources.synthetic_epoch_ns = options.synthetic_epoch_ns;
    sources.synthetic_world_frames = options.synthetic_world_frames;
  }
  return std::make_unique<PipelineSource>(config, std::move(sources), options.pipeline,
                                          !options.recording.empty());
}

}  // namespace yubi
