#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <vector>

#include "capture/observation.h"

namespace yubi {

// Per-camera bounded lanes of CameraResults between camera threads and the reconstruction thread.
// Live cameras never wait for the consumer: a full lane drops its oldest result (counted). A finite
// source (a recording replayed, `blocking`) loses nothing: Push waits while its lane is full, so a
// camera runs no further ahead of the consumer than its lane holds. Pop waits for any lane to have
// something.
class ResultQueue {
 public:
  ResultQueue(int cameras, size_t capacity_per_camera, bool blocking = false);

  // From a camera thread. Returns false when a result had to be dropped to make room (a blocking
  // queue drops only after Close).
  bool Push(CameraResult&& r);
  // From the consumer: moves everything queued into *out (appending, per lane in order). Waits up
  // to timeout_ns for the first result; returns the number moved.
  size_t PopAll(int64_t timeout_ns, std::vector<CameraResult>* out);
  // From the consumer: moves each lane's results up to frame id `last_id` into *out (appending,
  // per lane in order); later ones stay (and, blocking, hold their camera back). Waits up to
  // timeout_ns for the first such result; returns the number moved.
  size_t PopThrough(int64_t timeout_ns, uint64_t last_id, std::vector<CameraResult>* out);
  // The frame id of each lane's oldest result, or -1 for an empty lane.
  std::vector<int64_t> FrontIds() const;
  // Wakes a waiting PopAll (for shutdown).
  void Wake();
  // Releases camera threads waiting in a blocking Push (for shutdown): from then on a full lane
  // drops, as a live one does.
  void Close();

  uint64_t dropped(int camera) const;
  // The most results that were ever waiting at once (all lanes).
  size_t peak() const;

 private:
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::condition_variable space_cv_;  // blocking: a lane has room again, or Close
  std::vector<std::deque<CameraResult>> lanes_;
  std::vector<uint64_t> dropped_;
  size_t capacity_;
  size_t queued_ = 0;
  size_t peak_ = 0;
  bool woken_ = false;
  bool blocking_ = false;
  bool closed_ = false;
};

}  // namespace yubi
