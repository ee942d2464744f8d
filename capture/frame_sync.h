#pragma once

#include <cstdint>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "capture/observation.h"

namespace yubi {

// A group of per-camera results taken at the same instant.
struct FrameSet {
  int64_t frame = 0;  // frame-set number (the unwrapped frame id in id mode)
  // Timestamp mode: the earliest device timestamp (or arrival time) of its members, the set's
  // common time (with `interpolate`, every member's blobs are moved to it). Id mode: the first
  // member's.
  int64_t timestamp_ns = 0;
  int64_t last_arrival_ns = 0;  // arrival of its last member: latency is measured from here
  std::vector<std::optional<CameraResult>> cameras;  // [camera]
  int present = 0;
  int expected = 0;  // cameras that were being waited for
  // Whole frame sets the source dropped (overload) since it started, up to this one's hand-out.
  uint64_t dropped_sets = 0;
  bool complete() const { return present >= expected; }
};

struct FrameSyncOptions {
  enum class Mode { kFrameId, kTimestamp };
  Mode mode = Mode::kFrameId;
  int frame_id_bits = 64;              // counters wrap at 2^bits (16 for GigE Vision block ids)
  int64_t tolerance_ns = 2000000;      // timestamp mode: a set's members lie within this span
  bool use_device_timestamps = false;  // timestamp mode: device clocks (synchronised) or arrival
  // Timestamp mode: each camera's blobs are moved to the set's time, linearly between the camera's
  // previous frame and this one (blobs matched by nearest neighbour), for cameras that are not
  // triggered together.
  bool interpolate = false;
  double interpolate_match_px = 30;           // farthest a blob moves between consecutive frames
  int64_t interpolate_max_gap_ns = 50000000;  // no interpolation across a longer gap (drops)
  int64_t deadline_ns = 20000000;       // a set waits at most this long after its first member
  int64_t absent_after_ns = 250000000;  // a camera silent this long is not waited for
  size_t max_pending = 64;              // bound on sets waiting (oldest emitted when exceeded)

  std::string Check() const;  // names the first bad field, or "" (util/check.h)
};

// Camera blobs at time t, from the same camera's blobs at t_a (`a`) and t_b (`b`), t_a < t_b:
// each blob of the frame nearer in time to t is paired with its mutual nearest neighbour in the
// other frame (within match_px, and clearly nearer than the next candidate) and moved linearly to
// t; blobs without a partner are kept where they are (or left out, with !keep_unmatched). t outside
// [t_a, t_b] extrapolates.
void InterpolateObservations(const std::vector<Observation>& a, int64_t t_a,
                             const std::vector<Observation>& b, int64_t t_b, int64_t t,
                             double match_px, std::vector<Observation>* out,
                             bool keep_unmatched = true);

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
  // Id mode, a finite source: emits, in order, every pending set up to frame `last` (every camera
  // has delivered past it or ended, so no member is still to come), whatever its deadline.
  void EmitThrough(int64_t last, std::vector<FrameSet>* out);

  uint64_t late(int camera) const { return late_[camera]; }
  uint64_t late_total() const;
  uint64_t incomplete_sets() const { return incomplete_sets_; }
  size_t pending() const { return pending_.size(); }  // sets waiting for members
  // The unwrapped frame id of a raw id from this camera (id mode).
  int64_t Unwrap(int camera, uint64_t raw);

 private:
  struct Previous {  // a camera's frame before the one in a set (interpolation)
    int64_t timestamp_ns = -1;
    std::vector<Observation> blobs;
  };
  struct Pending {
    FrameSet set;
    int64_t first_seen_ns = 0;
    int64_t last_ts_ns = 0;          // timestamp mode: the latest member's time
    std::vector<Previous> previous;  // [camera], with interpolate
  };
  int64_t TimeOf(const CameraResult& r) const;
  void Interpolate(Pending* p) const;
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
  std::vector<Previous> last_frame_;  // [camera] its latest result (interpolate)
  int64_t last_emitted_ = INT64_MIN;
  int64_t last_emitted_first_ts_ = INT64_MIN, last_emitted_last_ts_ = INT64_MIN;
  std::vector<bool> last_emitted_cameras_;
  int64_t next_ts_key_ = 0;
  uint64_t incomplete_sets_ = 0;
  bool started_ = false;
};

}  // namespace yubi
