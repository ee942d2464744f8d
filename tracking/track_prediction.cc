#include "tracking/track_prediction.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

namespace yubi {

bool TrackPredictor::Predict(const std::vector<MarkerTrack>& tracks, int l,
                             const LabellingFrame& frame, Eigen::Vector3d* out) const {
  const MarkerTrack& t = tracks[l];
  if (!t.alive) return false;
  const int64_t gap = frame.now - t.last_frame;
  if (gap > o_.predict.neighbour_frames) return false;
  if (gap <= o_.predict.coast_frames) {
    *out = t.pos + t.vel * static_cast<double>(gap);
    return true;
  }
  const int k = g_.k;
  if (PredictFromChain(t, l, frame, out)) return true;
  double wsum = 0;
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  int n = 0;
  for (int m = 0; m < k; ++m) {
    if (m == l || frame.label_point[m] < 0 || !((t.snap_valid >> m) & 1)) continue;
    const double w = HopWeight(g_.hops[l * k + m]);
    ca += w * t.snap[m];
    cb += w * frame.pts[frame.label_point[m]];
    wsum += w;
    ++n;
  }
  if (n == 0) {
    *out = t.pos;
    return true;
  }
  ca /= wsum;
  cb /= wsum;
  if (n >= 3) {
    Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
    for (int m = 0; m < k; ++m) {
      if (m == l || frame.label_point[m] < 0 || !((t.snap_valid >> m) & 1)) continue;
      const double w = HopWeight(g_.hops[l * k + m]);
      h += w * (t.snap[m] - ca) * (frame.pts[frame.label_point[m]] - cb).transpose();
    }
    Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
    // Markers nearly on a line do not fix the rotation about it: fall back to translation.
    if (svd.singularValues()(1) > 1.0) {
      Eigen::Matrix3d r = svd.matrixV() * svd.matrixU().transpose();
      if (r.determinant() < 0) {
        Eigen::Matrix3d v = svd.matrixV();
        v.col(2) *= -1;
        r = v * svd.matrixU().transpose();
      }
      *out = r * (t.pos - ca) + cb;
      return true;
    }
  }
  *out = t.pos + (cb - ca);
  return true;
}

bool TrackPredictor::PredictFromChain(const MarkerTrack& t, int l, const LabellingFrame& frame,
                                      Eigen::Vector3d* out) const {
  const int k = g_.k;
  auto both = [&](int m) {
    return m != l && frame.label_point[m] >= 0 && ((t.snap_valid >> m) & 1);
  };
  // n1: the nearest label along the segments (the neighbour, or past it when it is missing too);
  // n2: n1's neighbour farther from l.
  for (int hop = 1; hop <= 3; ++hop)
    for (int n1 = 0; n1 < k; ++n1) {
      if (g_.hops[l * k + n1] != hop || !both(n1)) continue;
      for (const auto& [n2, s2] : g_.adj[n1]) {
        if (n2 == l || !both(n2) || g_.hops[l * k + n2] <= hop) continue;
        const Eigen::Vector3d& a1 = t.snap[n1];
        const Eigen::Vector3d& a2 = t.snap[n2];
        const Eigen::Vector3d& b1 = frame.pts[frame.label_point[n1]];
        const Eigen::Vector3d& b2 = frame.pts[frame.label_point[n2]];
        const Eigen::Vector3d ea = (a1 - a2).normalized(), eb = (b1 - b2).normalized();
        int best = -1, best_hops = 1 << 20;
        for (int m = 0; m < k; ++m) {
          if (m == n1 || m == n2 || !both(m) || g_.hops[l * k + m] >= best_hops) continue;
          const Eigen::Vector3d da = t.snap[m] - a2, db = frame.pts[frame.label_point[m]] - b2;
          if ((da - da.dot(ea) * ea).norm() < 5 || (db - db.dot(eb) * eb).norm() < 5) continue;
          best = m;
          best_hops = g_.hops[l * k + m];
        }
        if (best < 0) continue;
        auto axes = [](const Eigen::Vector3d& e1, const Eigen::Vector3d& origin,
                       const Eigen::Vector3d& p3) {
          const Eigen::Vector3d d = p3 - origin;
          const Eigen::Vector3d e2 = (d - d.dot(e1) * e1).normalized();
          Eigen::Matrix3d r;
          r << e1, e2, e1.cross(e2);
          return r;
        };
        const Eigen::Matrix3d ra = axes(ea, a2, t.snap[best]);
        const Eigen::Matrix3d rb = axes(eb, b2, frame.pts[frame.label_point[best]]);
        *out = b1 + rb * (ra.transpose() * (t.pos - a1));
        return true;
      }
    }
  return false;
}

}  // namespace yubi
