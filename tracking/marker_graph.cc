#include "tracking/marker_graph.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace yubi {

MarkerGraph::MarkerGraph(const MarkerSet& s, double angle_margin_deg)
    : k(s.size()), seg(s.segments) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  angles_of.resize(k);
  for (const MarkerSet::Angle& an : s.angles) {
    const double lo = std::max(0.0, an.min_deg - angle_margin_deg) * M_PI / 180;
    const double hi = std::min(180.0, an.max_deg + angle_margin_deg) * M_PI / 180;
    const int i = static_cast<int>(angles.size());
    angles.push_back({an.at, an.a, an.b, std::cos(hi), std::cos(lo)});
    angles_of[an.at].push_back(i);
    angles_of[an.a].push_back(i);
    angles_of[an.b].push_back(i);
  }
  seg_of.assign(k * k, -1);
  reach_hi.assign(k * k, kInf);
  reach_lo.assign(k * k, 0);
  hops.assign(k * k, 1 << 20);
  adj.resize(k);
  for (int a = 0; a < k; ++a) {
    reach_hi[a * k + a] = 0;
    hops[a * k + a] = 0;
  }
  for (size_t g = 0; g < seg.size(); ++g) {
    const int a = seg[g].from, b = seg[g].to;
    seg_of[a * k + b] = seg_of[b * k + a] = static_cast<int>(g);
    reach_hi[a * k + b] = reach_hi[b * k + a] = seg[g].max_mm;
    reach_lo[a * k + b] = reach_lo[b * k + a] = seg[g].min_mm;
    hops[a * k + b] = hops[b * k + a] = 1;
    adj[a].push_back({b, static_cast<int>(g)});
    adj[b].push_back({a, static_cast<int>(g)});
  }
  for (int m = 0; m < k; ++m)
    for (int a = 0; a < k; ++a)
      for (int b = 0; b < k; ++b) {
        reach_hi[a * k + b] =
            std::min(reach_hi[a * k + b], reach_hi[a * k + m] + reach_hi[m * k + b]);
        hops[a * k + b] = std::min(hops[a * k + b], hops[a * k + m] + hops[m * k + b]);
      }
  // Two segments a-m-b in a row: |a - b| >= |a - m| - |m - b|.
  for (int a = 0; a < k; ++a)
    for (int b = 0; b < k; ++b) {
      if (a == b || seg_of[a * k + b] >= 0) continue;
      double lo = 0;
      for (int m = 0; m < k; ++m) {
        const int g1 = seg_of[a * k + m], g2 = seg_of[m * k + b];
        if (g1 < 0 || g2 < 0) continue;
        lo = std::max({lo, seg[g1].min_mm - seg[g2].max_mm, seg[g2].min_mm - seg[g1].max_mm});
      }
      reach_lo[a * k + b] = lo;
    }
  std::vector<int> chains_of(k, 0);
  for (const MarkerSet::Chain& c : s.chains)
    for (int m : c.markers) ++chains_of[m];
  for (const MarkerSet::Chain& c : s.chains)
    for (int m : {c.markers.front(), c.markers.back()})
      if (chains_of[m] == 1 && std::find(ends.begin(), ends.end(), m) == ends.end())
        ends.push_back(m);
}

bool AngleOk(const MarkerGraph::Angle& an, const Eigen::Vector3d& at, const Eigen::Vector3d& a,
             const Eigen::Vector3d& b) {
  const Eigen::Vector3d u = a - at, v = b - at;
  const double nn = std::sqrt(u.squaredNorm() * v.squaredNorm());
  if (nn <= 1e-12) return false;
  const double c = u.dot(v) / nn;
  return c >= an.cos_lo - 1e-12 && c <= an.cos_hi + 1e-12;
}

}  // namespace yubi
