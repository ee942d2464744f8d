#include "server/recorder.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>

#include "capture/frame.h"

namespace yubi {
namespace {
constexpr size_t kMaxQueuedSets = 20000;  // sets of 2-D observations waiting for the disk
constexpr int kProbeFrames = 4;           // frames each camera's encoder encodes to time itself
constexpr int kProbeSeconds = 2;          // at most this long
constexpr int kMaxVideoGapSeconds = 10;  // the sparsest video keeps a frame every this many seconds
// Share of the measured encode throughput the video may plan on: the live load varies.
constexpr double kBudgetMargin = 0.7;
constexpr int kWriterNice = 10;  // rows and observations: below the capture, still kept up
// A camera result this long after the recorder asked for regions was detected with them in view.
constexpr int64_t kRegionsSettleNs = 20000000;
}  // namespace

std::string RecordingSummary::ToText() const {
  std::string s = std::to_string(sets) + " frame sets";
  if (dropped_sets > 0) s += " (" + std::to_string(dropped_sets) + " lost: the writer was behind)";
  char buf[256];
  if (video_every > 0) {
    std::snprintf(buf, sizeof(buf), "; video keeps every %d%s frame (%.1f Hz)", video_every,
                  video_every == 1 ? "" : "th", video_hz);
    s += buf;
    if (!video_budget.empty()) s += " [" + video_budget + "]";
  } else {
    s += "; no video";
  }
  for (const Camera& c : cameras) {
    std::snprintf(buf, sizeof(buf), "; %s %lld ok, %lld dropped", c.name.c_str(),
                  static_cast<long long>(c.ok), static_cast<long long>(c.dropped));
    s += buf;
    if (regions) {
      std::snprintf(buf, sizeof(buf), ", %lld with regions", static_cast<long long>(c.regions));
      s += buf;
    }
    if (video_every > 0) {
      std::snprintf(buf, sizeof(buf), ", %lld in video, %lld skipped",
                    static_cast<long long>(c.video), static_cast<long long>(c.skipped));
      s += buf;
    }
  }
  return s;
}

LiveRecorder::LiveRecorder(const std::string& dir, const Rig& rig, double fps,
                           const std::string& marker_set, const LiveRecorderOptions& options)
    : dir_(dir), options_(options), fps_(fps), cameras_(rig.cameras.size()) {
  SessionInfo info;
  info.fps = fps;
  for (const auto& c : rig.cameras) info.cameras.push_back({c.name, c.width, c.height, "", ""});
  info.rig = rig;
  info.marker_set = marker_set;
  info.source["kind"] = options.kind;
  if (!options.config_path.empty()) info.source["config"] = options.config_path;
  if (options.video && options.video_every > 0) info.video_every = options.video_every;
  RecordingWriterOptions wo;
  wo.video = options.video;
  wo.codec = options.codec;
  wo.overwrite = options.overwrite;
  wo.slice_threads = options.slice_threads;
  wo.idle_priority = true;
  wo.regions = options.region_margin != nullptr;
  wo.region_margin = options.regions_margin_px;
  writer_ = std::make_unique<RecordingWriter>(dir, info, wo);
  if (options.markers) {
    MarkersCsvOptions mo;
    mo.filled_column = true;
    markers_ = std::make_unique<MarkersCsvWriter>(dir + "/markers.csv", mo);
  }
  for (size_t c = 0; c < cameras_; ++c) {
    counters_.push_back(std::make_unique<Counters>());
    names_.push_back(rig.cameras[c].name);
  }
  if (options.video) {
    for (size_t c = 0; c < cameras_; ++c) encoders_.push_back(std::make_unique<Encoder>());
    if (options.video_every > 0) {
      video_state_ = VideoState::kRunning;
      video_every_ = options.video_every;
      video_every_published_ = video_every_;
      budget_ = "as asked";
      SetGate(video_every_);
    } else {
      video_state_ = VideoState::kProbing;
      SetGate(1);  // one image to time the encoder on
      probe_thread_ = std::thread([this] { RunProbe(); });
    }
    for (size_t c = 0; c < cameras_; ++c)
      encoders_[c]->thread = std::thread([this, c] { RunEncoder(static_cast<int>(c)); });
  } else {
    SetGate(0);
  }
  if (options_.region_margin) options_.region_margin->store(options_.regions_margin_px);
  regions_since_ns_ = MonotonicNs();
  rows_thread_ = std::thread([this] { RunRows(); });
}

LiveRecorder::~LiveRecorder() {
  try {
    Finish();
  } catch (...) {
  }
}

void LiveRecorder::SetGate(int every) {
  if (options_.image_every) options_.image_every->store(every);
}

void LiveRecorder::Add(FrameSet&& set, const MarkerFrame* markers) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) return;
    if (first_frame_ < 0 && options_.region_margin) {
      // A set detected before the cameras were asked for regions is not the recording's first:
      // every recorded frame has its regions (a replay of observations, without pixels, has none
      // and starts a moment later).
      for (const auto& r : set.cameras)
        if (r && !r->regions && r->processed_ns < regions_since_ns_ + kRegionsSettleNs) return;
    }
    if (first_frame_ < 0) first_frame_ = set.frame;
    if (set.frame - first_frame_ <= last_added_) return;
    last_added_ = set.frame - first_frame_;
    if (queue_.size() >= kMaxQueuedSets) {
      ++dropped_sets_;
      return;
    }
    Item item;
    item.video.assign(cameras_, 0);
    for (size_t c = 0; c < set.cameras.size() && c < cameras_; ++c) {
      auto& r = set.cameras[c];
      if (!r) continue;
      if (video_state_ == VideoState::kProbing && r->image && !probe_image_) {
        probe_image_ = r->image;
        probe_width_ = r->width;
        probe_height_ = r->height;
        SetGate(0);
        cv_.notify_all();
      } else if (video_state_ == VideoState::kRunning &&
                 r->frame_id % static_cast<uint64_t>(video_every_) == 0) {
        Encoder& e = *encoders_[c];
        // Never waits for the encoder thread (it may be preempted holding its lock).
        std::unique_lock<std::mutex> elock(e.mu, std::try_to_lock);
        if (elock.owns_lock() && r->image && e.queue.size() < options_.queued_images) {
          e.queue.push_back(std::move(r->image));
          e.started = true;
          item.video[c] = 1;
          e.cv.notify_one();
        } else if (e.started) {
          ++counters_[c]->skipped;
        }
      }
      // The rows need no pixels: the buffer goes back to the camera's pool now.
      r->image.reset();
    }
    item.set = std::move(set);
    if (markers) {
      item.markers = *markers;
      item.has_markers = true;
    }
    queue_.push_back(std::move(item));
  }
  cv_.notify_all();
}

void LiveRecorder::Write(Item& item) {
  FrameSet& s = item.set;
  const int64_t frame = s.frame - first_frame_;
  std::vector<RecordingWriter::CameraFrame> frames(cameras_);
  for (size_t c = 0; c < cameras_; ++c) {
    const auto& r = s.cameras[c];
    frames[c].dropped = !r;
    frames[c].timestamp_ns =
        r ? (r->device_timestamp_ns >= 0 ? r->device_timestamp_ns : r->arrival_ns) : s.timestamp_ns;
    frames[c].video_later = item.video[c] != 0;
  }
  writer_->WriteFrameSet(frame, frames);
  for (size_t c = 0; c < cameras_; ++c)
    if (s.cameras[c]) writer_->WriteBlobs(frame, static_cast<int>(c), s.cameras[c]->blobs);
  if (options_.region_margin)
    for (size_t c = 0; c < cameras_; ++c)
      if (s.cameras[c] && s.cameras[c]->regions)
        writer_->WriteRegions(frame, static_cast<int>(c), *s.cameras[c]->regions);
  if (markers_ && item.has_markers) {
    item.markers.frame = frame;
    markers_->Write(item.markers);
  }
  for (size_t c = 0; c < cameras_; ++c) ++(s.cameras[c] ? counters_[c]->ok : counters_[c]->dropped);
  ++frames_;
}

void LiveRecorder::RunRows() {
  LowerThreadPriority(kWriterNice);
  std::deque<Item> batch;
  while (true) {
    int every = 0;
    batch.clear();
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait_for(lock, std::chrono::milliseconds(200),
                   [&] { return stop_ || !queue_.empty() || pending_every_ > 0; });
      every = pending_every_;
      pending_every_ = 0;
      batch.swap(queue_);
      if (batch.empty() && every == 0 && stop_) return;
    }
    try {
      if (every > 0) {
        std::string why;
        {
          std::lock_guard<std::mutex> lock(budget_mu_);
          why = budget_;
        }
        writer_->SetVideoEvery(every, why);
      }
      for (Item& item : batch) Write(item);
      writer_->FlushIfDue();
    } catch (const std::exception& e) {
      // The recording cannot go on (a full disk): what is written stays readable, the live session
      // is not touched, and the reason is kept for status.
      Fail(e.what());
      return;
    }
  }
}

void LiveRecorder::RunEncoder(int camera) {
  LowerThreadToBackground();
  Encoder& e = *encoders_[camera];
  while (true) {
    std::shared_ptr<const std::vector<uint8_t>> image;
    {
      std::unique_lock<std::mutex> lock(e.mu);
      e.cv.wait_for(lock, std::chrono::milliseconds(250),
                    [&] { return encoders_stop_.load() || !e.queue.empty(); });
      if (e.queue.empty() && encoders_stop_) return;
      if (!e.queue.empty()) {
        image = std::move(e.queue.front());
        e.queue.pop_front();
      }
    }
    try {
      if (image) {
        writer_->WriteVideo(camera, image->data(), 0);
      } else {
        writer_->FlushVideoIfDue(camera);
      }
    } catch (const std::exception& ex) {
      Fail(ex.what());
      std::lock_guard<std::mutex> lock(e.mu);
      e.queue.clear();
      return;
    }
  }
}

void LiveRecorder::RunProbe() {
  LowerThreadToBackground();
  std::shared_ptr<const std::vector<uint8_t>> image;
  int w = 0, h = 0;
  {
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait(lock, [&] { return stop_ || probe_image_ != nullptr; });
    if (!probe_image_) return;
    image = probe_image_;
    w = probe_width_;
    h = probe_height_;
  }
  // Every camera's encoder at once, at the encoders' priority, beside the live load: the frames a
  // second that come out is what the video can keep.
  const char* ext = options_.codec == VideoCodec::kFfv1 ? ".mkv" : ".avi";
  const int n = static_cast<int>(cameras_);
  std::vector<std::string> errors(n);
  std::vector<int> encoded(n, 0);
  const int64_t t0 = MonotonicNs();
  // Bounded in time too: on a machine with no time to spare the answer is "few frames".
  const int64_t deadline = t0 + kProbeSeconds * 1000000000LL;
  std::vector<std::thread> threads;
  for (int i = 0; i < n; ++i)
    threads.emplace_back([&, i] {
      const std::string path = dir_ + "/.probe" + std::to_string(i) + ext;
      try {
        VideoWriter v(path, w, h, fps_, options_.slice_threads);
        while (encoded[i] < kProbeFrames && MonotonicNs() < deadline) {
          v.Write(image->data(), w);
          ++encoded[i];
        }
        v.Close();
      } catch (const std::exception& ex) {
        errors[i] = ex.what();
      }
      std::error_code ec;
      std::filesystem::remove(path, ec);
    });
  for (auto& t : threads) t.join();
  const double seconds = (MonotonicNs() - t0) * 1e-9;
  image.reset();
  for (const auto& e : errors)
    if (!e.empty()) {
      Fail("video encoder: " + e);
      return;
    }
  int total = 0;
  for (int e : encoded) total += e;
  // Frames a second each camera's encoder can take (at least one frame over the probe).
  const double per_camera_hz =
      std::max(total, 1) / static_cast<double>(n) / std::max(seconds, 1e-6);
  const int every = std::clamp(static_cast<int>(std::ceil(fps_ / (per_camera_hz * kBudgetMargin))),
                               1, std::max(1, static_cast<int>(fps_ * kMaxVideoGapSeconds)));
  char buf[200];
  std::snprintf(buf, sizeof(buf),
                "measured: %d cameras encode %.1f frames/s each at background priority, "
                "%.0f%% planned on; kept %.1f of %.1f Hz",
                n, per_camera_hz, kBudgetMargin * 100, fps_ / every, fps_);
  {
    std::lock_guard<std::mutex> lock(budget_mu_);
    budget_ = buf;
  }
  std::lock_guard<std::mutex> lock(mu_);
  if (stop_) return;
  video_every_ = every;
  video_every_published_ = every;
  pending_every_ = every;
  video_state_ = VideoState::kRunning;
  SetGate(every);
  cv_.notify_all();
}

void LiveRecorder::Fail(const std::string& why) {
  std::lock_guard<std::mutex> lock(mu_);
  if (error_.empty()) error_ = why;
  stop_ = true;
  queue_.clear();
  video_state_ = VideoState::kOff;
  SetGate(0);
  if (options_.region_margin) options_.region_margin->store(0);
  cv_.notify_all();
}

std::string LiveRecorder::error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return error_;
}

RecordingSummary LiveRecorder::summary() const {
  RecordingSummary s;
  s.sets = frames_;
  s.dropped_sets = dropped_sets_;
  s.video_every = options_.video ? video_every_published_.load() : 0;
  {
    std::lock_guard<std::mutex> lock(budget_mu_);
    s.video_budget = budget_;
  }
  s.video_hz = s.video_every > 0 ? fps_ / s.video_every : 0;
  s.regions = options_.region_margin != nullptr;
  for (size_t c = 0; c < cameras_; ++c) {
    RecordingSummary::Camera cam;
    cam.name = names_[c];
    cam.ok = counters_[c]->ok;
    cam.dropped = counters_[c]->dropped;
    cam.skipped = counters_[c]->skipped;
    cam.video = writer_->video_frames(static_cast<int>(c));
    cam.regions = writer_->region_frames(static_cast<int>(c));
    s.cameras.push_back(cam);
  }
  return s;
}

void LiveRecorder::Finish() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finished_) return;
    finished_ = true;
    stop_ = true;
  }
  cv_.notify_all();
  if (rows_thread_.joinable()) rows_thread_.join();
  if (probe_thread_.joinable()) probe_thread_.join();
  encoders_stop_ = true;
  for (auto& e : encoders_) {
    e->cv.notify_all();
    if (e->thread.joinable()) e->thread.join();
  }
  SetGate(0);
  if (options_.region_margin) options_.region_margin->store(0);
  if (markers_) markers_->Close();
  writer_->Finish();
}

}  // namespace yubi
