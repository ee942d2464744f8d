#include "tracking/loose_points.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace yubi {

LoosePoints::LoosePoints(int labels, double follow_radius_mm, double reach_mm)
    : k_(labels), radius_(follow_radius_mm), reach_(reach_mm) {
  for (Entries* l : {&cur_, &next_}) {
    l->pos.resize(kMax);
    l->vel.resize(kMax);
    l->dist.resize(static_cast<size_t>(kMax) * k_);
  }
}

void LoosePoints::Reset() {
  cur_.size = 0;
  std::fill(follow_.begin(), follow_.end(), -1);
}

void LoosePoints::Follow(const LabellingFrame& frame) {
  const auto& pts = frame.pts;
  const int n = static_cast<int>(pts.size());
  follow_.assign(n, -1);
  if (cur_.size == 0 || frame.now != cur_.frame + 1) return;
  const double r2 = radius_ * radius_;
  near_point_.assign(cur_.size, -1);
  for (int e = 0; e < cur_.size; ++e) {
    const Eigen::Vector3d pr = cur_.pos[e] + cur_.vel[e];
    double best = r2;
    for (int p = 0; p < n; ++p) {
      if (!frame.valid[p]) continue;
      const double d2 = (pts[p] - pr).squaredNorm();
      if (d2 <= best) {
        best = d2;
        near_point_[e] = p;
      }
    }
  }
  for (int e = 0; e < cur_.size; ++e) {
    const int p = near_point_[e];
    if (p < 0) continue;
    // p's nearest prediction must be e's.
    bool mutual = true;
    const double d2 = (pts[p] - cur_.pos[e] - cur_.vel[e]).squaredNorm();
    for (int f = 0; f < cur_.size && mutual; ++f)
      mutual = f == e || (pts[p] - cur_.pos[f] - cur_.vel[f]).squaredNorm() > d2;
    if (mutual) follow_[p] = e;
  }
}

void LoosePoints::Record(const LabellingFrame& frame) {
  const auto& pts = frame.pts;
  const auto& label_point = frame.label_point;
  const auto& held = frame.held;
  const int k = k_;
  Entries& nx = next_;
  nx.size = 0;
  nx.frame = frame.now;
  // Only points a segment's length from some labelled point could ever be disputed.
  const double reach2 = reach_ * reach_;
  for (int p = 0; p < static_cast<int>(pts.size()) && nx.size < kMax; ++p) {
    if (!frame.valid[p] || (frame.point_label[p] >= 0 && !held[frame.point_label[p]])) continue;
    bool near = false;
    for (int l = 0; l < k && !near; ++l)
      near = label_point[l] >= 0 && (pts[p] - pts[label_point[l]]).squaredNorm() <= reach2;
    if (!near) continue;
    const int e = follow_[p];
    const int i = nx.size++;
    nx.pos[i] = pts[p];
    nx.vel[i] = e >= 0 ? Eigen::Vector3d(pts[p] - cur_.pos[e]) : Eigen::Vector3d::Zero();
    for (int l = 0; l < k; ++l) {
      DistanceSeries& sr = nx.dist[static_cast<size_t>(i) * k + l];
      sr = e >= 0 ? cur_.dist[static_cast<size_t>(e) * k + l] : DistanceSeries();
      const int q = label_point[l];
      if (q < 0 || q == p || held[l]) continue;
      sr.Age();
      sr.Add((pts[p] - pts[q]).norm());
    }
  }
  std::swap(cur_, next_);
}

bool LoosePoints::Trend(const MarkerGraph& g, int l, int p, const LabellingFrame& frame,
                        int min_samples, double noise2, double* slope, double* z) const {
  const int e = follow_[p];
  if (e < 0) return false;
  *slope = *z = 0;
  bool any = false;
  for (const auto& [m, sg] : g.adj[l]) {
    const int q = frame.label_point[m];
    if (q < 0 || frame.held[m]) continue;
    DistanceSeries sr = cur_.dist[static_cast<size_t>(e) * g.k + m];
    if (sr.n < min_samples) return false;
    sr.Age();
    sr.Add((frame.pts[p] - frame.pts[q]).norm());
    const double b = std::abs(sr.Slope());
    // The weights are at most 1, so noise2 / Sxx bounds the slope's variance from above.
    const double se = std::sqrt(noise2 / sr.Sxx());
    *slope = std::max(*slope, b);
    *z = std::max(*z, b / std::max(se, 1e-9));
    any = true;
  }
  return any;
}

}  // namespace yubi
