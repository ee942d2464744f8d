#include "capture/set_gate.h"

#include <algorithm>

namespace yubi {

SetGate::SetGate(int max_lag_frames, int frame_id_bits)
    : max_lag_(std::max(1, max_lag_frames)),
      mask_(frame_id_bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << frame_id_bits) - 1),
      bits_(std::clamp(frame_id_bits, 2, 64)),
      // Cameras are at most a few buffers apart: decisions are kept for far more ids than that.
      slots_(std::max<size_t>(1024, 4 * static_cast<size_t>(max_lag_))) {}

int64_t SetGate::Diff(uint64_t a, uint64_t b) const {
  const uint64_t d = (a - b) & mask_;
  if (bits_ >= 64) return static_cast<int64_t>(d);
  const uint64_t half = uint64_t{1} << (bits_ - 1);
  return d < half ? static_cast<int64_t>(d) : static_cast<int64_t>(d) - (int64_t{1} << bits_);
}

bool SetGate::Admit(uint64_t id) {
  id &= mask_;
  std::lock_guard<std::mutex> lock(mu_);
  Slot& s = slots_[id % slots_.size()];
  if (s.valid && s.id == id) return s.admit;
  if (!started_) {
    started_ = true;
    done_ = (id - 1) & mask_;
    newest_ = done_;
  }
  // In flight: the sets admitted after the newest one finished. None: the consumer waits for work.
  const bool idle = Diff(newest_, done_) <= 0;
  const bool admit = idle || Diff(id, done_) <= max_lag_;
  s = {id, true, admit};
  if (admit) {
    ++admitted_;
    if (Diff(id, newest_) > 0) newest_ = id;
  } else {
    ++dropped_;
  }
  return admit;
}

void SetGate::Done(uint64_t id) {
  id &= mask_;
  std::lock_guard<std::mutex> lock(mu_);
  if (!started_) return;
  if (Diff(id, done_) > 0) done_ = id;
}

void SetGate::Idle() {
  std::lock_guard<std::mutex> lock(mu_);
  if (started_ && Diff(newest_, done_) > 0) done_ = newest_;
}

uint64_t SetGate::dropped() const {
  std::lock_guard<std::mutex> lock(mu_);
  return dropped_;
}

uint64_t SetGate::admitted() const {
  std::lock_guard<std::mutex> lock(mu_);
  return admitted_;
}

}  // namespace yubi
