#pragma once

#include <algorithm>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <vector>

namespace yubi {

// One camera's grey image, downscaled by an integer factor (each pixel the mean of scale × scale).
struct CameraImage {
  int camera = 0;
  uint64_t frame_id = 0;
  int width = 0, height = 0;  // of the copy
  int scale = 1;  // the camera's own size is width × scale by height × scale (or less)
  std::vector<uint8_t> pixels;
};

// Grey images the cameras' threads copy while someone asks for them (the viewer's camera views):
// per camera a count of requests, and the newest copy. A camera thread asks Wanted() per frame (one
// relaxed atomic load when no one asks) and copies at most one frame per min_interval_ns; a reader
// takes the copies from another thread, so encoding them never runs on a camera's thread.
class CameraImageTap {
 public:
  explicit CameraImageTap(int cameras, int64_t min_interval_ns = 500000000, int max_width = 640)
      : min_interval_ns_(min_interval_ns),
        max_width_(std::max(1, max_width)),
        requests_(static_cast<size_t>(std::max(0, cameras))),
        last_ns_(requests_.size()),
        latest_(requests_.size()) {
    for (auto& r : requests_) r.store(0);
    for (auto& l : last_ns_) l.store(0);
  }
  int cameras() const { return static_cast<int>(requests_.size()); }

  // A reader starts (+1) or stops (-1) wanting camera's images; false for no such camera.
  bool Request(int camera, int delta) {
    if (camera < 0 || camera >= cameras()) return false;
    requests_[static_cast<size_t>(camera)].fetch_add(delta, std::memory_order_relaxed);
    return true;
  }
  int requests(int camera) const {
    return camera >= 0 && camera < cameras()
               ? requests_[static_cast<size_t>(camera)].load(std::memory_order_relaxed)
               : 0;
  }

  // On camera's thread: whether to copy the frame it has at now_ns (and, if so, it is due again
  // min_interval_ns later).
  bool Wanted(int camera, int64_t now_ns) {
    if (camera < 0 || camera >= cameras() ||
        requests_[static_cast<size_t>(camera)].load(std::memory_order_relaxed) <= 0)
      return false;
    std::atomic<int64_t>& last = last_ns_[static_cast<size_t>(camera)];
    if (last.load(std::memory_order_relaxed) != 0 &&
        now_ns - last.load(std::memory_order_relaxed) < min_interval_ns_)
      return false;
    last.store(now_ns, std::memory_order_relaxed);
    return true;
  }

  // On camera's thread: copies (downscaled to at most max_width wide) and makes it the newest.
  void Put(int camera, uint64_t frame_id, const uint8_t* pixels, int width, int height,
           int stride) {
    if (camera < 0 || camera >= cameras() || !pixels || width <= 0 || height <= 0) return;
    auto img = std::make_shared<CameraImage>();
    img->camera = camera;
    img->frame_id = frame_id;
    img->scale = (width + max_width_ - 1) / max_width_;
    const int s = img->scale;
    img->width = width / s;
    img->height = height / s;
    img->pixels.resize(static_cast<size_t>(img->width) * img->height);
    for (int y = 0; y < img->height; ++y)
      for (int x = 0; x < img->width; ++x) {
        unsigned sum = 0;
        for (int dy = 0; dy < s; ++dy) {
          const uint8_t* row = pixels + static_cast<size_t>(y * s + dy) * stride + x * s;
          for (int dx = 0; dx < s; ++dx) sum += row[dx];
        }
        img->pixels[static_cast<size_t>(y) * img->width + x] =
            static_cast<uint8_t>(sum / static_cast<unsigned>(s * s));
      }
    {
      std::lock_guard<std::mutex> lock(mu_);
      latest_[static_cast<size_t>(camera)].swap(img);
      ++seq_;
    }
    cv_.notify_all();
  }

  // The copies newer than *seq (which it updates), waiting up to timeout_ns for one; each camera's
  // newest only, and taken (a second call does not see it again).
  std::vector<std::shared_ptr<const CameraImage>> Take(uint64_t* seq, int64_t timeout_ns) {
    std::vector<std::shared_ptr<const CameraImage>> out;
    std::unique_lock<std::mutex> lock(mu_);
    cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns),
                 [&] { return closed_ || seq_ > *seq; });
    *seq = seq_;
    for (auto& l : latest_)
      if (l) out.push_back(std::move(l));
    return out;
  }
  // Wakes a reader waiting in Take.
  void Wake() {
    {
      std::lock_guard<std::mutex> lock(mu_);
      closed_ = true;
    }
    cv_.notify_all();
  }

 private:
  const int64_t min_interval_ns_;
  const int max_width_;
  std::vector<std::atomic<int>> requests_;
  std::vector<std::atomic<int64_t>> last_ns_;
  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::shared_ptr<CameraImage>> latest_;
  uint64_t seq_ = 0;
  bool closed_ = false;
};

}  // namespace yubi
