#include "server/recorder.h"

namespace yubi {
namespace {
constexpr size_t kMaxQueuedImages = 64;   // sets with images waiting for the encoder
constexpr size_t kMaxQueuedSets = 20000;  // sets of 2-D observations waiting for the disk
}  // namespace

LiveRecorder::LiveRecorder(const std::string& dir, const Rig& rig, double fps,
                           const std::string& marker_set, bool video, const std::string& config_path)
    : dir_(dir), video_(video), cameras_(rig.cameras.size()) {
  SessionInfo info;
  info.fps = fps;
  for (const auto& c : rig.cameras) info.cameras.push_back({c.name, c.width, c.height, ""});
  info.rig = rig;
  info.marker_set = marker_set;
  info.source["kind"] = "live";
  if (!config_path.empty()) info.source["config"] = config_path;
  RecordingWriterOptions wo;
  wo.video = video;
  wo.codec = VideoCodec::kFfv1;
  writer_ = std::make_unique<RecordingWriter>(dir, info, wo);
  MarkersCsvOptions mo;
  mo.filled_column = true;
  markers_ = std::make_unique<MarkersCsvWriter>(dir + "/markers.csv", mo);
  thread_ = std::thread([this] { Run(); });
}

LiveRecorder::~LiveRecorder() {
  try {
    Finish();
  } catch (...) {
  }
}

void LiveRecorder::Add(FrameSet&& set, const MarkerFrame& markers) {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (stop_) return;
    if (queue_.size() >= kMaxQueuedSets) {
      ++dropped_sets_;
      return;
    }
    bool has_images = false;
    for (auto& c : set.cameras) has_images = has_images || (c && c->image);
    if (has_images && (!video_ || queued_images_ >= kMaxQueuedImages)) {
      for (auto& c : set.cameras)
        if (c && c->image) {
          c->image.reset();
          if (video_) ++dropped_images_;
        }
      has_images = false;
    }
    if (has_images) ++queued_images_;
    queue_.push_back({std::move(set), markers});
  }
  cv_.notify_one();
}

void LiveRecorder::Write(Item& item) {
  FrameSet& s = item.set;
  if (first_frame_ < 0) first_frame_ = s.frame;
  const int64_t frame = s.frame - first_frame_;
  if (frame <= last_written_) return;
  last_written_ = frame;
  std::vector<RecordingWriter::CameraFrame> frames(cameras_);
  for (size_t c = 0; c < cameras_; ++c) {
    const auto& r = s.cameras[c];
    frames[c].dropped = !r || (video_ && !r->image);
    frames[c].timestamp_ns =
        r ? (r->device_timestamp_ns >= 0 ? r->device_timestamp_ns : r->arrival_ns) : s.timestamp_ns;
    if (!frames[c].dropped && video_) {
      frames[c].image = r->image->data();
      frames[c].width = r->width;
      frames[c].height = r->height;
      frames[c].stride = r->width;
    }
  }
  writer_->WriteFrameSet(frame, frames);
  for (size_t c = 0; c < cameras_; ++c)
    if (s.cameras[c]) writer_->WriteBlobs(frame, static_cast<int>(c), s.cameras[c]->blobs);
  MarkerFrame m = item.markers;
  m.frame = frame;
  markers_->Write(m);
  ++frames_;
}

void LiveRecorder::Run() {
  while (true) {
    Item item;
    {
      std::unique_lock<std::mutex> lock(mu_);
      cv_.wait(lock, [&] { return stop_ || !queue_.empty(); });
      if (queue_.empty()) return;
      item = std::move(queue_.front());
      queue_.pop_front();
      bool had_images = false;
      for (auto& c : item.set.cameras) had_images = had_images || (c && c->image);
      if (had_images) --queued_images_;
    }
    try {
      Write(item);
    } catch (const std::exception& e) {
      // The recording cannot go on (a full disk, a frame that does not fit it): what is written
      // stays readable, the live session is not touched, and the reason is kept for status.
      std::lock_guard<std::mutex> lock(mu_);
      error_ = e.what();
      stop_ = true;
      queue_.clear();
      queued_images_ = 0;
      return;
    }
  }
}

std::string LiveRecorder::error() const {
  std::lock_guard<std::mutex> lock(mu_);
  return error_;
}

void LiveRecorder::Finish() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    if (finished_) return;
    finished_ = true;
    stop_ = true;
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
  markers_->Close();
  writer_->Finish();
}

}  // namespace yubi
