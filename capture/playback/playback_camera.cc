#include "capture/playback/playback_camera.h"

#include <time.h>

#include <cstdio>

#include "util/error.h"

namespace yubi {

PlaybackCamera::PlaybackCamera(std::shared_ptr<const RecordingReader> recording, int camera,
                               PlaybackOptions options)
    : Camera(recording->info().cameras.at(camera).name),
      rec_(std::move(recording)),
      cam_(camera),
      options_(options) {}

PlaybackCamera::~PlaybackCamera() { Close(); }

Status PlaybackCamera::DoOpen() {
  if (const std::string p = options_.Check(); !p.empty())
    return Status::Error(name() + ": playback: " + p);
  const auto& c = rec_->info().cameras[cam_];
  if (options_.from_regions) {
    try {
      regions_ = std::make_unique<RegionReader>(rec_->OpenRegions(cam_));
    } catch (const std::exception& e) {
      return Status::Error(name_ + ": " + e.what());
    }
    rows_.clear();
    for (const FrameRow& r : rec_->rows())
      if (r.camera == cam_) rows_.push_back(r);
    next_row_ = 0;
    have_next_region_ = false;
    region_.boxes.clear();
    return Status::Ok();
  }
  if (options_.from_blobs) {
    if (!rec_->has_blobs())
      return Status::Error(name_ + ": the recording " + rec_->dir() +
                           " has no blobs.csv to replay");
    try {
      blobs_ = rec_->ReadBlobsShared();
    } catch (const std::exception& e) {
      return Status::Error(name_ + ": " + e.what());
    }
    rows_.clear();
    for (const FrameRow& r : rec_->rows())
      if (r.camera == cam_) rows_.push_back(r);
    next_row_ = 0;
    return Status::Ok();
  }
  if (c.video.empty())
    return Status::Error(name_ + ": the recording " + rec_->dir() + " has no video of this camera");
  try {
    stream_ = std::make_unique<RecordingReader::CameraStream>(
        rec_->OpenCamera(cam_, options_.decode_threads));
  } catch (const std::exception& e) {
    return Status::Error(name_ + ": " + e.what());
  }
  return Status::Ok();
}

Status PlaybackCamera::DoConfigure(const CameraSettings& settings) {
  const auto& c = rec_->info().cameras[cam_];
  actual_ = settings;
  actual_.width = c.width;
  actual_.height = c.height;
  actual_.format = PixelFormat::kMono8;
  actual_.fps = rec_->info().fps;
  if (!options_.from_blobs) image_.assign(static_cast<size_t>(c.width) * c.height, 0);
  return Status::Ok();
}

Status PlaybackCamera::DoStart() {
  start_ns_ = MonotonicNs();
  first_ts_ = -1;
  return Status::Ok();
}

GrabStatus PlaybackCamera::DoGrab(int timeout_ms, Frame* frame) {
  FrameRow row;
  while (true) {
    bool got;
    if (options_.from_regions) {
      got = next_row_ < rows_.size();
      if (got) {
        row = rows_[next_row_++];
        try {
          // A frame whose regions did not reach the disk (a crash) is not replayed.
          row.ok = row.ok && RegionsFor(row);
        } catch (const std::exception& e) {
          end_error_ = name_ + ": replay ended early: " + e.what();
          return GrabStatus::kEnd;  // damaged regions end the replay of this camera
        }
      }
    } else if (options_.from_blobs) {
      got = next_row_ < rows_.size();
      if (got) row = rows_[next_row_++];
    } else {
      try {
        got = stream_->Next(&row, &image_);
      } catch (const std::exception& e) {
        // A damaged or cut video ends the replay of this camera (read as it is, the recording
        // skips its damaged images instead), said with the file and frame.
        std::fprintf(stderr, "%s: replay ends: %s\n", name_.c_str(), e.what());
        end_error_ = name_ + ": replay ended early: " + e.what();
        return GrabStatus::kEnd;
      }
    }
    if (!got) {
      if (!options_.loop) return GrabStatus::kEnd;
      ++loops_;
      if (options_.from_regions) {
        next_row_ = 0;
        have_next_region_ = false;
        try {
          regions_ = std::make_unique<RegionReader>(rec_->OpenRegions(cam_));
        } catch (const std::exception&) {
          return GrabStatus::kEnd;
        }
      } else if (options_.from_blobs) {
        next_row_ = 0;
      } else {
        try {
          stream_ = std::make_unique<RecordingReader::CameraStream>(
              rec_->OpenCamera(cam_, options_.decode_threads));
        } catch (const std::exception&) {
          return GrabStatus::kEnd;  // the video went away between loops
        }
      }
      start_ns_ = MonotonicNs();
      first_ts_ = -1;
      continue;
    }
    if (row.ok) break;
  }
  if (first_ts_ < 0) first_ts_ = row.timestamp_ns;
  if (options_.paced) {
    const int64_t due = start_ns_ + (row.timestamp_ns - first_ts_);
    if (due > MonotonicNs()) {
      timespec ts{static_cast<time_t>(due / 1000000000), static_cast<long>(due % 1000000000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    }
  }
  const auto& c = rec_->info().cameras[cam_];
  frame->camera = index_;
  frame->frame_id = static_cast<uint64_t>(row.frame + loops_ * rec_->frame_count());
  frame->device_timestamp_ns = row.timestamp_ns;
  frame->arrival_ns = MonotonicNs();
  frame->width = c.width;
  frame->height = c.height;
  if (options_.from_blobs) {
    frame->stride = 0;
    frame->pixels = nullptr;
    frame->observations =
        static_cast<size_t>(row.frame) < blobs_->size() ? &(*blobs_)[row.frame][cam_] : &empty_;
  } else {
    frame->stride = c.width;
    frame->pixels = image_.data();
    frame->observations = nullptr;
  }
  frame->given_background = options_.from_regions;
  if (options_.from_regions) {
    frame->background = region_.background;
    frame->noise = region_.noise;
  }
  return GrabStatus::kFrame;
}

bool PlaybackCamera::RegionsFor(const FrameRow& row) {
  while (true) {
    if (!have_next_region_) {
      have_next_region_ = regions_->Next(&next_region_);
      if (!have_next_region_) return false;
    }
    if (next_region_.frame > row.frame) return false;
    have_next_region_ = false;
    if (next_region_.frame < row.frame) continue;  // a frame without a row (cut rows)
    const auto& c = rec_->info().cameras[cam_];
    region_.Clear(image_.data(), c.width, c.height, c.width, 0);
    std::swap(region_, next_region_);
    if (!region_.Paint(image_.data(), c.width, c.height, c.width))
      throw InputError(regions_->path() + ": frame " + std::to_string(row.frame) +
                       ": regions do not fit the image");
    return true;
  }
}

Status PlaybackCamera::DoStop() { return Status::Ok(); }

void PlaybackCamera::DoClose() { stream_.reset(); }

}  // namespace yubi
