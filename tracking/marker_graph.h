#pragma once

#include <Eigen/Core>
#include <utility>
#include <vector>

#include "tracking/marker_set.h"

namespace yubi {

// A marker set as the labeller uses it: a graph of segments between labels, and for every pair
// of labels the range of distances the segments allow (the longest: the sum of maxima along the
// shortest such path; the shortest: only known for two segments in a row, from the triangle
// inequality). Built once per session; plain data.
struct MarkerGraph {
  int k = 0;  // labels
  std::vector<MarkerSet::Segment> seg;
  std::vector<int> seg_of;       // [a * k + b] → segment, or -1
  std::vector<double> reach_hi;  // [a * k + b], unscaled mm; infinite: not connected
  std::vector<double> reach_lo;  // [a * k + b], unscaled mm
  std::vector<int> hops;         // [a * k + b] → number of segments between, large: none
  std::vector<std::vector<std::pair<int, int>>> adj;  // [label] → (other label, segment)
  // Angles as limits on the cosine: cos_lo <= cos(angle) <= cos_hi.
  struct Angle {
    int at, a, b;
    double cos_lo, cos_hi;
  };
  std::vector<Angle> angles;
  std::vector<std::vector<int>> angles_of;  // [label] → angles it takes part in
  // Free ends: a chain's first or last marker that is on no other chain (a fingertip), in the
  // order of the chains.
  std::vector<int> ends;

  // The set's angle ranges are widened by angle_margin_deg on either side (within [0, 180]).
  MarkerGraph(const MarkerSet& s, double angle_margin_deg);
};

// Whether the angle at `at` between the directions to a and b is within the angle's limits.
bool AngleOk(const MarkerGraph::Angle& an, const Eigen::Vector3d& at, const Eigen::Vector3d& a,
             const Eigen::Vector3d& b);

// How much a label's motion tells about another's, by the number of segments between them.
inline double HopWeight(int hops) { return hops <= 1 ? 1.0 : hops == 2 ? 0.5 : 0.25; }

}  // namespace yubi
