#include "capture/result_queue.h"

#include <algorithm>
#include <chrono>

namespace yubi {

ResultQueue::ResultQueue(int cameras, size_t capacity)
    : lanes_(cameras), dropped_(cameras, 0), capacity_(capacity > 0 ? capacity : 1) {}

bool ResultQueue::Push(CameraResult&& r) {
  bool kept_all = true;
  {
    std::lock_guard<std::mutex> lock(mu_);
    auto& lane = lanes_.at(r.camera);
    if (lane.size() >= capacity_) {
      lane.pop_front();
      ++dropped_[r.camera];
      --queued_;
      kept_all = false;
    }
    lane.push_back(std::move(r));
    ++queued_;
    peak_ = std::max(peak_, queued_);
  }
  cv_.notify_one();
  return kept_all;
}

size_t ResultQueue::PopAll(int64_t timeout_ns, std::vector<CameraResult>* out) {
  std::unique_lock<std::mutex> lock(mu_);
  if (queued_ == 0 && !woken_)
    cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), [&] { return queued_ > 0 || woken_; });
  woken_ = false;
  size_t n = 0;
  for (auto& lane : lanes_) {
    while (!lane.empty()) {
      out->push_back(std::move(lane.front()));
      lane.pop_front();
      ++n;
    }
  }
  queued_ = 0;
  return n;
}

void ResultQueue::Wake() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    woken_ = true;
  }
  cv_.notify_all();
}

uint64_t ResultQueue::dropped(int camera) const {
  std::lock_guard<std::mutex> lock(mu_);
  return dropped_.at(camera);
}

size_t ResultQueue::peak() const {
  std::lock_guard<std::mutex> lock(mu_);
  return peak_;
}

}  // namespace yubi
