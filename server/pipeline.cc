#include "server/pipeline.h"

#include <algorithm>
#include <cmath>

#include "tracking/blob_detector.h"

namespace yubi {

FrameSyncOptions SyncOptionsFor(const Config& c) {
  if (c.sync_set) return c.sync;
  FrameSyncOptions o = c.sync;
  const bool ids = c.AllBackends("synthetic") || c.AllBackends("playback");
  o.mode = ids ? FrameSyncOptions::Mode::kFrameId : FrameSyncOptions::Mode::kTimestamp;
  o.tolerance_ns = static_cast<int64_t>(0.4e9 / c.fps);
  // Wait for a late camera a few frame periods at most.
  o.deadline_ns = std::max<int64_t>(static_cast<int64_t>(3e9 / c.fps), 5000000);
  // A replay's frame ids are the recording's frame numbers; its sets are handed out by what every
  // camera has delivered, not by deadlines (CapturePipeline, a finite source).
  if (c.AllBackends("playback")) o.frame_id_bits = 64;
  return o;
}

namespace {

// A recording replayed is a finite source: its cameras wait for the consumer (their lanes block
// when full) instead of dropping, and move in step (none more than kReplayWindow frames ahead of
// the slowest), so every recorded set comes out whole however slow a camera's decoding or the
// consumer is, with bounded memory.
bool Finite(const Config& c) { return c.AllBackends("playback"); }
constexpr int64_t kReplayWindow = 32;

// A live session sheds load; a replay or unpaced synthetic cameras are never dropped from.
bool Sheds(const Config& c, const CameraSources& s, const CapturePipelineOptions& o) {
  return o.max_lag_ns > 0 && !c.AllBackends("playback") &&
         !(c.AllBackends("synthetic") && !s.synthetic_paced);
}

// A shedding session's lanes hold more than max_lag_ns of frames, so that whole sets are dropped
// (by their age, or the gate) before a lane overflows and drops a single camera's result.
size_t QueueCapacity(const Config& c, const CameraSources& s, const CapturePipelineOptions& o) {
  if (!Sheds(c, s, o)) return o.queue_capacity;
  const size_t lag = static_cast<size_t>(std::ceil(o.max_lag_ns * 1e-9 * c.fps));
  return std::max(o.queue_capacity, lag + 16);
}

}  // namespace

struct CapturePipeline::DetectionCounters {
  std::atomic<int> threshold{0};
  std::atomic<float> background{0}, noise{0};
  std::atomic<uint64_t> area{0}, shape{0}, contrast{0}, mask{0}, over_max{0}, run_limit{0};
  void Add(const DetectionStats& s) {
    threshold.store(s.threshold, std::memory_order_relaxed);
    background.store(s.background, std::memory_order_relaxed);
    noise.store(s.noise, std::memory_order_relaxed);
    area.fetch_add(s.rejected_area, std::memory_order_relaxed);
    shape.fetch_add(s.rejected_shape, std::memory_order_relaxed);
    contrast.fetch_add(s.rejected_contrast, std::memory_order_relaxed);
    mask.fetch_add(s.rejected_mask, std::memory_order_relaxed);
    over_max.fetch_add(s.dropped_over_max, std::memory_order_relaxed);
    run_limit.fetch_add(s.run_limit_hit ? 1 : 0, std::memory_order_relaxed);
  }
};

std::vector<CapturePipeline::DetectionTotals> CapturePipeline::detection() const {
  std::vector<DetectionTotals> out;
  for (const auto& c : detection_) {
    DetectionTotals t;
    t.threshold = c->threshold.load(std::memory_order_relaxed);
    t.background = c->background.load(std::memory_order_relaxed);
    t.noise = c->noise.load(std::memory_order_relaxed);
    t.rejected_area = c->area.load(std::memory_order_relaxed);
    t.rejected_shape = c->shape.load(std::memory_order_relaxed);
    t.rejected_contrast = c->contrast.load(std::memory_order_relaxed);
    t.rejected_mask = c->mask.load(std::memory_order_relaxed);
    t.dropped_over_max = c->over_max.load(std::memory_order_relaxed);
    t.run_limit_frames = c->run_limit.load(std::memory_order_relaxed);
    out.push_back(t);
  }
  return out;
}

std::shared_ptr<std::vector<uint8_t>> CapturePipeline::ImagePool::Take(size_t bytes) {
  std::lock_guard<std::mutex> lock(mu);
  for (auto& b : buffers)
    if (b.use_count() == 1) {
      b->resize(bytes);
      return b;
    }
  return nullptr;
}

CapturePipeline::CapturePipeline(const Config& config, CameraSources sources,
                                 CapturePipelineOptions options)
    : config_(config),
      sources_(sources),
      rig_(config.CameraRig()),
      options_(options),
      queue_(static_cast<int>(config.cameras.size()), QueueCapacity(config, sources, options),
             Finite(config)),
      sync_(static_cast<int>(config.cameras.size()), SyncOptionsFor(config)),
      finite_(Finite(config)),
      last_popped_(config.cameras.size(), -1) {
  if (Sheds(config, sources, options_)) {
    max_lag_ns_ = options_.max_lag_ns;
    const FrameSyncOptions so = SyncOptionsFor(config);
    if (so.mode == FrameSyncOptions::Mode::kFrameId) {
      // Room for the sync's wait for a late camera, and a few frames more.
      const int deadline_frames = static_cast<int>(std::ceil(so.deadline_ns * 1e-9 * config.fps));
      const int lag = std::max(static_cast<int>(std::llround(max_lag_ns_ * 1e-9 * config.fps)),
                               deadline_frames + 4);
      gate_ = std::make_unique<SetGate>(lag, so.frame_id_bits);
    }
  }
  for (size_t i = 0; i < config_.cameras.size(); ++i) {
    const CameraConfig& cc = config_.cameras[i];
    std::unique_ptr<Camera> cam = MakeCamera(cc, sources);
    cam->set_index(static_cast<int>(i));
    auto pool = std::make_unique<ImagePool>();
    if (options_.keep_images)
      for (int k = 0; k < options_.image_pool; ++k)
        pool->buffers.push_back(std::make_shared<std::vector<uint8_t>>());
    ImagePool* pool_ptr = pool.get();
    pools_.push_back(std::move(pool));
    auto detector = std::make_shared<BlobDetector>(config_.detection);
    std::shared_ptr<BlobMask> mask;
    if (!cc.mask.empty()) mask = std::make_shared<BlobMask>(BlobMask::Load(cc.mask));
    const bool keep = options_.keep_images;
    const std::shared_ptr<std::atomic<int>> every = options_.image_every;
    const std::shared_ptr<std::atomic<int>> region_margin = options_.region_margin;
    const std::shared_ptr<CameraImageTap> tap = options_.camera_images;
    const int index = static_cast<int>(i);
    auto counters = std::make_shared<DetectionCounters>();
    detection_.push_back(counters);
    FrameProcessor process = [detector, mask, keep, every, region_margin, tap, index, pool_ptr,
                              counters](const Frame& f, CameraResult* r) {
      if (f.observations) {
        r->blobs = *f.observations;
      } else {
        if (f.given_background) {
          detector->DetectWithBackground(f.pixels, f.width, f.height, f.stride, f.background,
                                         f.noise, &r->blobs, mask.get());
        } else {
          detector->Detect(f.pixels, f.width, f.height, f.stride, &r->blobs, mask.get());
        }
        counters->Add(detector->stats());
        // The pixels re-detection needs: a copy of a few small windows (compressed and written by
        // the recorder's thread).
        const int margin = region_margin ? region_margin->load(std::memory_order_relaxed) : 0;
        if (margin > 0 && f.pixels) {
          auto regions = std::make_shared<RegionFrame>();
          detector->ExtractRegions(f.pixels, f.width, f.height, f.stride, margin, regions.get());
          r->regions = std::move(regions);
        }
      }
      r->width = f.width;
      r->height = f.height;
      const int k = every ? every->load(std::memory_order_relaxed) : 1;
      if (keep && f.pixels && k > 0 && f.frame_id % static_cast<uint64_t>(k) == 0) {
        auto buf = pool_ptr->Take(static_cast<size_t>(f.width) * f.height);
        if (buf) {
          for (int y = 0; y < f.height; ++y)
            std::copy(f.pixels + static_cast<size_t>(y) * f.stride,
                      f.pixels + static_cast<size_t>(y) * f.stride + f.width,
                      buf->data() + static_cast<size_t>(y) * f.width);
          r->image = buf;
        }
      }
      if (tap && f.pixels && tap->Wanted(index, MonotonicNs()))
        tap->Put(index, f.frame_id, f.pixels, f.width, f.height, f.stride);
    };
    AcquisitionOptions ao;
    ao.settings = cc.settings;
    ao.expected_width = rig_.cameras[i].width;  // the rig holds the config's cameras in order
    ao.expected_height = rig_.cameras[i].height;
    if (gate_) ao.admit = [gate = gate_.get()](uint64_t id) { return gate->Admit(id); };
    threads_.push_back(
        std::make_unique<AcquisitionThread>(std::move(cam), std::move(process), &queue_, ao));
  }
  started_.assign(threads_.size(), false);
}

CapturePipeline::~CapturePipeline() { Stop(); }

std::vector<std::string> CapturePipeline::Start() {
  std::vector<std::string> failures;
  int ok = 0;
  std::vector<Status> prepared;
  for (auto& t : threads_) prepared.push_back(t->Prepare());
  // Synthetic cameras expose frame 0 together, a moment from now.
  if (sources_.synthetic_epoch)
    sources_.synthetic_epoch->store(sources_.synthetic_epoch_ns >= 0 ? sources_.synthetic_epoch_ns
                                                                     : MonotonicNs() + 100000000LL);
  for (size_t i = 0; i < threads_.size(); ++i) {
    const Status s = prepared[i] ? threads_[i]->Start() : prepared[i];
    started_[i] = s.ok;
    if (s.ok) {
      ++ok;
    } else {
      failures.push_back(s.message);
    }
  }
  return failures;
}

void CapturePipeline::Stop() {
  queue_.Close();  // a replay's camera waiting for room in its lane stops waiting
  for (auto& t : threads_) t->Stop();
  queue_.Wake();
}

void CapturePipeline::PollFinite(int64_t timeout_ns, std::vector<FrameSet>* out) {
  const size_t n = threads_.size();
  // A camera is done when its thread has ended (after its last Push) and its lane is empty.
  std::vector<bool> ended(n);
  for (size_t c = 0; c < n; ++c) ended[c] = !started_[c] || !threads_[c]->running();
  // What each camera is known to have delivered everything up to: the frame before its oldest
  // queued result (its frame ids only increase), else the last one taken.
  auto known = [&](const std::vector<int64_t>& front, bool* all_done) {
    int64_t least = INT64_MAX;
    *all_done = true;
    for (size_t c = 0; c < n; ++c) {
      if (ended[c] && front[c] < 0) continue;
      *all_done = false;
      least = std::min(least, front[c] >= 0 ? front[c] - 1 : last_popped_[c]);
    }
    return least;
  };
  bool all_done = false;
  const int64_t slowest = known(queue_.FrontIds(), &all_done);
  const uint64_t through = all_done ? UINT64_MAX : static_cast<uint64_t>(slowest + kReplayWindow);
  scratch_.clear();
  queue_.PopThrough(all_done ? 0 : timeout_ns, through, &scratch_);
  const int64_t now = MonotonicNs();
  for (auto& r : scratch_) {
    last_popped_[r.camera] = std::max(last_popped_[r.camera], static_cast<int64_t>(r.frame_id));
    sync_.Add(std::move(r), now);
  }
  // Every set up to what the slowest camera has delivered has all its members.
  const int64_t last = known(queue_.FrontIds(), &all_done);
  sync_.EmitThrough(all_done ? INT64_MAX : last, out);
  peak_pending_ = std::max(peak_pending_, sync_.pending());
  if (all_done) flushed_ = true;
}

void CapturePipeline::Poll(int64_t timeout_ns, std::vector<FrameSet>* out) {
  if (finite_) {
    PollFinite(timeout_ns, out);
    return;
  }
  // The consumer has dealt with what the last Poll handed out.
  if (gate_ && handed_out_) gate_->Done(static_cast<uint64_t>(last_handed_));
  handed_out_ = false;
  scratch_.clear();
  queue_.PopAll(max_lag_ns_ > 0 && !ready_.empty() ? 0 : timeout_ns, &scratch_);
  const int64_t now = MonotonicNs();
  for (auto& r : scratch_) sync_.Add(std::move(r), now);
  if (max_lag_ns_ <= 0) {
    sync_.Collect(now, out);
  } else {
    // One set at a time, the oldest that is still fresh: a set that waited too long for the
    // consumer goes whole (the newest always goes out), so none waits longer than max_lag_ns.
    collected_.clear();
    sync_.Collect(now, &collected_);
    for (FrameSet& s : collected_) ready_.push_back(std::move(s));
    while (ready_.size() > 1 && now - ready_.front().last_arrival_ns > max_lag_ns_) {
      ready_.pop_front();
      stale_dropped_.fetch_add(1, std::memory_order_relaxed);
    }
    if (!ready_.empty()) {
      handed_out_ = true;
      last_handed_ = ready_.front().frame;
      out->push_back(std::move(ready_.front()));
      ready_.pop_front();
      out->back().dropped_sets = dropped_sets();
    } else if (gate_ && scratch_.empty() && sync_.pending() == 0) {
      gate_->Idle();  // nothing queued, pending, ready or handed out: nothing is in flight
    }
  }
  peak_pending_ = std::max(peak_pending_, sync_.pending() + ready_.size());
  // A finite source that has ended: hand out what is still waiting.
  bool all_done = true;
  for (size_t i = 0; i < threads_.size(); ++i)
    all_done = all_done && (!started_[i] || !threads_[i]->running());
  if (all_done && !flushed_) {
    scratch_.clear();
    queue_.PopAll(0, &scratch_);
    for (auto& r : scratch_) sync_.Add(std::move(r), now);
    for (FrameSet& s : ready_) out->push_back(std::move(s));
    ready_.clear();
    sync_.Flush(out);
    flushed_ = true;
  }
}

bool CapturePipeline::finished() const {
  if (!flushed_) return false;
  for (size_t i = 0; i < threads_.size(); ++i)
    if (started_[i] && !threads_[i]->ended()) return false;
  return true;
}

uint64_t CapturePipeline::dropped_sets() const {
  return (gate_ ? gate_->dropped() : 0) + stale_dropped_.load(std::memory_order_relaxed);
}

Status CapturePipeline::ControlCamera(const std::string& camera, AcquisitionThread::Command command,
                                      double exposure_us, double gain_db, CameraState* state,
                                      CameraSettings* actual) {
  for (const auto& t : threads_) {
    if (t->name() != camera) continue;
    Status s = t->Control(command, exposure_us, gain_db);
    *state = t->stats().state;
    *actual = t->actual();
    return s;
  }
  std::string have;
  for (const auto& t : threads_) have += (have.empty() ? "" : ", ") + t->name();
  return Status::Error("no camera '" + camera + "' here (the cameras are: " + have + ")");
}

std::vector<CameraStats> CapturePipeline::stats() const {
  std::vector<CameraStats> s;
  for (const auto& t : threads_) s.push_back(t->stats());
  return s;
}

}  // namespace yubi
