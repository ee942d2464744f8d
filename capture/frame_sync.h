#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <vector>

#include "capture/observation.h"

namespace yubi {

// A group of per-camera results taken at the same instant.
struct FrameSet {
  int64_t frame = 0;              // frame-set number (the unwrapped frame id in id mode)
  int64_t timestamp_ns = 0;       // earliest device timestamp (or arrival time) of its members
  int64_t last_arrival_ns = 0;    // arrival of its last member: latency is measured from here
  std::vector<std::optional<CameraResult>> cameras;  // [camera]
  int present = 0;
  int expected = 0;               // cameras that were being waited for
  bool complete() const { return present >= expected; }
};

struct FrameSyncOptions {
  enum class Mode { kFrameId, kTimestamp };
  Mode mode = Mode::kFrameId;
  int frame_id_bits = 64;             // counters wrap at 2^bits (16 for GigE Vision block ids)
  int64_t tolerance_ns = 2000000;     // timestamp mode: members within this of the set's first
  bool use_device_timestamps = false; // timestamp mode: device clocks (synchronised) or arrival
  int64_t deadline_ns = 20000000;     // a set waits at most this long after its first member
  int64_t absent_after_ns = 250000000;  // a camera silent this long is not waited for
  size_t max_pending = 64;            // bound on sets waiting (oldest emitted when exceeded)
};

// Groups per-camera results into frame sets, by frame id (synchronised rigs, synthetic, playback)
// or by timestamp (free-running cameras). A late or missing camera does not hold the others past
// the deadline: the set goes out incomplete. A result for a set already emitted counts as late.
// Single-threaded: the reconstruction thread owns it.
class FrameSync {
 public:
  FrameSync(int cameras, FrameSyncOptions options);

  // Adds one result; `now_ns` is the consumer's clock.
  void Add(CameraResult&& r, int64_t now_ns);
  // Emits every set that is complete, past its deadline, or pushed out; in frame order.
  void Collect(int64_t now_ns, std::vector<FrameSet>* out);
  // Emits everything still pending (at the end of a finite source).
  void Flush(std::vector<FrameSet>* out);

  uint64_t late(int camera) const { return late_[camera]; }
  uint64_t late_total() const;
  uint64_t incomplete_sets() const { return incomplete_sets_; }
  // The unwrapped frame id of a raw id from this camera (id mode).
  int64_t Unwrap(int camera, uint64_t raw);

 private:
  struct Pending {
    FrameSet set;
    int64_t first_seen_ns = 0;
  };
  int Expected(int64_t now_ns) const;
  void Emit(std::map<int64_t, Pending>::iterator it, std::vector<FrameSet>* out);
  int64_t KeyFor(const CameraResult& r, int64_t now_ns);

  int n_;
  FrameSyncOptions o_;
  std::map<int64_t, Pending> pending_;
  std::vector<int64_t> last_seen_ns_;
  std::vector<uint64_t> late_;
  std::vector<bool> have_raw_;
  std::vector<uint64_t> last_raw_;
  std::vector<int64_t> last_ext_;
  int64_t last_emitted_ = INT64_MIN;
  int64_t next_ts_key_ = 0;
  uint64_t incomplete_sets_ = 0;
  bool started_ = false;
};

}  // namespace yubi
