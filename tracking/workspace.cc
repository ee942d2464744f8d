#include "tracking/workspace.h"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <unordered_set>
#include <utility>

#include "tracking/marker_graph.h"
#include "util/error.h"

namespace yubi {

namespace {

int64_t CellKey(int64_t x, int64_t y, int64_t z) {
  constexpr int64_t kBias = int64_t{1} << 20;
  return ((x + kBias) << 42) | ((y + kBias) << 21) | (z + kBias);
}

}  // namespace

Workspaces::Workspaces(const MarkerSet& set) : ws_(set.workspaces) {
  if (ws_.empty()) return;
  of_.assign(set.size(), -1);
  grids_.resize(ws_.size());
  for (size_t w = 0; w < ws_.size(); ++w) {
    of_[ws_[w].marker] = static_cast<int>(w);
    Grid& g = grids_[w];
    g.cell = std::max(1.0, ws_[w].radius_mm);
    g.lo = Eigen::Vector3d::Constant(1e30);
    g.hi = -g.lo;
    std::vector<std::pair<int64_t, int>> keyed;
    for (size_t i = 0; i < ws_[w].points.size(); ++i) {
      const auto& p = ws_[w].points[i];
      const Eigen::Vector3d q(p[0], p[1], p[2]);
      g.lo = g.lo.cwiseMin(q);
      g.hi = g.hi.cwiseMax(q);
      const Eigen::Vector3d c = (q / g.cell).array().floor();
      keyed.push_back({CellKey(static_cast<int64_t>(c.x()), static_cast<int64_t>(c.y()),
                               static_cast<int64_t>(c.z())),
                       static_cast<int>(i)});
    }
    std::sort(keyed.begin(), keyed.end());
    for (size_t i = 0; i < keyed.size(); ++i) {
      const auto& p = ws_[w].points[keyed[i].second];
      g.points.push_back(p);
      auto [it, fresh] = g.cells.try_emplace(keyed[i].first, static_cast<int>(i), 0);
      ++it->second.second;
    }
  }
}

bool Workspaces::ToFrame(const Eigen::Vector3d& end, const Eigen::Vector3d& origin,
                         const Eigen::Vector3d& axis, const Eigen::Vector3d& plane, double scale,
                         Eigen::Vector3d* local) {
  const Eigen::Vector3d x = axis - origin;
  const Eigen::Vector3d z = x.cross(plane - origin);
  const double xn = x.norm(), zn = z.norm();
  if (!(xn > 1e-6) || !(zn > 1e-6 * xn * (plane - origin).norm()) || !(scale > 0)) return false;
  const Eigen::Vector3d ex = x / xn, ez = z / zn, ey = ez.cross(ex);
  const Eigen::Vector3d d = end - origin;
  *local = Eigen::Vector3d(d.dot(ex), d.dot(ey), d.dot(ez)) / scale;
  return local->allFinite();
}

bool Workspaces::Inside(int w, const Eigen::Vector3d& end, const Eigen::Vector3d& origin,
                        const Eigen::Vector3d& axis, const Eigen::Vector3d& plane, double extra_mm,
                        int64_t* scanned) const {
  if (scanned) ++*scanned;  // the frame and the bounding box
  Eigen::Vector3d q;
  if (!ToFrame(end, origin, axis, plane, 1.0, &q)) return false;
  const Grid& g = grids_[w];
  const double r = ws_[w].radius_mm + extra_mm;
  if ((q.array() < g.lo.array() - r).any() || (q.array() > g.hi.array() + r).any()) return false;
  const float r2 = static_cast<float>(r * r);
  const float x = static_cast<float>(q.x()), y = static_cast<float>(q.y()),
              z = static_cast<float>(q.z());
  // The cells within r of q: a point in any other is farther.
  const Eigen::Vector3d lo = ((q.array() - r) / g.cell).floor(),
                        hi = ((q.array() + r) / g.cell).floor();
  int64_t n = 0;
  bool found = false;
  for (int64_t cx = static_cast<int64_t>(lo.x()); cx <= hi.x() && !found; ++cx)
    for (int64_t cy = static_cast<int64_t>(lo.y()); cy <= hi.y() && !found; ++cy)
      for (int64_t cz = static_cast<int64_t>(lo.z()); cz <= hi.z() && !found; ++cz) {
        ++n;
        const auto it = g.cells.find(CellKey(cx, cy, cz));
        if (it == g.cells.end()) continue;
        const auto [first, count] = it->second;
        for (int i = first; i < first + count; ++i) {
          const auto& p = g.points[static_cast<size_t>(i)];
          const float dx = p[0] - x, dy = p[1] - y, dz = p[2] - z;
          ++n;
          if (dx * dx + dy * dy + dz * dz <= r2) {
            found = true;
            break;
          }
        }
      }
  if (scanned) *scanned += n;
  return found;
}

MarkerSet::Workspace LearnWorkspace(const std::vector<std::vector<Eigen::Vector3d>>& positions,
                                    int end, const int frame[3], double spacing_mm,
                                    double radius_mm, int min_frames) {
  MarkerSet::Workspace ws;
  ws.marker = end;
  for (int a = 0; a < 3; ++a) ws.frame[a] = frame[a];
  ws.radius_mm = radius_mm;
  if (!(spacing_mm >= 0.1)) throw InputError("workspace: spacing must be at least 0.1 mm");
  std::unordered_set<int64_t> cells;
  int used = 0;
  for (const auto& f : positions) {
    auto at = [&](int m) -> const Eigen::Vector3d* {
      return m >= 0 && m < static_cast<int>(f.size()) && f[m].allFinite() ? &f[m] : nullptr;
    };
    const Eigen::Vector3d *e = at(end), *o = at(frame[0]), *x = at(frame[1]), *p = at(frame[2]);
    if (!e || !o || !x || !p) continue;
    Eigen::Vector3d q;
    if (!Workspaces::ToFrame(*e, *o, *x, *p, 1.0, &q) || q.cwiseAbs().maxCoeff() > 10000) continue;
    ++used;
    const Eigen::Vector3d c = (q / spacing_mm).array().floor();
    const int64_t key = CellKey(static_cast<int64_t>(c.x()), static_cast<int64_t>(c.y()),
                                static_cast<int64_t>(c.z()));
    if (cells.insert(key).second)
      ws.points.push_back(
          {static_cast<float>(q.x()), static_cast<float>(q.y()), static_cast<float>(q.z())});
  }
  if (used < min_frames)
    throw InputError("workspace: only " + std::to_string(used) +
                     " frames have the end and its three frame markers all seen (" +
                     std::to_string(min_frames) + " needed)");
  return ws;
}

MarkerSet WithLearntWorkspaces(const MarkerSet& set, const std::vector<MarkerFrame>& capture,
                               double spacing_mm, double radius_mm) {
  const MarkerGraph g(set, 0);
  // The frame: the three markers that are not free ends farthest (in segments) from the nearest
  // free end, in the set's order: the back of the hand, not a finger's joints.
  std::vector<std::pair<int, int>> far;  // (-hops to the nearest end, marker)
  for (int m = 0; m < set.size(); ++m) {
    if (std::find(g.ends.begin(), g.ends.end(), m) != g.ends.end()) continue;
    int hops = 1 << 20;
    for (int e : g.ends) hops = std::min(hops, g.hops[static_cast<size_t>(m) * g.k + e]);
    if (hops >= (1 << 20)) continue;  // joined to no free end: not the hand's
    far.push_back({-hops, m});
  }
  std::stable_sort(far.begin(), far.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  far.resize(std::min<size_t>(3, far.size()));
  std::vector<int> chosen;
  for (const auto& [hops, m] : far) chosen.push_back(m);
  std::sort(chosen.begin(), chosen.end());
  const int n = static_cast<int>(chosen.size());
  int frame[3] = {-1, -1, -1};
  for (int i = 0; i < n; ++i) frame[i] = chosen[static_cast<size_t>(i)];
  if (n < 3 || g.ends.empty())
    throw InputError("marker set '" + set.name +
                     "': a workspace is seen from three markers that are not free ends (" +
                     std::to_string(n) + " here) and needs a free end (" +
                     std::to_string(g.ends.size()) + " here)");
  const Eigen::Vector3d none = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  std::vector<std::vector<Eigen::Vector3d>> positions(
      capture.size(), std::vector<Eigen::Vector3d>(set.size(), none));
  for (size_t f = 0; f < capture.size(); ++f)
    for (const MarkerPoint& p : capture[f].points) {
      if (p.filled) continue;
      const int m = set.Find(p.label);
      if (m >= 0) positions[f][m] = p.position;
    }
  MarkerSet out = set;
  out.workspaces.clear();
  for (int end : g.ends) {
    try {
      out.workspaces.push_back(LearnWorkspace(positions, end, frame, spacing_mm, radius_mm));
    } catch (const InputError& e) {
      throw InputError("marker set '" + set.name + "', " + set.label(end) + ": " + e.what());
    }
  }
  std::string error;
  if (!out.IsValid(&error)) throw InputError("marker set '" + set.name + "': " + error);
  return out;
}

}  // namespace yubi
