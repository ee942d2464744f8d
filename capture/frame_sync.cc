#include "capture/frame_sync.h"

#include <cstdlib>

namespace yubi {

FrameSync::FrameSync(int cameras, FrameSyncOptions options)
    : n_(cameras),
      o_(options),
      last_seen_ns_(cameras, 0),
      late_(cameras, 0),
      have_raw_(cameras, false),
      last_raw_(cameras, 0),
      last_ext_(cameras, 0) {}

uint64_t FrameSync::late_total() const {
  uint64_t s = 0;
  for (auto l : late_) s += l;
  return s;
}

int64_t FrameSync::Unwrap(int c, uint64_t raw) {
  const int bits = o_.frame_id_bits;
  const uint64_t mask = bits >= 64 ? ~uint64_t{0} : (uint64_t{1} << bits) - 1;
  raw &= mask;
  if (!have_raw_[c]) {
    have_raw_[c] = true;
    last_raw_[c] = raw;
    last_ext_[c] = static_cast<int64_t>(raw);
    return last_ext_[c];
  }
  const uint64_t fwd = (raw - last_raw_[c]) & mask;
  const uint64_t half = bits >= 64 ? (uint64_t{1} << 63) : (uint64_t{1} << (bits - 1));
  if (fwd < half) {
    last_ext_[c] += static_cast<int64_t>(fwd);
  } else {
    // Behind the last id (a reordered or repeated frame): map it back without moving the counter.
    return last_ext_[c] - static_cast<int64_t>(((last_raw_[c] - raw) & mask));
  }
  last_raw_[c] = raw;
  return last_ext_[c];
}

int FrameSync::Expected(int64_t now_ns) const {
  int e = 0;
  for (int c = 0; c < n_; ++c)
    if (now_ns - last_seen_ns_[c] <= o_.absent_after_ns) ++e;
  return e;
}

int64_t FrameSync::KeyFor(const CameraResult& r, int64_t now_ns) {
  if (o_.mode == FrameSyncOptions::Mode::kFrameId) return Unwrap(r.camera, r.frame_id);
  const int64_t ts = o_.use_device_timestamps && r.device_timestamp_ns >= 0 ? r.device_timestamp_ns
                                                                            : r.arrival_ns;
  // The pending set whose time is closest, if within tolerance and not already holding this camera.
  int64_t best = INT64_MIN;
  int64_t best_d = o_.tolerance_ns + 1;
  for (auto& [key, p] : pending_) {
    const int64_t d = std::llabs(p.set.timestamp_ns - ts);
    if (d < best_d && !p.set.cameras[r.camera]) {
      best = key;
      best_d = d;
    }
  }
  if (best != INT64_MIN) return best;
  return next_ts_key_++;
}

void FrameSync::Add(CameraResult&& r, int64_t now_ns) {
  if (r.camera < 0 || r.camera >= n_) return;
  if (!started_) {
    // At the start every camera is expected.
    for (auto& t : last_seen_ns_) t = now_ns;
    started_ = true;
  }
  last_seen_ns_[r.camera] = now_ns;
  const int64_t key = KeyFor(r, now_ns);
  if (key <= last_emitted_) {
    ++late_[r.camera];
    return;
  }
  auto it = pending_.find(key);
  if (it == pending_.end()) {
    Pending p;
    p.set.frame = key;
    p.set.cameras.resize(n_);
    p.set.timestamp_ns = o_.mode == FrameSyncOptions::Mode::kTimestamp && !o_.use_device_timestamps
                             ? r.arrival_ns
                             : (r.device_timestamp_ns >= 0 ? r.device_timestamp_ns : r.arrival_ns);
    p.first_seen_ns = now_ns;
    it = pending_.emplace(key, std::move(p)).first;
  }
  FrameSet& s = it->second.set;
  if (s.cameras[r.camera]) {
    ++late_[r.camera];  // a duplicate for this camera
    return;
  }
  s.last_arrival_ns = std::max(s.last_arrival_ns, r.arrival_ns);
  s.cameras[r.camera] = std::move(r);
  ++s.present;
}

void FrameSync::Emit(std::map<int64_t, Pending>::iterator it, std::vector<FrameSet>* out) {
  last_emitted_ = it->first;
  if (!it->second.set.complete()) ++incomplete_sets_;
  out->push_back(std::move(it->second.set));
  pending_.erase(it);
}

void FrameSync::Collect(int64_t now_ns, std::vector<FrameSet>* out) {
  const int expected = Expected(now_ns);
  // Newest complete set: everything older than it is not going to be completed in order.
  int64_t newest_complete = INT64_MIN;
  for (auto& [key, p] : pending_) {
    p.set.expected = std::max(expected, 1);
    if (p.set.present >= p.set.expected) newest_complete = key;
  }
  while (!pending_.empty()) {
    auto it = pending_.begin();
    const Pending& p = it->second;
    const bool done = p.set.present >= p.set.expected;
    const bool overdue = now_ns - p.first_seen_ns >= o_.deadline_ns;
    const bool overtaken = it->first < newest_complete;
    const bool overflow = pending_.size() > o_.max_pending;
    if (!(done || overdue || overtaken || overflow)) break;
    Emit(it, out);
  }
}

void FrameSync::Flush(std::vector<FrameSet>* out) {
  while (!pending_.empty()) Emit(pending_.begin(), out);
}

}  // namespace yubi
