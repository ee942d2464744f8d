#include "capture/frame_sync.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>

#include "util/check.h"
#include "util/error.h"

namespace yubi {
namespace {

// Index of the observation of `set` nearest to `o` (−1 when empty), with its distance and the
// distance to the next nearest (infinite when there is none).
int Nearest(const Observation& o, const std::vector<Observation>& set, double* d1, double* d2) {
  int best = -1;
  double b1 = 1e300, b2 = 1e300;
  for (size_t k = 0; k < set.size(); ++k) {
    const double dx = set[k].x - o.x, dy = set[k].y - o.y;
    const double d = dx * dx + dy * dy;
    if (d < b1) {
      b2 = b1;
      b1 = d;
      best = static_cast<int>(k);
    } else if (d < b2) {
      b2 = d;
    }
  }
  *d1 = std::sqrt(b1);
  *d2 = std::sqrt(b2);
  return best;
}

}  // namespace

void InterpolateObservations(const std::vector<Observation>& a, int64_t t_a,
                             const std::vector<Observation>& b, int64_t t_b, int64_t t,
                             double match_px, std::vector<Observation>* out, bool keep_unmatched) {
  const bool base_is_b = 2 * (t - t_a) > (t_b - t_a);
  const std::vector<Observation>& base = base_is_b ? b : a;
  const std::vector<Observation>& other = base_is_b ? a : b;
  out->clear();
  const double w = t_b > t_a ? static_cast<double>(t - t_a) / static_cast<double>(t_b - t_a) : 0.0;
  // A pair must be unambiguous: the next candidate clearly farther than the partner.
  constexpr double kRatio = 1.5;
  for (size_t i = 0; i < base.size(); ++i) {
    double d1, d2, e1, e2;
    const int j = t_b > t_a ? Nearest(base[i], other, &d1, &d2) : -1;
    if (j < 0 || d1 > match_px || d2 < kRatio * d1 ||
        Nearest(other[j], base, &e1, &e2) != static_cast<int>(i) || e2 < kRatio * e1) {
      if (keep_unmatched) out->push_back(base[i]);
      continue;
    }
    const Observation& oa = base_is_b ? other[j] : base[i];
    const Observation& ob = base_is_b ? base[i] : other[j];
    Observation o = base[i];
    o.x = static_cast<float>(oa.x + w * (ob.x - oa.x));
    o.y = static_cast<float>(oa.y + w * (ob.y - oa.y));
    out->push_back(o);
  }
}

std::string FrameSyncOptions::Check() const {
  return check::First(
      {check::Range("frame_id_bits", frame_id_bits, 8, 64),
       check::Range("tolerance_ns", static_cast<double>(tolerance_ns), 0, 1e10),
       check::Range("interpolate_match_px", interpolate_match_px, 0.5, 1000),
       check::Range("interpolate_max_gap_ns", static_cast<double>(interpolate_max_gap_ns), 0, 1e12),
       check::Range("deadline_ns", static_cast<double>(deadline_ns), 0, 1e12),
       check::Range("absent_after_ns", static_cast<double>(absent_after_ns), 0, 1e13),
       check::That(max_pending >= 1, "max_pending must be at least 1")});
}

FrameSync::FrameSync(int cameras, FrameSyncOptions options)
    : n_(cameras),
      o_(options),
      last_seen_ns_(cameras, 0),
      late_(cameras, 0),
      have_raw_(cameras, false),
      last_raw_(cameras, 0),
      last_ext_(cameras, 0),
      last_frame_(cameras) {
  if (const std::string p = o_.Check(); !p.empty()) throw InputError("frame sync: " + p);
}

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

int64_t FrameSync::TimeOf(const CameraResult& r) const {
  return o_.use_device_timestamps && r.device_timestamp_ns >= 0 ? r.device_timestamp_ns
                                                                : r.arrival_ns;
}

int64_t FrameSync::KeyFor(const CameraResult& r, int64_t now_ns) {
  if (o_.mode == FrameSyncOptions::Mode::kFrameId) return Unwrap(r.camera, r.frame_id);
  const int64_t ts = TimeOf(r);
  // Distance from ts to a set's span [first, last], or −1 when the span would grow past the
  // tolerance. Spans, not the first member's time, so that cameras up to a tolerance apart pair up
  // whichever of them arrives first.
  auto distance = [&](int64_t first, int64_t last) -> int64_t {
    if (std::max(last, ts) - std::min(first, ts) > o_.tolerance_ns) return -1;
    return ts < first ? first - ts : ts > last ? ts - last : 0;
  };
  // The pending set nearest in time that can take it and does not hold this camera yet.
  int64_t best = INT64_MIN;
  int64_t best_d = INT64_MAX;
  for (auto& [key, p] : pending_) {
    if (p.set.cameras[r.camera]) continue;
    const int64_t d = distance(p.set.timestamp_ns, p.last_ts_ns);
    if (d >= 0 && d < best_d) {
      best = key;
      best_d = d;
    }
  }
  // A frame that belongs with the set already sent is late, not the start of a new set.
  if (last_emitted_ != INT64_MIN && !last_emitted_cameras_[r.camera]) {
    const int64_t d = distance(last_emitted_first_ts_, last_emitted_last_ts_);
    if (d >= 0 && d < best_d) return last_emitted_;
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
  const bool by_time = o_.mode == FrameSyncOptions::Mode::kTimestamp;
  const int64_t ts = TimeOf(r);
  Previous previous;
  if (by_time && o_.interpolate) {
    // Results of one camera come in its frame order: the last one seen is its previous frame.
    Previous& last = last_frame_[r.camera];
    if (last.timestamp_ns < ts) {
      previous = std::move(last);
      last.timestamp_ns = ts;
      last.blobs = r.blobs;
    }
  }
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
    p.last_ts_ns = p.set.timestamp_ns;
    if (by_time && o_.interpolate) p.previous.resize(n_);
    it = pending_.emplace(key, std::move(p)).first;
  }
  FrameSet& s = it->second.set;
  if (s.cameras[r.camera]) {
    ++late_[r.camera];  // a duplicate for this camera
    return;
  }
  if (by_time) {
    s.timestamp_ns = std::min(s.timestamp_ns, ts);
    it->second.last_ts_ns = std::max(it->second.last_ts_ns, ts);
    if (o_.interpolate) it->second.previous[r.camera] = std::move(previous);
  }
  s.last_arrival_ns = std::max(s.last_arrival_ns, r.arrival_ns);
  s.cameras[r.camera] = std::move(r);
  ++s.present;
}

void FrameSync::Interpolate(Pending* p) const {
  FrameSet& s = p->set;
  std::vector<Observation> moved;
  for (int c = 0; c < n_; ++c) {
    if (!s.cameras[c]) continue;
    CameraResult& r = *s.cameras[c];
    const Previous& prev = p->previous[c];
    const int64_t t = TimeOf(r);
    // The set's time is its earliest member's, so it lies between a camera's previous frame and
    // this one: no waiting for a camera's next frame.
    if (t == s.timestamp_ns || prev.timestamp_ns < 0 || prev.timestamp_ns > s.timestamp_ns ||
        t - prev.timestamp_ns > o_.interpolate_max_gap_ns)
      continue;
    InterpolateObservations(prev.blobs, prev.timestamp_ns, r.blobs, t, s.timestamp_ns,
                            o_.interpolate_match_px, &moved);
    r.blobs.swap(moved);
  }
}

void FrameSync::Emit(std::map<int64_t, Pending>::iterator it, std::vector<FrameSet>* out) {
  last_emitted_ = it->first;
  if (o_.mode == FrameSyncOptions::Mode::kTimestamp) {
    last_emitted_first_ts_ = it->second.set.timestamp_ns;
    last_emitted_last_ts_ = it->second.last_ts_ns;
    last_emitted_cameras_.assign(n_, false);
    for (int c = 0; c < n_; ++c) last_emitted_cameras_[c] = it->second.set.cameras[c].has_value();
    if (o_.interpolate) Interpolate(&it->second);
  }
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

void FrameSync::EmitThrough(int64_t last, std::vector<FrameSet>* out) {
  while (!pending_.empty() && pending_.begin()->first <= last) {
    // Every camera is expected: a replayed set short of one is short in the recording.
    pending_.begin()->second.set.expected = n_;
    Emit(pending_.begin(), out);
  }
}

}  // namespace yubi
