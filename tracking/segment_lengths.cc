#include "tracking/segment_lengths.h"

#include <algorithm>
#include <cmath>

namespace yubi {

SegmentLengths::SegmentLengths(const MarkerSet& set, const MarkerTrackerOptions& options)
    : o_(options), tracks_(set.segments.size()), untracked_(set.segments.size(), 0) {
  for (const MarkerSet::Segment& seg : set.segments) {
    lo_.push_back(seg.min_mm * set.scale_min - o_.graph.range_margin_mm);
    hi_.push_back(seg.max_mm * set.scale_max + o_.graph.range_margin_mm);
  }
  for (const MarkerSet::Workspace& w : set.workspaces)
    for (int m : w.frame) {
      const int s = set.FindSegment(w.marker, m);
      if (s >= 0) untracked_[s] = 1;
    }
}

void SegmentLengths::Reset() {
  for (LengthTrack& t : tracks_) t.valid = false;
}

void SegmentLengths::Update(int s, double d, int64_t now) {
  if (untracked_[s]) return;
  LengthTrack& st = tracks_[s];
  if (!st.valid) {
    st.ref = d;
    st.rate = 0;
    const double r = o_.lengths.tolerance_mm / o_.lengths.sigmas;
    st.innov2 = r * r;  // starts at the widest tolerance
  } else {
    const int64_t age = now - st.frame;
    const double e = d - Expected(s, now);
    if (std::abs(e) > Tolerance(s, now)) return;  // not trusted
    st.ref = Expected(s, now) + 0.5 * e;
    st.rate = age <= o_.predict.coast_frames ? st.rate + 0.1 * e / static_cast<double>(age) : 0.0;
    st.innov2 = 0.95 * st.innov2 + 0.05 * e * e;
  }
  st.valid = true;
  st.frame = now;
}

LengthNoise::LengthNoise(int segments)
    : len_(segments, 0), frame_(segments, 0), seen_(segments, 0) {}

void LengthNoise::Add(int s, double d, int64_t now, bool sample) {
  if (seen_[s] && frame_[s] == now - 1 && sample) {
    double v = 0.5 * (d - len_[s]) * (d - len_[s]);
    if (samples_ >= 50) v = std::min(v, 9 * noise2_);  // a swap is not noise
    noise2_ = samples_ < 50 ? (noise2_ * samples_ + v) / (samples_ + 1) : 0.98 * noise2_ + 0.02 * v;
    ++samples_;
  }
  len_[s] = d;
  frame_[s] = now;
  seen_[s] = 1;
}

}  // namespace yubi
