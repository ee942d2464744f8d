#include "sim/synthetic_camera.h"

#include <time.h>

#include <cmath>
#include <thread>

namespace yubi {

SyntheticCamera::SyntheticCamera(std::shared_ptr<const SyntheticWorld> world, int rig_camera,
                                 SyntheticCameraOptions options)
    : Camera(world->rig().cameras.at(rig_camera).name),
      world_(std::move(world)),
      cam_(rig_camera),
      options_(options) {}

SyntheticCamera::~SyntheticCamera() { Close(); }

double SyntheticCamera::Elapsed() const {
  const double t = first_start_ns_ < 0 ? 0.0 : (MonotonicNs() - first_start_ns_) * 1e-9;
  const double every = options_.faults.repeat_every_s;
  return every > 0 ? std::fmod(t, every) : t;
}

Status SyntheticCamera::DoOpen() { return Status::Ok(); }

Status SyntheticCamera::DoConfigure(const CameraSettings& settings) {
  const PinholeCamera& c = world_->rig().cameras[cam_];
  if ((settings.width != 0 && settings.width != c.width) ||
      (settings.height != 0 && settings.height != c.height))
    return Status::Error(name_ + ": synthetic camera is " + std::to_string(c.width) + "x" +
                         std::to_string(c.height) + ", cannot deliver " +
                         std::to_string(settings.width) + "x" + std::to_string(settings.height));
  if (settings.format != PixelFormat::kMono8)
    return Status::Error(name_ + ": synthetic camera delivers Mono8 only, not " +
                         PixelFormatName(settings.format));
  actual_ = settings;
  actual_.width = c.width;
  actual_.height = c.height;
  actual_.fps = world_->fps();
  const size_t pixels = static_cast<size_t>(c.width) * c.height;
  const int n = std::max(2, options_.prerender > 0 ? options_.prerender : settings.buffer_count);
  pool_.assign(n, std::vector<uint8_t>(pixels));
  prerendered_ids_.clear();
  if (options_.prerender > 0) {
    for (int i = 0; i < n; ++i) {
      const FrameTruth t = world_->Truth(i, cam_);
      world_->Render(cam_, t, pool_[i].data(), c.width);
    }
  }
  return Status::Ok();
}

Status SyntheticCamera::DoStart() {
  const int64_t now = MonotonicNs();
  const int64_t epoch = options_.epoch ? options_.epoch->load() : options_.epoch_ns;
  if (first_start_ns_ < 0) first_start_ns_ = epoch >= 0 ? epoch : now;
  // Frame numbers follow the fault clock, so a camera that comes back rejoins the others' frames.
  next_frame_ = std::max<int64_t>(
      0, static_cast<int64_t>(std::ceil((now - first_start_ns_) * 1e-9 * world_->fps())));
  start_ns_ = first_start_ns_;
  return Status::Ok();
}

GrabStatus SyntheticCamera::DoGrab(int timeout_ms, Frame* frame) {
  const SyntheticFaults& f = options_.faults;
  if (f.unplugged && f.unplugged->load()) return GrabStatus::kLost;
  const double t = Elapsed();
  if (f.unplug_at_s >= 0 && t >= f.unplug_at_s && t < f.unplug_at_s + f.unplug_for_s)
    return GrabStatus::kLost;
  if (f.stall_at_s >= 0 && t >= f.stall_at_s && t < f.stall_at_s + f.stall_for_s) {
    std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
    return GrabStatus::kTimeout;
  }
  if (options_.paced) {
    // A camera whose reader falls behind does not hold its frames without limit: once its buffers
    // are full, the frames not taken are lost and the ids skip to the newest, as a real camera's.
    const int64_t newest =
        static_cast<int64_t>(std::floor((MonotonicNs() - start_ns_) * 1e-9 * world_->fps()));
    if (newest - next_frame_ >= std::max(2, actual_.buffer_count)) next_frame_ = newest;
  }
  // Skip the frames this camera drops.
  const FrameTruth* truth_ptr = nullptr;
  FrameTruth truth;
  while (true) {
    if (options_.prerender > 0) {
      if (world_->options().render.drop_probability > 0 &&
          world_->Truth(WorldFrame(next_frame_), cam_).dropped[cam_]) {
        ++next_frame_;
        continue;
      }
      break;
    }
    truth = world_->Truth(WorldFrame(next_frame_), cam_);
    if (truth.dropped[cam_]) {
      ++next_frame_;
      continue;
    }
    truth_ptr = &truth;
    break;
  }
  if (options_.paced) {
    const int64_t due = start_ns_ + world_->CameraTimeNs(cam_, next_frame_);
    const int64_t now = MonotonicNs();
    if (due - now > static_cast<int64_t>(timeout_ms) * 1000000) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return GrabStatus::kTimeout;
    }
    if (due > now) {
      timespec ts{static_cast<time_t>(due / 1000000000), static_cast<long>(due % 1000000000)};
      clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &ts, nullptr);
    }
  }
  const PinholeCamera& c = world_->rig().cameras[cam_];
  uint8_t* buf;
  if (options_.prerender > 0) {
    buf = pool_[next_frame_ % pool_.size()].data();
  } else {
    buf = pool_[next_buffer_].data();
    next_buffer_ = (next_buffer_ + 1) % pool_.size();
    world_->Render(cam_, *truth_ptr, buf, c.width);
  }
  frame->camera = index_;
  frame->frame_id = static_cast<uint64_t>(next_frame_);
  frame->device_timestamp_ns = world_->CameraTimeNs(cam_, next_frame_);
  frame->arrival_ns = MonotonicNs();
  frame->width = c.width;
  frame->height = c.height;
  frame->stride = c.width;
  frame->pixels = buf;
  ++next_frame_;
  return GrabStatus::kFrame;
}

Status SyntheticCamera::DoStop() { return Status::Ok(); }

void SyntheticCamera::DoClose() { pool_.clear(); }

Status SyntheticCamera::DoReopen(const CameraSettings&) {
  const SyntheticFaults& f = options_.faults;
  const double t = Elapsed();
  if ((f.unplugged && f.unplugged->load()) ||
      (f.unplug_at_s >= 0 && t < f.unplug_at_s + f.unplug_for_s))
    return Status::Error(name_ + ": not there (unplugged)");
  return Status::Ok();
}

}  // namespace yubi
