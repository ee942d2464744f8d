#pragma once

#include <condition_variable>
#include <cstdint>
#include <deque>
#include <mutex>
#include <vector>

#include "capture/observation.h"

namespace yubi {

// Per-camera bounded lanes of CameraResults between camera threads and the reconstruction thread.
// Push never blocks on the consumer: a full lane drops its oldest result (counted). Pop waits for
// any lane to have something.
class ResultQueue {
 public:
  ResultQueue(int cameras, size_t capacity_per_camera);

  // From a camera thread. Returns false when a result had to be dropped to make room.
  bool Push(CameraResult&& r);
  // From the consumer: moves everything queued into *out (appending, per lane in order). Waits up
  // to timeout_ns for the first result; returns the number moved.
  size_t PopAll(int64_t timeout_ns, std::vector<CameraResult>* out);
  // Wakes a waiting PopAll (for shutdown).
  void Wake();

  uint64_t dropped(int camera) const;
  // The most results that were ever waiting at once (all lanes).
  size_t peak() const;

 private:
  mutable std::mutex mu_;
  std::condition_variable cv_;
  std::vector<std::deque<CameraResult>> lanes_;
  std::vector<uint64_t> dropped_;
  size_t capacity_;
  size_t queued_ = 0;
  size_t peak_ = 0;
  bool woken_ = false;
};

}  // namespace yubi
