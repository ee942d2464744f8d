#pragma once

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "tracking/labeler_options.h"
#include "tracking/marker_set.h"

namespace yubi {

// The tracked length of one segment of the marker set, as the labeller follows it while the hand
// moves: the last trusted length, its rate of change (a finger flexing) and the running mean of
// the squared difference between measured and expected lengths.
struct LengthTrack {
  bool valid = false;
  double ref = 0;     // tracked length when last measured, mm
  double rate = 0;    // its change, mm per frame
  double innov2 = 0;  // running mean of the squared difference from the expected length, mm²
  int64_t frame = 0;  // frame last measured
};

// Segment-length tracking: every segment's length followed from frame to frame, and how far a
// measured length may be from it (lengths.sigmas times the RMS of the recent differences, clamped
// to [lengths.tolerance_min_mm, lengths.tolerance_mm], plus lengths.growth_mm per frame since it
// was last measured; always within the marker set's range over its scale range). The segments
// from a free end to the markers of its workspace's frame are not tracked: they change as fast as
// the finger flexes, and the workspace judges the end instead.
class SegmentLengths {
 public:
  SegmentLengths(const MarkerSet& set, const MarkerTrackerOptions& options);

  int size() const { return static_cast<int>(tracks_.size()); }
  const LengthTrack& track(int s) const { return tracks_[s]; }
  // Forgets every tracked length.
  void Reset();

  // The length segment s should have at frame `now`, and how far from it it may be (inline: the
  // per-frame tracker asks for them many times a frame).
  double Expected(int s, int64_t now) const {
    const LengthTrack& t = tracks_[s];
    return t.ref +
           t.rate * static_cast<double>(std::min<int64_t>(now - t.frame, o_.predict.coast_frames));
  }
  double Tolerance(int s, int64_t now) const {
    const LengthTrack& t = tracks_[s];
    return std::clamp(o_.lengths.sigmas * std::sqrt(t.innov2), o_.lengths.tolerance_min_mm,
                      o_.lengths.tolerance_mm) +
           o_.lengths.growth_mm * static_cast<double>(now - t.frame);
  }
  // The marker set's range for segment s over its whole scale range, with the range margin.
  void Range(int s, double* lo, double* hi) const {
    *lo = lo_[s];
    *hi = hi_[s];
  }
  // Whether segment s may be d long at frame `now`: within the range and near its tracked length.
  bool Fits(int s, double d, int64_t now) const {
    if (d < lo_[s] || d > hi_[s]) return false;
    return !tracks_[s].valid || std::abs(d - Expected(s, now)) <= Tolerance(s, now);
  }
  // Segment s measured d long at frame `now`: the first measurement starts the track (at the
  // widest tolerance), a later one within tolerance moves it halfway and updates its rate; one
  // beyond the tolerance is not trusted and changes nothing.
  void Update(int s, double d, int64_t now);

 private:
  MarkerTrackerOptions o_;
  std::vector<double> lo_, hi_;  // [segment] Range()
  std::vector<LengthTrack> tracks_;
  std::vector<char> untracked_;  // [segment]
};

// The noise of a measured length, from how the labelled segments' lengths change from one frame
// to the next: half the mean square change (a finger flexing adds to it, which errs on the safe
// side). The first 50 samples are averaged, later ones followed with weight 0.02 and clipped to 9
// times the estimate (a swap is not noise). The estimate belongs to the rig, not the hand: it
// outlives a lost hand.
class LengthNoise {
 public:
  // Samples before which the estimate is not known well enough to decide by.
  static constexpr int kMinSamples = 16;

  explicit LengthNoise(int segments);
  // Segment s measured d long at frame `now`. `sample`: the length may be compared with the last
  // frame's (neither label was held back).
  void Add(int s, double d, int64_t now, bool sample);
  double variance() const { return noise2_; }  // mm²
  int64_t samples() const { return samples_; }
  bool known() const { return samples_ >= kMinSamples; }

 private:
  std::vector<double> len_;
  std::vector<int64_t> frame_;
  std::vector<char> seen_;  // [segment] measured before
  double noise2_ = 0;
  int64_t samples_ = 0;
};

}  // namespace yubi
