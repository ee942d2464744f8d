#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "tracking/labelling_frame.h"
#include "tracking/marker_graph.h"

namespace yubi {

// A distance followed over frames: the weighted least-squares sums for its trend, with t counted
// back from the latest frame and each older frame weighted down by kForget.
struct DistanceSeries {
  static constexpr double kForget = 0.9;
  double s0 = 0, s1 = 0, s2 = 0, sd = 0, std_ = 0;  // Σw, Σwt, Σwt², Σwd, Σwtd
  int n = 0;                                        // samples added
  // Moves every sample one frame back.
  void Age() {
    s2 = kForget * (s2 + 2 * s1 + s0);
    std_ = kForget * (std_ + sd);
    s1 = kForget * (s1 + s0);
    s0 *= kForget;
    sd *= kForget;
  }
  // The distance now (t = 0).
  void Add(double d) {
    s0 += 1;
    sd += d;
    ++n;
  }
  double Sxx() const { return s2 - s1 * s1 / s0; }
  // The slope against t (frames back): minus the distance's change per frame; needs two frames.
  double Slope() const { return (s0 * std_ - s1 * sd) / (s0 * s2 - s1 * s1); }
};

// Following unlabelled points: the points of a frame that carry no label (and those of labels
// held back) near the hand are followed from frame to frame, nearest to where each was heading
// within follow_radius_mm and nearest both ways, each with the trend of its distance to every
// label's point over the frames both were measured. A marker keeps its distances to its segment
// neighbours nearly constant as the hand moves; a reflection or a marker of another finger does
// not, and the labeller decides by that what the lengths cannot.
class LoosePoints {
 public:
  // At most this many points are followed: those within `reach_mm` (the longest segment) of a
  // labelled point.
  static constexpr int kMax = 32;

  LoosePoints(int labels, double follow_radius_mm, double reach_mm);

  // Forgets every followed point.
  void Reset();
  // Which of the last frame's followed points each of this frame's points continues (with
  // frame.pts, frame.valid and frame.now set, before any label is given).
  void Follow(const LabellingFrame& frame);
  // The entry point p continues, or -1.
  int follows(int p) const { return follow_[p]; }
  // Keeps this frame's unlabelled points (and those of labels held back) near the hand, with
  // their distances to the labels measured this frame; ends the frame.
  void Record(const LabellingFrame& frame);
  // How the distances from label l at point p to its measured neighbours trend over the frames p
  // has been followed, this frame's included: the largest |slope| (mm per frame) and the largest
  // |slope| in standard errors (noise2: the variance of a measured length, mm²). False where it is
  // not known (p not followed, a neighbour's distance with fewer than min_samples earlier frames,
  // no measured neighbour).
  bool Trend(const MarkerGraph& g, int l, int p, const LabellingFrame& frame, int min_samples,
             double noise2, double* slope, double* z) const;

  int size() const { return cur_.size; }

 private:
  struct Entries {
    std::vector<Eigen::Vector3d> pos, vel;
    std::vector<DistanceSeries> dist;  // [entry * labels + label]
    int size = 0;
    int64_t frame = 0;
  };
  int k_;
  double radius_, reach_;
  Entries cur_, next_;  // the last frame's entries, and the ones being written
  std::vector<int> follow_, near_point_;
};

}  // namespace yubi
