#include "capture/result_queue.h"

#include <algorithm>
#include <chrono>

namespace yubi {

ResultQueue::ResultQueue(int cameras, size_t capacity, bool blocking)
    : lanes_(cameras),
      dropped_(cameras, 0),
      capacity_(capacity > 0 ? capacity : 1),
      blocking_(blocking) {}

bool ResultQueue::Push(CameraResult&& r) {
  bool kept_all = true;
  {
    std::unique_lock<std::mutex> lock(mu_);
    auto& lane = lanes_.at(r.camera);
    if (blocking_) space_cv_.wait(lock, [&] { return lane.size() < capacity_ || closed_; });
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
  lock.unlock();
  if (blocking_) space_cv_.notify_all();
  return n;
}

size_t ResultQueue::PopThrough(int64_t timeout_ns, uint64_t last_id,
                               std::vector<CameraResult>* out) {
  std::unique_lock<std::mutex> lock(mu_);
  auto ready = [&] {
    for (const auto& lane : lanes_)
      if (!lane.empty() && lane.front().frame_id <= last_id) return true;
    return false;
  };
  if (!ready() && !woken_)
    cv_.wait_for(lock, std::chrono::nanoseconds(timeout_ns), [&] { return ready() || woken_; });
  woken_ = false;
  size_t n = 0;
  for (auto& lane : lanes_) {
    while (!lane.empty() && lane.front().frame_id <= last_id) {
      out->push_back(std::move(lane.front()));
      lane.pop_front();
      ++n;
    }
  }
  queued_ -= n;
  lock.unlock();
  if (blocking_ && n > 0) space_cv_.notify_all();
  return n;
}

std::vector<int64_t> ResultQueue::FrontIds() const {
  std::lock_guard<std::mutex> lock(mu_);
  std::vector<int64_t> ids;
  for (const auto& lane : lanes_)
    ids.push_back(lane.empty() ? -1 : static_cast<int64_t>(lane.front().frame_id));
  return ids;
}

void ResultQueue::Wake() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    woken_ = true;
  }
  cv_.notify_all();
}

void ResultQueue::Close() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    closed_ = true;
  }
  space_cv_.notify_all();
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
