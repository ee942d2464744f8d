#pragma once

#include <cstdint>
#include <mutex>
#include <vector>

namespace yubi {

// Admission of whole frame sets when the consumer falls behind (frame-id sync only). Every camera
// thread asks Admit(id) before it spends time on frame `id`; the first camera to ask decides for
// all, so a frame set is either processed by every camera or by none. A set is turned away while
// more than `max_lag_frames` frame numbers separate it from the newest set the consumer has
// finished (Done), unless the consumer has nothing in flight: the work between cameras and
// consumer, and with it the latency, stays bounded whatever the load. Thread-safe.
class SetGate {
 public:
  // `frame_id_bits`: the cameras' counters wrap at 2^bits (as FrameSyncOptions::frame_id_bits).
  SetGate(int max_lag_frames, int frame_id_bits = 64);

  // From a camera thread: whether frame set `id` is to be processed.
  bool Admit(uint64_t id);
  // From the consumer: frame set `id` (unwrapped or raw) is finished (handed on or dropped).
  void Done(uint64_t id);
  // From the consumer: nothing is in flight (no result queued, no set pending), so every set
  // admitted so far has been dealt with.
  void Idle();

  uint64_t dropped() const;   // frame sets turned away
  uint64_t admitted() const;  // frame sets let through
  int max_lag_frames() const { return max_lag_; }

 private:
  int64_t Diff(uint64_t a, uint64_t b) const;  // a − b on the wrapping counter

  struct Slot {
    uint64_t id = 0;
    bool valid = false, admit = false;
  };
  mutable std::mutex mu_;
  int max_lag_;
  uint64_t mask_;
  int bits_;
  std::vector<Slot> slots_;  // decisions by id, for the cameras that ask after the first
  bool started_ = false;
  uint64_t done_ = 0;    // newest set the consumer finished
  uint64_t newest_ = 0;  // newest set admitted
  uint64_t dropped_ = 0, admitted_ = 0;
};

}  // namespace yubi
