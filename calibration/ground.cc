#include "calibration/ground.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numeric>

#include "util/stats.h"

namespace yubi {
namespace {

std::string Fmt(const char* format, double a, double b = 0, double c = 0) {
  char buf[256];
  std::snprintf(buf, sizeof buf, format, a, b, c);
  return buf;
}

}  // namespace

std::string LFrameGeometry::Check() const {
  const size_t n = markers.size();
  if (n < 3 || n > 8) return "an L-frame needs 3 to 8 markers";
  bool spread = false;
  for (size_t i = 1; i < n && !spread; ++i)
    for (size_t j = i + 1; j < n && !spread; ++j)
      spread = (markers[i] - markers[0]).cross(markers[j] - markers[0]).norm() >
               1e-3 * (markers[i] - markers[0]).norm() * (markers[j] - markers[0]).norm();
  if (!spread) return "the L-frame's markers lie on one line: they cannot fix a frame";
  // Every marker must be recognisable: no relabelling other than the identity may keep all
  // pairwise distances (within 10 mm).
  std::vector<int> perm(n);
  std::iota(perm.begin(), perm.end(), 0);
  while (std::next_permutation(perm.begin(), perm.end())) {
    bool same = true;
    for (size_t i = 0; i < n && same; ++i)
      for (size_t j = i + 1; j < n && same; ++j)
        same = std::abs((markers[i] - markers[j]).norm() -
                        (markers[perm[i]] - markers[perm[j]]).norm()) < 10;
    if (same) return "the L-frame is symmetric: its markers cannot be told apart by distance";
  }
  return "";
}

std::string GroundOptions::Check() const {
  std::string p = lframe.Check();
  if (!p.empty()) return p;
  if (!(match_tolerance_mm > 0)) return "match_tolerance_mm must be positive";
  if (!(match_scale_tolerance >= 0 && match_scale_tolerance < 0.5))
    return "match_scale_tolerance must be in [0, 0.5)";
  if (min_frames < 1) return "min_frames must be at least 1";
  return "";
}

std::optional<std::vector<int>> IdentifyLFrame(const std::vector<Eigen::Vector3d>& points,
                                               const LFrameGeometry& lframe, double tolerance_mm,
                                               double scale_tolerance, double* rms_mm) {
  const size_t k = lframe.markers.size();
  const size_t n = std::min<size_t>(points.size(), 40);  // bounded work on a cluttered frame
  if (n < k) return std::nullopt;
  std::vector<int> current(k, -1), best;
  std::vector<bool> used(n, false);
  double best_sq = 1e300;
  // The error of a complete assignment, after the common scale that best fits it is removed.
  auto score = [&]() {
    double dd = 0, dm = 0;
    for (size_t a = 0; a < k; ++a)
      for (size_t b = a + 1; b < k; ++b) {
        const double d = (points[current[a]] - points[current[b]]).norm();
        const double m = (lframe.markers[a] - lframe.markers[b]).norm();
        dd += d * m;
        dm += m * m;
      }
    const double s = dd / dm;
    double sq = 0;
    for (size_t a = 0; a < k; ++a)
      for (size_t b = a + 1; b < k; ++b) {
        const double e = (points[current[a]] - points[current[b]]).norm() -
                         s * (lframe.markers[a] - lframe.markers[b]).norm();
        sq += e * e;
      }
    return sq;
  };
  // Depth-first: marker m takes a free point whose distances to the markers placed before match.
  std::function<void(size_t)> place = [&](size_t m) {
    if (m == k) {
      const double sq = score();
      if (sq < best_sq) {
        best_sq = sq;
        best = current;
      }
      return;
    }
    for (size_t p = 0; p < n; ++p) {
      if (used[p]) continue;
      bool ok = true;
      for (size_t q = 0; q < m && ok; ++q) {
        const double want = (lframe.markers[m] - lframe.markers[q]).norm();
        ok = std::abs((points[p] - points[current[q]]).norm() - want) <=
             tolerance_mm + scale_tolerance * want;
      }
      if (!ok) continue;
      used[p] = true;
      current[m] = static_cast<int>(p);
      place(m + 1);
      used[p] = false;
    }
  };
  place(0);
  if (best.empty()) return std::nullopt;
  if (rms_mm != nullptr) *rms_mm = std::sqrt(best_sq / (k * (k - 1) / 2));
  return best;
}

Eigen::Isometry3d FitRigidTransform(const std::vector<Eigen::Vector3d>& src,
                                    const std::vector<Eigen::Vector3d>& dst, double* scale) {
  const int n = static_cast<int>(src.size());
  Eigen::Matrix3Xd a(3, n), b(3, n);
  for (int i = 0; i < n; ++i) {
    a.col(i) = src[i];
    b.col(i) = dst[i];
  }
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.matrix() = Eigen::umeyama(a, b, false);
  if (scale != nullptr) {
    const Eigen::Matrix4d sim = Eigen::umeyama(a, b, true);
    *scale = std::cbrt(sim.topLeftCorner<3, 3>().determinant());
  }
  return t;
}

Rig TransformRig(const Rig& rig, const Eigen::Isometry3d& new_from_old) {
  Rig out = rig;
  const Eigen::Isometry3d old_from_new = new_from_old.inverse();
  for (PinholeCamera& c : out.cameras) {
    const Eigen::Vector3d t = c.rotation * old_from_new.translation() + c.translation;
    c.rotation = c.rotation * old_from_new.linear();
    c.translation = t;
  }
  return out;
}

GroundResult SetGroundFromLFrame(const Rig& rig,
                                 const std::vector<std::vector<Eigen::Vector3d>>& frames,
                                 const GroundOptions& o) {
  GroundResult r;
  r.rig = rig;
  r.frames = static_cast<int>(frames.size());
  VerdictBuilder verdict;
  const std::string problem = o.Check();
  if (!problem.empty()) {
    verdict.Add(Verdict::kBad, "options: " + problem);
    r.reasons = verdict.reasons;
    return r;
  }
  const size_t k = o.lframe.markers.size();
  std::vector<std::array<std::vector<double>, 3>> coords(k);
  std::vector<int> counts;
  for (const auto& pts : frames) {
    counts.push_back(static_cast<int>(pts.size()));
    const auto id = IdentifyLFrame(pts, o.lframe, o.match_tolerance_mm, o.match_scale_tolerance);
    if (!id) continue;
    ++r.frames_found;
    for (size_t m = 0; m < k; ++m)
      for (int a = 0; a < 3; ++a) coords[m][a].push_back(pts[(*id)[m]](a));
  }
  if (r.frames_found < o.min_frames) {
    std::vector<double> c(counts.begin(), counts.end());
    verdict.Add(Verdict::kBad,
                "the L-frame was found in " + std::to_string(r.frames_found) + " of " +
                    std::to_string(frames.size()) + " frames (need " +
                    std::to_string(o.min_frames) + "; a median of " +
                    (c.empty() ? std::string("0") : Fmt("%.0f", Median(c))) +
                    " points per frame, " + std::to_string(k) +
                    " markers expected): is it in view, and are its geometry and the rig's scale "
                    "(the wand's length) right?");
    r.verdict = verdict.verdict;
    r.reasons = verdict.reasons;
    return r;
  }
  // The median over frames resists a frame where a stray took a marker's place.
  for (size_t m = 0; m < k; ++m)
    r.markers_old.emplace_back(Median(coords[m][0]), Median(coords[m][1]), Median(coords[m][2]));
  double known_from_measured = 1;
  r.new_from_old = FitRigidTransform(r.markers_old, o.lframe.markers, &known_from_measured);
  r.scale = 1 / known_from_measured;
  double sq = 0;
  for (size_t m = 0; m < k; ++m) {
    const double e = (r.new_from_old * r.markers_old[m] - o.lframe.markers[m]).norm();
    sq += e * e;
    r.max_mm = std::max(r.max_mm, e);
  }
  r.rms_mm = std::sqrt(sq / k);
  r.rig = TransformRig(rig, r.new_from_old);

  // The scale first: a wrong scale also spoils the rigid fit.
  const double scale_error = std::abs(r.scale - 1);
  if (scale_error > o.marginal_scale_error) {
    verdict.Add(Verdict::kBad, Fmt("the L-frame measures %+.2f %% against its configured size: "
                                   "the wand's length (or the L-frame's geometry) is wrong",
                                   100 * (r.scale - 1)));
  } else if (scale_error > o.good_scale_error) {
    verdict.Add(Verdict::kMarginal, Fmt("the L-frame measures %+.2f %% against its configured size",
                                        100 * (r.scale - 1)));
  }
  if (r.rms_mm > o.marginal_rms_mm) {
    verdict.Add(Verdict::kBad, Fmt("the L-frame's markers fit their layout to %.2f mm RMS (limit "
                                   "%.2f mm): a bent frame, a moved marker or a poor calibration",
                                   r.rms_mm, o.marginal_rms_mm));
  } else if (r.rms_mm > o.good_rms_mm) {
    verdict.Add(Verdict::kMarginal,
                Fmt("the L-frame's markers fit their layout to %.2f mm RMS", r.rms_mm));
  }
  int below = 0;
  for (const PinholeCamera& c : r.rig.cameras) below += c.Center().y() < 0 ? 1 : 0;
  if (2 * below > static_cast<int>(r.rig.cameras.size())) {
    verdict.Add(Verdict::kBad, std::to_string(below) + " of " +
                                   std::to_string(r.rig.cameras.size()) +
                                   " cameras end up below the floor: the L-frame lies upside down "
                                   "or its Z arm is on the other side of X");
  }
  r.verdict = verdict.verdict;
  r.reasons = verdict.reasons;
  r.StoreQuality();
  return r;
}

std::string GroundResult::ToText() const {
  std::string s;
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "L-frame found in %d of %d frames; markers fit to %.3f mm RMS (max %.3f mm); "
                "measured size %+.3f %% against configured\n",
                frames_found, frames, rms_mm, max_mm, 100 * (scale - 1));
  s += buf;
  for (size_t m = 0; m < markers_old.size(); ++m) {
    const Eigen::Vector3d p = new_from_old * markers_old[m];
    std::snprintf(buf, sizeof buf, "  L%zu at (%.2f, %.2f, %.2f) mm\n", m + 1, p.x(), p.y(), p.z());
    s += buf;
  }
  s += std::string("verdict: ") + VerdictName(verdict) + "\n";
  for (const auto& reason : reasons) s += "  - " + reason + "\n";
  return s;
}

void GroundResult::StoreQuality() {
  rig.quality["ground_rms_mm"] = rms_mm;
  rig.quality["ground_scale"] = scale;
  rig.quality["ground_frames"] = frames_found;
}

}  // namespace yubi
