#include "tracking/label_search.h"

#include <algorithm>
#include <cmath>

namespace yubi {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

bool Finite(const Eigen::Vector3d& p) { return p.allFinite(); }

}  // namespace

void LabelSearch::Begin(const std::vector<Eigen::Vector3d>* pts, double margin, int64_t budget,
                        bool shells) {
  pts_ = pts;
  margin_ = margin;
  budget_ = budget;
  evals_ = 0;
  exhausted_ = false;
  n_sol_ = 0;
  best_ = -1;
  const int k = g_.k;
  if (static_cast<int>(fixed.size()) != k) {
    fixed.assign(k, -1);
    raw.assign(k, {});
    miss.assign(k, 0);
    cands_.assign(k, {});
    assign_.assign(k, -1);
    checks_.assign(k, {});
    seg.assign(g_.seg.size(), SegmentLimits());
  }
  sol_assign_.resize(static_cast<size_t>(kMaxSolutions) * k);
  // With many points, each point's others sorted by distance, so that a label next to a placed
  // neighbour visits only the points in that segment's range rather than all of them.
  const size_t n = pts->size();
  shells_.clear();
  if (shells && n > kShellPoints) {
    shells_.resize(n);
    for (size_t p = 0; p < n; ++p) {
      if (!Finite((*pts)[p])) continue;  // never a candidate (and NaN would break the sort)
      auto& sh = shells_[p];
      sh.reserve(n - 1);
      for (size_t q = 0; q < n; ++q) {
        if (q == p || !Finite((*pts)[q])) continue;
        sh.push_back({static_cast<float>(((*pts)[p] - (*pts)[q]).norm()), static_cast<int>(q)});
      }
      std::sort(sh.begin(), sh.end());
    }
    evals_ += static_cast<int64_t>(n * n);
  }
}

void LabelSearch::Run(int tag) {
  if (exhausted_) return;
  const int k = g_.k;
  const auto& pts = *pts_;
  used_.assign(pts.size(), 0);
  predicted_.assign(k, 0);
  for (int l = 0; l < k; ++l) {
    assign_[l] = fixed[l];
    if (fixed[l] >= 0) used_[fixed[l]] = 1;
  }
  fixed_list_.clear();
  for (int l = 0; l < k; ++l)
    if (fixed[l] >= 0) fixed_list_.push_back(l);
  // Candidates that fit every fixed label, cheapest first.
  for (int l : free_labels) {
    std::vector<LabelCandidate>& c = cands_[l];
    c.clear();
    for (const LabelCandidate& r : raw[l]) {
      if (used_[r.point]) continue;
      double cost = r.cost;
      bool ok = true;
      for (int m : fixed_list_) {
        if (!Pair(l, pts[r.point], m, pts[fixed[m]], &cost)) {
          ok = false;
          break;
        }
      }
      for (size_t i = 0; ok && i < g_.angles_of[l].size(); ++i) {
        const MarkerGraph::Angle& an = g_.angles[g_.angles_of[l][i]];
        if (!AllFixedBut(an, l)) continue;
        ok = AngleOk(an, Pos(an.at, l, r.point), Pos(an.a, l, r.point), Pos(an.b, l, r.point));
      }
      if (ok && workspaces) {
        // A free end whose frame is fixed: only the points in its workspace.
        const int w = workspaces->Of(l);
        if (w >= 0) {
          const int* fr = workspaces->get(w).frame;
          if (fixed[fr[0]] >= 0 && fixed[fr[1]] >= 0 && fixed[fr[2]] >= 0)
            ok = workspaces->Inside(w, pts[r.point], pts[fixed[fr[0]]], pts[fixed[fr[1]]],
                                    pts[fixed[fr[2]]],
                                    workspace_extra_radii * workspaces->get(w).radius_mm, &evals_);
        }
      }
      if (ok) c.push_back({r.point, cost, r.predicted});
    }
    std::sort(c.begin(), c.end(),
              [](const LabelCandidate& a, const LabelCandidate& b) { return a.cost < b.cost; });
  }
  // Order: next the free label with the most segments to labels already placed (fixed or
  // earlier), then the one with fewer candidates, then the one with more segments.
  order_.clear();
  std::vector<char>& placed = placed_;
  std::vector<char>& pending = pending_;
  placed.assign(k, 0);
  pending.assign(k, 0);
  for (int m : fixed_list_) placed[m] = 1;
  for (int l : free_labels) pending[l] = 1;
  for (size_t step = 0; step < free_labels.size(); ++step) {
    int pick = -1, pick_links = -1;
    size_t pick_cands = 0;
    for (int l : free_labels) {
      if (!pending[l]) continue;
      int links = 0;
      for (const auto& [m, s] : g_.adj[l]) links += placed[m];
      const bool better =
          pick < 0 || links > pick_links ||
          (links == pick_links &&
           (cands_[l].size() < pick_cands ||
            (cands_[l].size() == pick_cands && g_.adj[l].size() > g_.adj[pick].size())));
      if (better) {
        pick = l;
        pick_links = links;
        pick_cands = cands_[l].size();
      }
    }
    pending[pick] = 0;
    placed[pick] = 1;
    order_.push_back(pick);
  }
  // Angles with two or more free labels are checked where the last of them is placed.
  depth_of_.assign(k, -1);
  for (size_t d = 0; d < order_.size(); ++d) depth_of_[order_[d]] = static_cast<int>(d);
  angle_checks_.resize(std::max(angle_checks_.size(), order_.size()));
  for (auto& a : angle_checks_) a.clear();
  for (size_t i = 0; i < g_.angles.size(); ++i) {
    const MarkerGraph::Angle& an = g_.angles[i];
    const int da = depth_of_[an.at], db = depth_of_[an.a], dc = depth_of_[an.b];
    const int nfree = (da >= 0) + (db >= 0) + (dc >= 0);
    if (nfree >= 2) angle_checks_[std::max({da, db, dc})].push_back(static_cast<int>(i));
  }
  // Workspaces whose end this search places: checked where the last of the end and its frame is
  // placed (an end already fixed is judged by the caller).
  ws_checks_.resize(std::max(ws_checks_.size(), order_.size()));
  for (auto& c : ws_checks_) c.clear();
  for (int w = 0; workspaces && w < workspaces->size(); ++w) {
    const MarkerSet::Workspace& ws = workspaces->get(w);
    if (depth_of_[ws.marker] < 0) continue;
    if (fixed[ws.frame[0]] >= 0 && fixed[ws.frame[1]] >= 0 && fixed[ws.frame[2]] >= 0)
      continue;  // its candidates were filtered above
    int last = depth_of_[ws.marker];
    for (int m : ws.frame) last = std::max(last, depth_of_[m]);
    ws_checks_[last].push_back(w);
  }
  // A placed label needs a placed segment neighbour (nothing else measures it): checked where
  // the last of the label and its neighbours is decided.
  conn_checks_.resize(std::max(conn_checks_.size(), order_.size()));
  for (auto& c : conn_checks_) c.clear();
  for (int l : free_labels) {
    int last = depth_of_[l];
    bool fixed_neighbour = false;
    for (const auto& [m, sg] : g_.adj[l]) {
      if (fixed[m] >= 0) fixed_neighbour = true;
      last = std::max(last, depth_of_[m]);
    }
    if (!fixed_neighbour) conn_checks_[last].push_back(l);
  }
  // Checks against earlier free labels: segment neighbours first (they reject most).
  for (size_t d = 0; d < order_.size(); ++d) {
    auto& ch = checks_[d];
    ch.clear();
    for (size_t e = 0; e < d; ++e)
      if (g_.seg_of[order_[d] * k + order_[e]] >= 0) ch.push_back(order_[e]);
    for (size_t e = 0; e < d; ++e)
      if (g_.seg_of[order_[d] * k + order_[e]] < 0) ch.push_back(order_[e]);
  }
  // The first earlier neighbour along a segment, whose shell a label's points are taken from.
  anchor_.assign(order_.size(), -1);
  for (size_t d = 0; d < order_.size(); ++d)
    if (!checks_[d].empty() && g_.seg_of[order_[d] * k + checks_[d][0]] >= 0)
      anchor_[d] = checks_[d][0];
  if (!shells_.empty()) {
    cand_index_.assign(static_cast<size_t>(k) * pts.size(), -1);
    for (int l : free_labels)
      for (size_t i = 0; i < cands_[l].size(); ++i)
        cand_index_[static_cast<size_t>(l) * pts.size() + cands_[l][i].point] = static_cast<int>(i);
  }
  // Lower bounds on the cost of the labels still to place.
  lb_.assign(order_.size() + 1, 0);
  for (int d = static_cast<int>(order_.size()) - 1; d >= 0; --d) {
    const int l = order_[d];
    double m = max_missing > 0 ? miss[l] : kInf;
    if (!cands_[l].empty()) m = std::min(m, cands_[l].front().cost);
    lb_[d] = lb_[d + 1] + m;
  }
  tag_ = tag;
  if (lb_[0] < kInf) Dfs(0, 0.0, 0);
}

bool LabelSearch::ambiguous(int label) const {
  const int k = g_.k;
  const int b = best_point(label);
  for (int s = 0; s < n_sol_; ++s) {
    if (s == best_) continue;
    const int* sol = sol_assign_.data() + static_cast<size_t>(s) * k;
    if (sol[label] >= 0 && sol[label] != b) return true;
    if (b < 0) continue;
    for (int m = 0; m < k; ++m)
      if (m != label && sol[m] == b) return true;
  }
  return false;
}

void LabelSearch::Settle(int w) {
  keep_.resize(n_sol_);
  for (int s = 0; s < n_sol_; ++s) keep_[s] = s == w || !Disputes(s, w);
  best_ = w;
  Compact();
}

bool LabelSearch::Pair(int a, const Eigen::Vector3d& p, int b, const Eigen::Vector3d& q,
                       double* cost) {
  ++evals_;
  const int k = g_.k;
  const double d = (p - q).norm();
  const int s = g_.seg_of[a * k + b];
  if (s >= 0) {
    const SegmentLimits& sp = seg[s];
    if (d < sp.lo || d > sp.hi) return false;
    const double z = (d - sp.ref) * sp.inv_sd;
    *cost += std::min(z * z, cost_cap);
    return true;
  }
  if (d > g_.reach_hi[a * k + b] * reach_hi_scale + reach_margin) return false;
  const double lo = g_.reach_lo[a * k + b];
  return lo <= 0 || d >= lo * reach_lo_scale - reach_margin;
}

inline bool LabelSearch::Connected(size_t depth) const {
  for (int m : conn_checks_[depth]) {
    if (assign_[m] < 0 || predicted_[m]) continue;
    bool any = false;
    for (const auto& [n, sg] : g_.adj[m]) any = any || assign_[n] >= 0;
    if (!any) return false;
  }
  return true;
}

inline void LabelSearch::Dfs(size_t depth, double cost, int missing) {
  if (evals_ > budget_) {
    exhausted_ = true;
    return;
  }
  if (depth == order_.size()) {
    Record(cost);
    return;
  }
  const auto& pts = *pts_;
  const int l = order_[depth];
  const double rest = lb_[depth + 1];
  const int anchor = anchor_[depth];
  if (!shells_.empty() && anchor >= 0 && assign_[anchor] >= 0) {
    // Many points: only those at the right distance from the placed neighbour.
    const SegmentLimits& sp = seg[g_.seg_of[l * g_.k + anchor]];
    const auto& shell = shells_[assign_[anchor]];
    auto it =
        std::lower_bound(shell.begin(), shell.end(), std::make_pair(static_cast<float>(sp.lo), -1));
    for (; it != shell.end() && it->first <= sp.hi; ++it) {
      ++evals_;
      const int ci = cand_index_[static_cast<size_t>(l) * pts.size() + it->second];
      if (ci < 0) continue;
      Try(depth, cands_[l][ci], cost, missing, rest);
      if (exhausted_) return;
    }
  } else {
    for (const LabelCandidate& c : cands_[l]) {
      if (cost + c.cost + rest >= Bound()) break;  // candidates are sorted by cost
      Try(depth, c, cost, missing, rest);
      if (exhausted_) return;
    }
  }
  if (missing < max_missing && cost + miss[l] + rest < Bound() && Connected(depth) &&
      FramesKept(depth))
    Dfs(depth + 1, cost + miss[l], missing + 1);
}

// Whether leaving out the label at `depth` keeps every placed end's frame whole (always true
// unless ends_need_frames).
inline bool LabelSearch::FramesKept(size_t depth) const {
  if (!ends_need_frames) return true;
  const int l = order_[depth];
  for (int w : ws_checks_[depth]) {
    const MarkerSet::Workspace& ws = workspaces->get(w);
    if (ws.marker != l && assign_[ws.marker] >= 0) return false;
  }
  return true;
}

inline void LabelSearch::Try(size_t depth, const LabelCandidate& c, double cost, int missing,
                             double rest) {
  const auto& pts = *pts_;
  const int l = order_[depth];
  if (used_[c.point] || cost + c.cost + rest >= Bound()) return;
  double inc = c.cost;
  for (int m : checks_[depth]) {
    const int q = assign_[m];
    if (q >= 0 && !Pair(l, pts[c.point], m, pts[q], &inc)) return;
  }
  for (int i : angle_checks_[depth]) {
    const MarkerGraph::Angle& an = g_.angles[i];
    if (Placed(an.at, l) && Placed(an.a, l) && Placed(an.b, l) &&
        !AngleOk(an, Pos(an.at, l, c.point), Pos(an.a, l, c.point), Pos(an.b, l, c.point)))
      return;
  }
  if (cost + inc + rest >= Bound()) return;
  for (int w : ws_checks_[depth]) {
    const MarkerSet::Workspace& ws = workspaces->get(w);
    if (!Placed(ws.marker, l)) continue;  // the end left out
    if (!Placed(ws.frame[0], l) || !Placed(ws.frame[1], l) || !Placed(ws.frame[2], l)) {
      if (ends_need_frames) return;
      continue;  // a frame marker left out: nothing to judge the end by
    }
    if (!workspaces->Inside(w, Pos(ws.marker, l, c.point), Pos(ws.frame[0], l, c.point),
                            Pos(ws.frame[1], l, c.point), Pos(ws.frame[2], l, c.point),
                            workspace_extra_radii * ws.radius_mm, &evals_))
      return;
  }
  assign_[l] = c.point;
  predicted_[l] = c.predicted;
  if (Connected(depth)) {
    used_[c.point] = 1;
    Dfs(depth + 1, cost + inc, missing);
    used_[c.point] = 0;
  }
  assign_[l] = -1;
}

inline double LabelSearch::EndPenalty() {
  if (end_clearance <= 0) return 0;
  const auto& pts = *pts_;
  const double r2 = end_clearance * end_clearance;
  double pen = 0;
  for (int l : ends) {
    const int p = assign_[l];
    if (p < 0 || fixed[l] >= 0) continue;
    near_.clear();
    evals_ += static_cast<int64_t>(pts.size());
    for (size_t q = 0; q < pts.size(); ++q) {
      if (used_[q] || !Finite(pts[q])) continue;
      const Eigen::Vector3d d = pts[q] - pts[p];
      const double d2 = d.squaredNorm();
      if (d2 <= r2 && d2 > 1e-6) near_.push_back(d);
    }
    bool between = false;
    for (size_t i = 0; i < near_.size() && !between; ++i)
      for (size_t j = i + 1; j < near_.size() && !between; ++j)
        between = near_[i].dot(near_[j]) < 0;
    if (between) pen += end_penalty;
  }
  return pen;
}

inline void LabelSearch::Record(double cost) {
  const int k = g_.k;
  cost += EndPenalty();
  if (best_ >= 0 && cost >= sol_cost_[best_] + margin_) return;
  int slot = n_sol_;
  if (n_sol_ == kMaxSolutions) {
    // Full: replace the worst if this one is better.
    slot = 0;
    for (int s = 1; s < n_sol_; ++s)
      if (sol_cost_[s] > sol_cost_[slot]) slot = s;
    if (sol_cost_[slot] <= cost) return;
  } else {
    ++n_sol_;
    sol_cost_.resize(n_sol_);
    sol_tag_.resize(n_sol_);
  }
  std::copy(assign_.begin(), assign_.end(), sol_assign_.begin() + static_cast<size_t>(slot) * k);
  sol_cost_[slot] = cost;
  sol_tag_[slot] = tag_;
  if (best_ < 0 || cost < sol_cost_[best_]) best_ = slot;
  // Drop what is no longer within the margin of the best.
  const double limit = sol_cost_[best_] + margin_;
  keep_.resize(n_sol_);
  for (int s = 0; s < n_sol_; ++s) keep_[s] = s == best_ || sol_cost_[s] < limit;
  Compact();
}

inline void LabelSearch::Compact() {
  const int k = g_.k;
  int w = 0;
  for (int s = 0; s < n_sol_; ++s) {
    if (!keep_[s]) continue;
    if (w != s) {
      std::copy_n(sol_assign_.begin() + static_cast<size_t>(s) * k, k,
                  sol_assign_.begin() + static_cast<size_t>(w) * k);
      sol_cost_[w] = sol_cost_[s];
      sol_tag_[w] = sol_tag_[s];
    }
    if (s == best_) best_ = w;
    ++w;
  }
  n_sol_ = w;
  sol_cost_.resize(n_sol_);
  sol_tag_.resize(n_sol_);
}

}  // namespace yubi
