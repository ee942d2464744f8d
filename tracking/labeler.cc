#include "tracking/labeler.h"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "util/error.h"

namespace yubi {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
// Infeasible entries of the assignment matrix: finite, so that the potentials stay finite.
constexpr double kForbidden = 1e9;

// Min-cost assignment of n rows to m >= n columns (Hungarian method with potentials, O(n² m)).
// Buffers are kept between calls.
class Assignment {
 public:
  // cost is row-major n × m; row_col[r] receives the column of row r.
  void Solve(int n, int m, const std::vector<double>& cost, std::vector<int>* row_col) {
    u_.assign(n + 1, 0);
    v_.assign(m + 1, 0);
    p_.assign(m + 1, 0);
    way_.assign(m + 1, 0);
    for (int i = 1; i <= n; ++i) {
      p_[0] = i;
      int j0 = 0;
      minv_.assign(m + 1, kInf);
      used_.assign(m + 1, 0);
      do {
        used_[j0] = 1;
        const int i0 = p_[j0];
        double delta = kInf;
        int j1 = 0;
        for (int j = 1; j <= m; ++j) {
          if (used_[j]) continue;
          const double cur = cost[(i0 - 1) * m + (j - 1)] - u_[i0] - v_[j];
          if (cur < minv_[j]) {
            minv_[j] = cur;
            way_[j] = j0;
          }
          if (minv_[j] < delta) {
            delta = minv_[j];
            j1 = j;
          }
        }
        for (int j = 0; j <= m; ++j) {
          if (used_[j]) {
            u_[p_[j]] += delta;
            v_[j] -= delta;
          } else {
            minv_[j] -= delta;
          }
        }
        j0 = j1;
      } while (p_[j0] != 0);
      do {
        const int j1 = way_[j0];
        p_[j0] = p_[j1];
        j0 = j1;
      } while (j0 != 0);
    }
    row_col->assign(n, -1);
    for (int j = 1; j <= m; ++j)
      if (p_[j] != 0) (*row_col)[p_[j] - 1] = j - 1;
  }

 private:
  std::vector<double> u_, v_, minv_;
  std::vector<int> p_, way_;
  std::vector<char> used_;
};

// The marker set as a graph: segments between labels, and for every pair of labels the range of
// distances the segments allow (the longest: the sum of maxima along the shortest such path; the
// shortest: only known for two segments in a row, from the triangle inequality).
struct Graph {
  int k = 0;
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

  Graph(const MarkerSet& s, double angle_margin_deg) : k(s.size()), seg(s.segments) {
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
  }
};

// Length limits of one segment for one search: hard range [lo, hi], and a fit cost
// min(((d - ref) * inv_sd)², cap).
struct SegParam {
  double lo = 0, hi = kInf, ref = 0, inv_sd = 0;
};

struct Cand {
  int point;
  double cost;
  bool predicted = false;  // within the label's prediction gate: placed even with no neighbour
};

bool Finite(const Eigen::Vector3d& p) { return p.allFinite(); }

// Whether the angle at `at` between the directions to a and b is within limits.
bool AngleOk(const Graph::Angle& an, const Eigen::Vector3d& at, const Eigen::Vector3d& a,
             const Eigen::Vector3d& b) {
  const Eigen::Vector3d u = a - at, v = b - at;
  const double nn = std::sqrt(u.squaredNorm() * v.squaredNorm());
  if (nn <= 1e-12) return false;
  const double c = u.dot(v) / nn;
  return c >= an.cos_lo - 1e-12 && c <= an.cos_hi + 1e-12;
}

// Branch-and-bound search for the assignment of points to a set of free labels, given labels that
// are already fixed to points. Every segment between two assigned labels must be within its range
// and adds its fit cost; labels without a segment between them must respect the graph's reach; a
// free label may be left out at its missing cost (at most max_missing of them). All assignments
// within `margin` of the best are kept, so that the caller can see which labels they disagree on.
// Several runs (e.g. at different scales) may add to one set of solutions.
class LabelSearch {
 public:
  explicit LabelSearch(const Graph& g) : g_(g) {}

  // Inputs of a run, set by the caller.
  std::vector<SegParam> seg;  // [segment]
  double reach_hi_scale = 1, reach_lo_scale = 1, reach_margin = 0;
  std::vector<int> fixed;              // [label] → point, or -1
  std::vector<int> free_labels;        // labels to search
  std::vector<std::vector<Cand>> raw;  // [label] → candidate points with their own cost
  std::vector<double> miss;            // [label] → cost of leaving it out
  int max_missing = 0;
  double cost_cap = 9;
  // Free ends (a chain's end on no other chain) and the marker set's end clearance: a solution that
  // puts a free end on a point with points outside the solution on two opposite sides (within
  // end_clearance mm) costs end_penalty more; 0 clearance: no such cost.
  std::vector<int> ends;
  double end_clearance = 0, end_penalty = 0;

  // `shells`: index the points by distance (worth it for a search over all points of a crowded
  // frame, not for one limited by prediction gates).
  void Begin(const std::vector<Eigen::Vector3d>* pts, double margin, int64_t budget,
             bool shells = false) {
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
      seg.assign(g_.seg.size(), SegParam());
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

  // Searches with the current inputs; `tag` is remembered with each solution.
  void Run(int tag) {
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
      std::vector<Cand>& c = cands_[l];
      c.clear();
      for (const Cand& r : raw[l]) {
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
          const Graph::Angle& an = g_.angles[g_.angles_of[l][i]];
          if (!AllFixedBut(an, l)) continue;
          ok = AngleOk(an, Pos(an.at, l, r.point), Pos(an.a, l, r.point), Pos(an.b, l, r.point));
        }
        if (ok) c.push_back({r.point, cost, r.predicted});
      }
      std::sort(c.begin(), c.end(), [](const Cand& a, const Cand& b) { return a.cost < b.cost; });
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
      const Graph::Angle& an = g_.angles[i];
      const int da = depth_of_[an.at], db = depth_of_[an.a], dc = depth_of_[an.b];
      const int nfree = (da >= 0) + (db >= 0) + (dc >= 0);
      if (nfree >= 2) angle_checks_[std::max({da, db, dc})].push_back(static_cast<int>(i));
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
          cand_index_[static_cast<size_t>(l) * pts.size() + cands_[l][i].point] =
              static_cast<int>(i);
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

  bool found() const { return best_ >= 0; }
  bool exhausted() const { return exhausted_; }
  double best_cost() const { return sol_cost_[best_]; }
  int best_tag() const { return sol_tag_[best_]; }
  // The best solution's point for a label (free labels of the last run; -1: left out).
  int best_point(int label) const { return sol_assign_[static_cast<size_t>(best_) * g_.k + label]; }
  // True when some solution within the margin gives the label another point, or its point to
  // another label. A rival that merely leaves the label out does not count: whether a marker is
  // there is decided by the costs (its fit against missing_cost).
  bool ambiguous(int label) const {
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
  int64_t evals() const { return evals_; }

  // The solutions kept, and the point each gives a label (-1: left out).
  int solutions() const { return n_sol_; }
  int point(int s, int label) const { return sol_assign_[static_cast<size_t>(s) * g_.k + label]; }
  // Whether solution s names a label that solution w does not name the same: a rival to w.
  bool Disputes(int s, int w) const {
    for (int l = 0; l < g_.k; ++l)
      if (point(s, l) >= 0 && point(s, l) != point(w, l)) return true;
    return false;
  }
  // Makes solution w the best and drops its rivals, for a decision taken on other evidence.
  void Settle(int w) {
    keep_.resize(n_sol_);
    for (int s = 0; s < n_sol_; ++s) keep_[s] = s == w || !Disputes(s, w);
    best_ = w;
    Compact();
  }

  // Whether points p (label a) and q (label b) may be where they are together; adds the fit cost.
  bool Pair(int a, const Eigen::Vector3d& p, int b, const Eigen::Vector3d& q, double* cost) {
    ++evals_;
    const int k = g_.k;
    const double d = (p - q).norm();
    const int s = g_.seg_of[a * k + b];
    if (s >= 0) {
      const SegParam& sp = seg[s];
      if (d < sp.lo || d > sp.hi) return false;
      const double z = (d - sp.ref) * sp.inv_sd;
      *cost += std::min(z * z, cost_cap);
      return true;
    }
    if (d > g_.reach_hi[a * k + b] * reach_hi_scale + reach_margin) return false;
    const double lo = g_.reach_lo[a * k + b];
    return lo <= 0 || d >= lo * reach_lo_scale - reach_margin;
  }

 private:
  static constexpr int kMaxSolutions = 32;
  static constexpr size_t kShellPoints = 24;

  double Bound() const { return best_ >= 0 ? sol_cost_[best_] + margin_ : kInf; }

  // Position of label m while label l is being tried at point p.
  const Eigen::Vector3d& Pos(int m, int l, int p) const { return (*pts_)[m == l ? p : assign_[m]]; }
  bool Placed(int m, int l) const { return m == l || assign_[m] >= 0; }
  bool Connected(size_t depth) const {
    for (int m : conn_checks_[depth]) {
      if (assign_[m] < 0 || predicted_[m]) continue;
      bool any = false;
      for (const auto& [n, sg] : g_.adj[m]) any = any || assign_[n] >= 0;
      if (!any) return false;
    }
    return true;
  }
  bool AllFixedBut(const Graph::Angle& an, int l) const {
    for (int m : {an.at, an.a, an.b})
      if (m != l && fixed[m] < 0) return false;
    return true;
  }

  void Dfs(size_t depth, double cost, int missing) {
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
      const SegParam& sp = seg[g_.seg_of[l * g_.k + anchor]];
      const auto& shell = shells_[assign_[anchor]];
      auto it = std::lower_bound(shell.begin(), shell.end(),
                                 std::make_pair(static_cast<float>(sp.lo), -1));
      for (; it != shell.end() && it->first <= sp.hi; ++it) {
        ++evals_;
        const int ci = cand_index_[static_cast<size_t>(l) * pts.size() + it->second];
        if (ci < 0) continue;
        Try(depth, cands_[l][ci], cost, missing, rest);
        if (exhausted_) return;
      }
    } else {
      for (const Cand& c : cands_[l]) {
        if (cost + c.cost + rest >= Bound()) break;  // candidates are sorted by cost
        Try(depth, c, cost, missing, rest);
        if (exhausted_) return;
      }
    }
    if (missing < max_missing && cost + miss[l] + rest < Bound() && Connected(depth))
      Dfs(depth + 1, cost + miss[l], missing + 1);
  }

  // Places order_[depth] at candidate c if everything placed so far allows it, and goes on.
  void Try(size_t depth, const Cand& c, double cost, int missing, double rest) {
    const auto& pts = *pts_;
    const int l = order_[depth];
    if (used_[c.point] || cost + c.cost + rest >= Bound()) return;
    double inc = c.cost;
    for (int m : checks_[depth]) {
      const int q = assign_[m];
      if (q >= 0 && !Pair(l, pts[c.point], m, pts[q], &inc)) return;
    }
    for (int i : angle_checks_[depth]) {
      const Graph::Angle& an = g_.angles[i];
      if (Placed(an.at, l) && Placed(an.a, l) && Placed(an.b, l) &&
          !AngleOk(an, Pos(an.at, l, c.point), Pos(an.a, l, c.point), Pos(an.b, l, c.point)))
        return;
    }
    if (cost + inc + rest >= Bound()) return;
    assign_[l] = c.point;
    predicted_[l] = c.predicted;
    if (Connected(depth)) {
      used_[c.point] = 1;
      Dfs(depth + 1, cost + inc, missing);
      used_[c.point] = 0;
    }
    assign_[l] = -1;
  }

  // The cost of the free ends this solution places in the middle of a row of points: the point
  // of a marker the set does not have (a finger joint, when only the tips are worn) lies between
  // two others, where a limb's last marker has points on one side only.
  double EndPenalty() {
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

  void Record(double cost) {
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

  // Keeps the solutions marked in keep_ (the best among them), in order, at the front of the list.
  void Compact() {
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

  const Graph& g_;
  const std::vector<Eigen::Vector3d>* pts_ = nullptr;
  double margin_ = 0;
  int64_t budget_ = 0, evals_ = 0;
  bool exhausted_ = false;
  int tag_ = 0;
  std::vector<std::vector<Cand>> cands_;
  std::vector<int> assign_, order_, fixed_list_;
  std::vector<std::vector<int>> checks_, angle_checks_, conn_checks_;
  std::vector<int> depth_of_, anchor_, cand_index_;
  std::vector<std::vector<std::pair<float, int>>> shells_;  // [point] → (distance, other point)
  std::vector<double> lb_;
  std::vector<char> used_, placed_, pending_, predicted_;
  int n_sol_ = 0, best_ = -1;
  std::vector<int> sol_assign_;
  std::vector<double> sol_cost_;
  std::vector<int> sol_tag_;
  std::vector<char> keep_;             // Compact's marks, [solution]
  std::vector<Eigen::Vector3d> near_;  // EndPenalty's points around a free end
};

// How much a label's motion tells about another's, by the number of segments between them.
double HopWeight(int hops) { return hops <= 1 ? 1.0 : hops == 2 ? 0.5 : 0.25; }

}  // namespace

bool MarkerTrackerOptions::IsValid(std::string* error) const {
  auto fail = [&](const std::string& m) {
    if (error) *error = "marker tracker options: " + m;
    return false;
  };
  if (!(gate_min_mm > 0 && gate_min_mm <= gate_max_mm))
    return fail("need 0 < gate_min_mm <= gate_max_mm");
  if (!(gate_sigmas > 0)) return fail("gate_sigmas must be positive");
  if (!(gate_growth_mm >= 0)) return fail("gate_growth_mm must be >= 0");
  if (coast_frames < 1) return fail("coast_frames must be >= 1");
  if (!(reacquire_gate_mm > 0 && reacquire_gate_mm <= reacquire_max_mm))
    return fail("need 0 < reacquire_gate_mm <= reacquire_max_mm");
  if (!(reacquire_growth_mm >= 0)) return fail("reacquire_growth_mm must be >= 0");
  if (!(immediate_mm >= 0)) return fail("immediate_mm must be >= 0");
  if (!(accept_radius_mm >= 0 && accept_growth_mm >= 0 && accept_max_mm >= accept_radius_mm))
    return fail(
        "need accept_radius_mm, accept_growth_mm >= 0 and accept_max_mm >= accept_radius_mm");
  if (predict_frames < coast_frames) return fail("predict_frames must be >= coast_frames");
  if (!(length_tolerance_min_mm > 0 && length_tolerance_min_mm <= length_tolerance_mm &&
        length_sigmas > 0 && length_growth_mm >= 0))
    return fail(
        "need 0 < length_tolerance_min_mm <= length_tolerance_mm, length_sigmas > 0 and "
        "length_growth_mm >= 0");
  if (!(range_margin_mm >= 0)) return fail("range_margin_mm must be >= 0");
  if (!(swap_radius_mm >= 0)) return fail("swap_radius_mm must be >= 0");
  if (!(close_mm >= 0)) return fail("close_mm must be >= 0");
  if (!(angle_margin_deg >= 0 && angle_margin_deg <= 90))
    return fail("angle_margin_deg must be in [0, 90]");
  if (!(missing_cost > 0 && reacquire_missing_cost > 0 && ambiguity_margin >= 0))
    return fail("need missing_cost > 0, reacquire_missing_cost > 0 and ambiguity_margin >= 0");
  if (init_max_missing < 0) return fail("init_max_missing must be >= 0");
  if (init_min_labels < 1) return fail("init_min_labels must be >= 1");
  if (search_budget < 1000) return fail("search_budget must be >= 1000");
  if (fill_max_frames < 0) return fail("fill_max_frames must be >= 0");
  if (probation_frames < 0) return fail("probation_frames must be >= 0");
  if (!(follow_radius_mm > 0 && rigid_z > 0 && rigid_ratio >= 1 && rigid_samples >= 1 &&
        drift_mm > 0))
    return fail(
        "need follow_radius_mm > 0, rigid_z > 0, rigid_ratio >= 1, rigid_samples >= 1 and "
        "drift_mm > 0");
  return true;
}

int LabelledFrame::measured() const {
  int n = 0;
  for (const LabelledMarker& m : markers) n += m.state == MarkerState::kMeasured;
  return n;
}

struct MarkerTracker::Impl {
  struct Track {
    bool alive = false;                             // measured at least once since the last reset
    Eigen::Vector3d pos = Eigen::Vector3d::Zero();  // last measured, mm
    Eigen::Vector3d vel = Eigen::Vector3d::Zero();  // mm per frame
    int64_t last_frame = 0;
    int64_t found = 0;  // frame it was last found after a gap (or first)
    double err2 = 0;    // running mean of the squared prediction error, mm²
    // Where every label was when this one was last measured, for predicting it from them.
    std::vector<Eigen::Vector3d> snap;
    uint64_t snap_valid = 0;
  };
  struct SegTrack {
    bool valid = false;
    double ref = 0;     // tracked length when last measured, mm
    double rate = 0;    // its change, mm per frame (a finger flexing)
    double innov2 = 0;  // running mean of the squared difference from the expected length, mm²
    int64_t frame = 0;  // frame last measured
  };

  MarkerSet set;
  MarkerTrackerOptions o;
  Graph g;
  LabelSearch search;
  Assignment hungarian;
  std::vector<Track> tracks;
  std::vector<SegTrack> segs;
  std::vector<double> scales;  // tried at initialisation, nearest to 1 first
  double scale_step = 0;
  bool initialised = false;
  double scale = 1;
  bool have_last = false;
  int64_t last_frame = 0, now = 0;
  int64_t last_measured = 0;  // the last frame with any label measured
  Stats stats;

  // Per-frame state.
  std::vector<Eigen::Vector3d> pts;
  std::vector<char> valid;
  std::vector<int> point_label, label_point;
  std::vector<char> continuous;  // [label] matched to its own prediction this frame
  std::vector<double> gate;      // [label] gate used this frame
  std::vector<Eigen::Vector3d> pred;
  std::vector<char> has_pred;
  std::vector<int> rows, cols, col_of_point, row_col;
  // [label] found again this frame (or by Initialise) without two tight lengths to pin it: tracked,
  // but reported only when the next frame follows it (`pending` then), so that a reflection that
  // fits for a single frame is never named. A label the next frame does not confirm gets its track
  // from before back (`backup`).
  std::vector<char> held, pending;
  std::vector<Track> backup;
  // The last frame's Initialise still has to be confirmed: every label it named must be followed
  // into this frame with consistent lengths, or the whole labelling is dropped. A labelling that
  // leans on a reflection present for one frame (a hidden fingertip's label given to the thumb
  // tip, the thumb tip's to a reflection beside it) fails this.
  bool pending_init = false;
  uint64_t init_labels = 0;
  std::vector<double> cost;
  std::vector<int> chosen;
  std::vector<int> before_repair;  // [label] its point before Verify took it back
  std::vector<char> close;         // [label] its point is within close_mm of another label's
  std::vector<int> bad, good;      // [label] failed / passed length and angle checks
  // A distance followed over frames: least-squares sums for its trend, t counted back from the
  // latest frame, each older frame weighted down by kForget.
  struct Series {
    static constexpr double kForget = 0.9;
    double s0 = 0, s1 = 0, s2 = 0, sd = 0, std_ = 0;  // Σw, Σwt, Σwt², Σwd, Σwtd
    int n = 0;
    void Age() {
      s2 = kForget * (s2 + 2 * s1 + s0);
      std_ = kForget * (std_ + sd);
      s1 = kForget * (s1 + s0);
      s0 *= kForget;
      sd *= kForget;
    }
    void Add(double d) {
      s0 += 1;
      sd += d;
      ++n;
    }
    double Sxx() const { return s2 - s1 * s1 / s0; }
    double Slope() const { return (s0 * std_ - s1 * sd) / (s0 * s2 - s1 * s1); }  // per frame
  };
  // Unlabelled points followed from frame to frame, each with its distance to every label's point
  // over the frames both were measured ([entry * k + label]). Last frame's entries and the ones
  // being written; follow[p]: this frame's point p continues entry follow[p], or -1.
  struct Loose {
    std::vector<Eigen::Vector3d> pos, vel;
    std::vector<Series> dist;
    int size = 0;
    int64_t frame = 0;
  };
  // Entries kept: points within a segment's reach of the hand, the rest of a crowded frame not.
  static constexpr int kMaxLoose = 32;
  Loose loose, loose_next;
  std::vector<int> follow, near_point;
  std::vector<char> decided;  // [label] placed by PreferRigid this frame
  double loose_reach = 0;     // the longest segment's longest length, mm
  // The noise of a measured length, from how the labelled segments' lengths change frame to frame
  // (half the mean square change; a finger flexing adds to it, which errs on the safe side).
  std::vector<double> seg_len;
  std::vector<int64_t> seg_len_frame;
  double noise2 = 0;
  int64_t noise_samples = 0;
  static constexpr int kNoiseSamples = 16;  // before which the noise is not known well enough

  Impl(MarkerSet s, MarkerTrackerOptions opt)
      : set(std::move(s)), o(opt), g(set, opt.angle_margin_deg), search(g) {
    const int k = set.size();
    tracks.resize(k);
    for (Track& t : tracks) t.snap.assign(k, Eigen::Vector3d::Zero());
    backup = tracks;
    held.assign(k, 0);
    pending.assign(k, 0);
    before_repair.assign(k, -1);
    close.assign(k, 0);
    segs.resize(set.segments.size());
    // Sizes 3 % apart: the ranges of neighbouring scales overlap well within the length spread.
    const int steps =
        std::max(0, static_cast<int>(std::ceil((set.scale_max - set.scale_min) / 0.03)));
    scale_step = steps > 0 ? (set.scale_max - set.scale_min) / steps : 0;
    for (int i = 0; i <= steps; ++i) scales.push_back(set.scale_min + i * scale_step);
    std::sort(scales.begin(), scales.end(),
              [](double a, double b) { return std::abs(a - 1) < std::abs(b - 1); });
    continuous.assign(k, 0);
    gate.assign(k, 0);
    pred.assign(k, Eigen::Vector3d::Zero());
    has_pred.assign(k, 0);
    for (Loose* l : {&loose, &loose_next}) {
      l->pos.resize(kMaxLoose);
      l->vel.resize(kMaxLoose);
      l->dist.resize(static_cast<size_t>(kMaxLoose) * k);
    }
    seg_len.assign(set.segments.size(), 0);
    seg_len_frame.assign(set.segments.size(), -1);
    for (const MarkerSet::Segment& seg : set.segments)
      loose_reach = std::max(loose_reach, seg.max_mm * set.scale_max + o.range_margin_mm);
    // A free end on a point between two others costs more than leaving it out, by the margin.
    // Free ends: a chain's first or last marker that is on no other chain.
    std::vector<int> chains_of(k, 0);
    for (const MarkerSet::Chain& c : set.chains)
      for (int m : c.markers) ++chains_of[m];
    for (const MarkerSet::Chain& c : set.chains)
      for (int m : {c.markers.front(), c.markers.back()})
        if (chains_of[m] == 1 &&
            std::find(search.ends.begin(), search.ends.end(), m) == search.ends.end())
          search.ends.push_back(m);
    search.end_clearance = set.end_clearance_mm * set.scale_max;
    search.end_penalty = o.missing_cost + o.ambiguity_margin;
  }

  void Reset() {
    loose.size = 0;
    std::fill(follow.begin(), follow.end(), -1);
    for (Track& t : tracks) {
      t.alive = false;
      t.snap_valid = 0;
    }
    std::fill(pending.begin(), pending.end(), 0);
    for (SegTrack& s : segs) s.valid = false;
    initialised = false;
    pending_init = false;
    scale = 1;
  }

  double InitialErr2() const {
    const double r = o.gate_max_mm / o.gate_sigmas;
    return r * r;
  }

  double TrackGate(const Track& t, int64_t gap) const {
    return std::clamp(o.gate_sigmas * std::sqrt(t.err2), o.gate_min_mm, o.gate_max_mm) +
           o.gate_growth_mm * static_cast<double>(gap - 1);
  }

  // The length a segment should have now, and how far from it it may be.
  double Expected(const SegTrack& s) const {
    return s.ref + s.rate * static_cast<double>(std::min<int64_t>(now - s.frame, o.coast_frames));
  }
  double LengthTolerance(const SegTrack& s) const {
    return std::clamp(o.length_sigmas * std::sqrt(s.innov2), o.length_tolerance_min_mm,
                      o.length_tolerance_mm) +
           o.length_growth_mm * static_cast<double>(now - s.frame);
  }

  // The marker set's range for a segment over its whole scale range.
  void Range(int s, double* lo, double* hi) const {
    const MarkerSet::Segment& seg = set.segments[s];
    *lo = seg.min_mm * set.scale_min - o.range_margin_mm;
    *hi = seg.max_mm * set.scale_max + o.range_margin_mm;
  }

  void Assign(int l, int p) {
    label_point[l] = p;
    point_label[p] = l;
  }
  void Unassign(int l) {
    if (label_point[l] >= 0) point_label[label_point[l]] = -1;
    label_point[l] = -1;
    held[l] = 0;
  }

  // Where a missing label should be now: constant velocity for a short gap, else moved as its
  // labelled neighbours moved since it was last seen (weighted rigid fit, nearer labels count
  // more).
  bool Predict(int l, Eigen::Vector3d* out) const {
    const Track& t = tracks[l];
    if (!t.alive) return false;
    const int64_t gap = now - t.last_frame;
    if (gap > o.predict_frames) return false;
    if (gap <= o.coast_frames) {
      *out = t.pos + t.vel * static_cast<double>(gap);
      return true;
    }
    const int k = g.k;
    if (PredictFromChain(l, out)) return true;
    double wsum = 0;
    Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
    int n = 0;
    for (int m = 0; m < k; ++m) {
      if (m == l || label_point[m] < 0 || !((t.snap_valid >> m) & 1)) continue;
      const double w = HopWeight(g.hops[l * k + m]);
      ca += w * t.snap[m];
      cb += w * pts[label_point[m]];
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
        if (m == l || label_point[m] < 0 || !((t.snap_valid >> m) & 1)) continue;
        const double w = HopWeight(g.hops[l * k + m]);
        h += w * (t.snap[m] - ca) * (pts[label_point[m]] - cb).transpose();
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

  // A label moves with the segment next to it: frame from a neighbour n1, n1's own neighbour n2
  // (the axis n2→n1) and a third label n3 (the plane, e.g. the finger's flexion plane), built where
  // they were when the label was last seen and where they are now. Only the joint between the
  // label and n1 is not followed (a fingertip's DIP flexion, say).
  bool PredictFromChain(int l, Eigen::Vector3d* out) const {
    const Track& t = tracks[l];
    const int k = g.k;
    auto both = [&](int m) { return m != l && label_point[m] >= 0 && ((t.snap_valid >> m) & 1); };
    // n1: the nearest label along the segments (the neighbour, or past it when it is missing too);
    // n2: n1's neighbour farther from l.
    for (int hop = 1; hop <= 3; ++hop)
      for (int n1 = 0; n1 < k; ++n1) {
        if (g.hops[l * k + n1] != hop || !both(n1)) continue;
        for (const auto& [n2, s2] : g.adj[n1]) {
          if (n2 == l || !both(n2) || g.hops[l * k + n2] <= hop) continue;
          const Eigen::Vector3d& a1 = t.snap[n1];
          const Eigen::Vector3d& a2 = t.snap[n2];
          const Eigen::Vector3d& b1 = pts[label_point[n1]];
          const Eigen::Vector3d& b2 = pts[label_point[n2]];
          const Eigen::Vector3d ea = (a1 - a2).normalized(), eb = (b1 - b2).normalized();
          int best = -1, best_hops = 1 << 20;
          for (int m = 0; m < k; ++m) {
            if (m == n1 || m == n2 || !both(m) || g.hops[l * k + m] >= best_hops) continue;
            const Eigen::Vector3d da = t.snap[m] - a2, db = pts[label_point[m]] - b2;
            if ((da - da.dot(ea) * ea).norm() < 5 || (db - db.dot(eb) * eb).norm() < 5) continue;
            best = m;
            best_hops = g.hops[l * k + m];
          }
          if (best < 0) continue;
          auto frame = [](const Eigen::Vector3d& e1, const Eigen::Vector3d& origin,
                          const Eigen::Vector3d& p3) {
            const Eigen::Vector3d d = p3 - origin;
            const Eigen::Vector3d e2 = (d - d.dot(e1) * e1).normalized();
            Eigen::Matrix3d r;
            r << e1, e2, e1.cross(e2);
            return r;
          };
          const Eigen::Matrix3d ra = frame(ea, a2, t.snap[best]);
          const Eigen::Matrix3d rb = frame(eb, b2, pts[label_point[best]]);
          *out = b1 + rb * (ra.transpose() * (t.pos - a1));
          return true;
        }
      }
    return false;
  }

  // Step 1: labels matched to points by optimal assignment on the squared distance to their
  // predictions, within their gates. First the labels seen within coast_frames (constant
  // velocity); then, among the points left, the labels missing for longer, predicted from the
  // neighbours just matched, within the confirmation radius. A point right where a label is
  // expected goes to that label before the search of step 3 could give it to a neighbour.
  void MatchTracks() {
    const int k = g.k;
    rows.clear();
    for (int l = 0; l < k; ++l) {
      const Track& t = tracks[l];
      if (!t.alive) continue;
      const int64_t gap = now - t.last_frame;
      if (gap > o.coast_frames) continue;
      pred[l] = t.pos + t.vel * static_cast<double>(gap);
      gate[l] = TrackGate(t, gap);
      rows.push_back(l);
    }
    const size_t tracked = rows.size();
    Match(tracked);
    // Labels missing for longer, predicted from the neighbours just matched. When there are any,
    // all labels are matched again together: a hidden fingertip reappearing beside the other one
    // (two markers that merged into one blob and part again) must compete for the two points in
    // one assignment, not come second.
    bool any = false;
    for (int l = 0; l < k; ++l) {
      const Track& t = tracks[l];
      if (!t.alive || label_point[l] >= 0) continue;
      const int64_t gap = now - t.last_frame;
      if (gap <= o.coast_frames || !Predict(l, &pred[l])) continue;
      gate[l] = AcceptRadius(gap);
      rows.push_back(l);
      any = true;
    }
    if (!any) return;
    for (size_t i = 0; i < tracked; ++i) {
      Unassign(rows[i]);
      continuous[rows[i]] = 0;
    }
    Match(tracked);
  }

  double AcceptRadius(int64_t gap) const {
    return std::min(o.accept_radius_mm + o.accept_growth_mm * static_cast<double>(gap),
                    o.accept_max_mm);
  }

  double ReacquireGate(int64_t gap) const {
    return std::min(o.reacquire_gate_mm + o.reacquire_growth_mm * static_cast<double>(gap),
                    o.reacquire_max_mm);
  }

  // Assigns `rows` (labels with pred and gate set) to free points; the first `tracked` rows are
  // labels that continue their tracks, the others labels found again.
  void Match(size_t tracked) {
    if (rows.empty()) return;
    const int n = static_cast<int>(pts.size());
    cols.clear();
    col_of_point.assign(n, -1);
    for (int l : rows) {
      const double g2 = gate[l] * gate[l];
      for (int p = 0; p < n; ++p) {
        if (!valid[p] || point_label[p] >= 0 || col_of_point[p] >= 0) continue;
        if ((pts[p] - pred[l]).squaredNorm() <= g2) {
          col_of_point[p] = static_cast<int>(cols.size());
          cols.push_back(p);
        }
      }
    }
    if (cols.empty()) return;
    const int r = static_cast<int>(rows.size());
    const int c = static_cast<int>(cols.size());
    const int m = c + r;  // one "missing" column per row
    cost.assign(static_cast<size_t>(r) * m, kForbidden);
    for (int i = 0; i < r; ++i) {
      const int l = rows[i];
      const double g2 = gate[l] * gate[l];
      for (int j = 0; j < c; ++j) {
        const double d2 = (pts[cols[j]] - pred[l]).squaredNorm();
        if (d2 <= g2) cost[i * m + j] = d2 / g2;
      }
      // Missing costs as much as a point on the gate's edge.
      for (int j = c; j < m; ++j) cost[i * m + j] = 1.0;
    }
    hungarian.Solve(r, m, cost, &row_col);
    for (int i = 0; i < r; ++i) {
      const int j = row_col[i];
      if (j >= 0 && j < c && cost[i * m + j] < kForbidden) {
        Assign(rows[i], cols[j]);
        if (static_cast<size_t>(i) < tracked) {
          continuous[rows[i]] = 1;
        } else if ((pts[cols[j]] - pred[rows[i]]).norm() > o.immediate_mm) {
          held[rows[i]] = 1;
        } else {
          ++stats.reacquisitions;
        }
      }
    }
  }

  // Whether segment s may be d long: within the marker set's range and near its tracked length.
  bool SegmentFits(int s, double d) const {
    double lo, hi;
    Range(s, &lo, &hi);
    if (d < lo || d > hi) return false;
    return !segs[s].valid || std::abs(d - Expected(segs[s])) <= LengthTolerance(segs[s]);
  }

  // A chain's end (a fingertip) has one segment to tell it from a reflection beside its neighbour:
  // found again at point p (and confirmed the next frame), that length must be within half its
  // tolerance of the tracked length, where one is tracked. The neighbour is its labelled point,
  // else
  // (`searched`) the point the same search gives it, else not there to check against.
  bool EndHoldsItsLength(int l, int p, bool searched) const {
    if (g.adj[l].size() != 1) return true;
    const auto& [m, sg] = g.adj[l][0];
    const int q = label_point[m] >= 0 ? label_point[m] : searched ? search.best_point(m) : -1;
    if (q < 0 || !segs[sg].valid) return true;
    return std::abs((pts[p] - pts[q]).norm() - Expected(segs[sg])) <=
           0.5 * LengthTolerance(segs[sg]);
  }

  // Which of last frame's unlabelled points each point continues: the nearest to where it was
  // heading, and the nearest point to that one's prediction too.
  void FollowLoose() {
    const int n = static_cast<int>(pts.size());
    follow.assign(n, -1);
    if (loose.size == 0 || now != loose.frame + 1) return;
    const double r2 = o.follow_radius_mm * o.follow_radius_mm;
    near_point.assign(loose.size, -1);
    for (int e = 0; e < loose.size; ++e) {
      const Eigen::Vector3d pr = loose.pos[e] + loose.vel[e];
      double best = r2;
      for (int p = 0; p < n; ++p) {
        if (!valid[p]) continue;
        const double d2 = (pts[p] - pr).squaredNorm();
        if (d2 <= best) {
          best = d2;
          near_point[e] = p;
        }
      }
    }
    for (int e = 0; e < loose.size; ++e) {
      const int p = near_point[e];
      if (p < 0) continue;
      // p's nearest prediction must be e's.
      bool mutual = true;
      const double d2 = (pts[p] - loose.pos[e] - loose.vel[e]).squaredNorm();
      for (int f = 0; f < loose.size && mutual; ++f)
        mutual = f == e || (pts[p] - loose.pos[f] - loose.vel[f]).squaredNorm() > d2;
      if (mutual) follow[p] = e;
    }
  }

  // The noise of a measured length, from this frame's segment lengths against the last frame's.
  void MeasureNoise() {
    // A label held back last frame and followed into this one had the same point then.
    for (size_t sg = 0; sg < segs.size(); ++sg) {
      const int a = set.segments[sg].from, b = set.segments[sg].to;
      if (label_point[a] < 0 || label_point[b] < 0) continue;
      const double d = (pts[label_point[a]] - pts[label_point[b]]).norm();
      if (seg_len_frame[sg] == now - 1 && !held[a] && !held[b]) {
        double v = 0.5 * (d - seg_len[sg]) * (d - seg_len[sg]);
        if (noise_samples >= 50) v = std::min(v, 9 * noise2);  // a swap is not noise
        noise2 = noise_samples < 50 ? (noise2 * noise_samples + v) / (noise_samples + 1)
                                    : 0.98 * noise2 + 0.02 * v;
        ++noise_samples;
      }
      seg_len[sg] = d;
      seg_len_frame[sg] = now;
    }
  }

  // Keeps this frame's unlabelled points (and those of labels held back), with their distances to
  // the labels measured this frame.
  void RecordLoose() {
    const int k = g.k;
    Loose& nx = loose_next;
    nx.size = 0;
    nx.frame = now;
    // Only points a segment's length from some labelled point could ever be disputed.
    const double reach2 = loose_reach * loose_reach;
    for (int p = 0; p < static_cast<int>(pts.size()) && nx.size < kMaxLoose; ++p) {
      if (!valid[p] || (point_label[p] >= 0 && !held[point_label[p]])) continue;
      bool near = false;
      for (int l = 0; l < k && !near; ++l)
        near = label_point[l] >= 0 && (pts[p] - pts[label_point[l]]).squaredNorm() <= reach2;
      if (!near) continue;
      const int e = follow[p];
      const int i = nx.size++;
      nx.pos[i] = pts[p];
      nx.vel[i] = e >= 0 ? Eigen::Vector3d(pts[p] - loose.pos[e]) : Eigen::Vector3d::Zero();
      for (int l = 0; l < k; ++l) {
        Series& sr = nx.dist[static_cast<size_t>(i) * k + l];
        sr = e >= 0 ? loose.dist[static_cast<size_t>(e) * k + l] : Series();
        const int q = label_point[l];
        if (q < 0 || q == p || held[l]) continue;
        sr.Age();
        sr.Add((pts[p] - pts[q]).norm());
      }
    }
    std::swap(loose, loose_next);
  }

  // How the distances from label l at point p to its labelled neighbours trend, over the frames p
  // has been followed (with this frame's): the largest |slope| (mm per frame) and the largest
  // |slope| in standard errors. False where that is not known.
  bool Trend(int l, int p, double* slope, double* z) const {
    const int e = follow[p];
    if (e < 0 || noise_samples < kNoiseSamples) return false;
    *slope = *z = 0;
    bool any = false;
    for (const auto& [m, sg] : g.adj[l]) {
      const int q = label_point[m];
      if (q < 0 || held[m]) continue;
      Series sr = loose.dist[static_cast<size_t>(e) * g.k + m];
      if (sr.n < o.rigid_samples) return false;
      sr.Age();
      sr.Add((pts[p] - pts[q]).norm());
      const double b = std::abs(sr.Slope());
      // The weights are at most 1, so noise2 / Sxx bounds the slope's variance from above.
      const double se = std::sqrt(noise2 / sr.Sxx());
      *slope = std::max(*slope, b);
      *z = std::max(*z, b / std::max(se, 1e-9));
      any = true;
    }
    return any;
  }

  // The Trend of the labels search solution a places where solution b does not place them the
  // same; false where one is not known or a places none.
  bool TrendWhereDiffers(int a, int b, double* slope, double* z) const {
    *slope = *z = 0;
    bool any = false;
    for (int l : search.free_labels) {
      const int p = search.point(a, l);
      if (p < 0 || p == search.point(b, l)) continue;
      double sl, zl;
      if (!Trend(l, p, &sl, &zl)) return false;
      *slope = std::max(*slope, sl);
      *z = std::max(*z, zl);
      any = true;
    }
    return any;
  }

  // Rivals the lengths could not separate: the one that has kept its distances, where every other's
  // have plainly changed, is taken. placed[l]: it places l where a rival did not.
  void PreferRigid(std::vector<char>* placed) {
    placed->assign(g.k, 0);
    const int ns = search.solutions();
    for (int w = 0; w < ns; ++w) {
      bool wins = false;
      for (int s = 0; s < ns; ++s) {
        if (s == w || !search.Disputes(s, w)) continue;
        double slope_w, z_w, slope_s, z_s;
        wins = TrendWhereDiffers(w, s, &slope_w, &z_w) && TrendWhereDiffers(s, w, &slope_s, &z_s) &&
               z_w < o.rigid_z && z_s >= o.rigid_z && slope_s >= o.rigid_ratio * slope_w;
        if (!wins) break;
      }
      if (!wins) continue;
      for (int s = 0; s < ns; ++s) {
        if (s == w || !search.Disputes(s, w)) continue;
        for (int l : search.free_labels)
          if (search.point(w, l) >= 0 && search.point(s, l) != search.point(w, l)) (*placed)[l] = 1;
      }
      search.Settle(w);
      ++stats.rigid_decisions;
      return;
    }
  }

  // Step 2: labels whose segment lengths mostly disagree with the tracked lengths are taken back.
  void Verify(std::vector<char>* repair) {
    const int k = g.k;
    repair->assign(k, 0);
    bad.assign(k, 0);
    good.assign(k, 0);
    for (size_t s = 0; s < segs.size(); ++s) {
      const int a = set.segments[s].from, b = set.segments[s].to;
      if (label_point[a] < 0 || label_point[b] < 0) continue;
      const double d = (pts[label_point[a]] - pts[label_point[b]]).norm();
      if (SegmentFits(static_cast<int>(s), d)) {
        good[a]++;
        good[b]++;
      } else if (continuous[a] != continuous[b]) {
        // Between a label that follows its track and one just found again: the newcomer is the
        // likelier mistake.
        bad[continuous[a] ? b : a]++;
      } else {
        bad[a]++;
        bad[b]++;
      }
    }
    for (const Graph::Angle& an : g.angles) {
      const int pa = label_point[an.at], pb = label_point[an.a], pc = label_point[an.b];
      if (pa < 0 || pb < 0 || pc < 0) continue;
      const bool ok = AngleOk(an, pts[pa], pts[pb], pts[pc]);
      for (int m : {an.at, an.a, an.b}) (ok ? good : bad)[m]++;
    }
    for (int l = 0; l < k; ++l) {
      if (label_point[l] < 0 || bad[l] == 0 || bad[l] < good[l]) continue;
      (*repair)[l] = 1;
    }
    // A label whose neighbours are all missing has no length to check it, and a wrong one (a
    // reflection that took a hidden fingertip's label) keeps those neighbours from coming back, for
    // they would not fit it. Where a missing neighbour's marker is plainly there — an unlabelled
    // point within its gate that fits the neighbour's other measured segments — but does not fit
    // this label, the label is taken back and searched again with it.
    for (int l = 0; l < k; ++l) {
      if (label_point[l] < 0 || good[l] > 0 || (*repair)[l]) continue;
      for (const auto& [m, sg] : g.adj[l]) {
        if (label_point[m] >= 0) continue;
        Eigen::Vector3d p;
        if (!Predict(m, &p)) continue;
        const double r2 = std::pow(ReacquireGate(now - tracks[m].last_frame), 2);
        int q = -1;
        double best = r2;
        for (int i = 0; i < static_cast<int>(pts.size()); ++i) {
          if (!valid[i] || point_label[i] >= 0) continue;
          const double d2 = (pts[i] - p).squaredNorm();
          if (d2 <= best) {
            best = d2;
            q = i;
          }
        }
        if (q < 0) continue;
        bool fits = false;
        bool misfit = false;
        for (const auto& [n, s2] : g.adj[m]) {
          if (n == l || label_point[n] < 0) continue;
          (SegmentFits(s2, (pts[q] - pts[label_point[n]]).norm()) ? fits : misfit) = true;
        }
        if (!fits || misfit) continue;
        if (!SegmentFits(sg, (pts[q] - pts[label_point[l]]).norm())) {
          (*repair)[l] = 1;
          break;
        }
      }
    }
    // A free end on a point between two unlabelled points (the marker set's end clearance) is in
    // the middle of a limb, where a marker the set lacks took it while the end was hidden: it is
    // searched again, and the limb's last point wins it back.
    for (int l : search.ends)
      if (label_point[l] >= 0 && !(*repair)[l] && EndBetween(label_point[l])) (*repair)[l] = 1;
    // A label that lost its lengths may have swapped with a marker that passed close by (a
    // fingertip over the other): labels on points near it are searched again with it.
    const double r2 = o.swap_radius_mm * o.swap_radius_mm;
    for (int l = 0; l < k; ++l) {
      if (!(*repair)[l]) continue;
      for (int m = 0; m < k; ++m)
        if (!(*repair)[m] && label_point[m] >= 0 &&
            (pts[label_point[m]] - pts[label_point[l]]).squaredNorm() <= r2)
          (*repair)[m] = 2;
    }
    for (int l = 0; l < k; ++l)
      if ((*repair)[l]) {
        before_repair[l] = label_point[l];
        Unassign(l);
        continuous[l] = 0;
        if ((*repair)[l] == 1) ++stats.repairs;
      }
  }

  // Whether point p has unlabelled points on two opposite sides within the end clearance.
  bool EndBetween(int p) {
    if (search.end_clearance <= 0) return false;
    const double r2 = search.end_clearance * search.end_clearance;
    end_near.clear();
    for (int i = 0; i < static_cast<int>(pts.size()); ++i) {
      if (i == p || !valid[i] || point_label[i] >= 0) continue;
      const Eigen::Vector3d d = pts[i] - pts[p];
      if (d.squaredNorm() <= r2 && d.squaredNorm() > 1e-6) end_near.push_back(d);
    }
    for (size_t i = 0; i < end_near.size(); ++i)
      for (size_t j = i + 1; j < end_near.size(); ++j)
        if (end_near[i].dot(end_near[j]) < 0) return true;
    return false;
  }
  std::vector<Eigen::Vector3d> end_near;

  // Segment limits for searches while tracking: tracked lengths where known, else the marker set's.
  void TrackingSegParams() {
    for (size_t s = 0; s < segs.size(); ++s) {
      SegParam& p = search.seg[s];
      const MarkerSet::Segment& seg = set.segments[s];
      Range(static_cast<int>(s), &p.lo, &p.hi);
      if (segs[s].valid) {
        const double tol = LengthTolerance(segs[s]);
        p.ref = Expected(segs[s]);
        p.lo = std::max(p.lo, p.ref - tol);
        p.hi = std::min(p.hi, p.ref + tol);
        p.inv_sd = 2.0 / tol;  // the tolerance's edge costs 4
      } else {
        p.ref = seg.nominal_mm * scale;
        p.inv_sd = 1.0 / (seg.sd_mm * scale);
      }
    }
    search.reach_hi_scale = set.scale_max;
    search.reach_lo_scale = set.scale_min;
    search.reach_margin = o.range_margin_mm;
  }

  // Step 3: labels without a point, searched among the unlabelled points.
  void Reacquire(const std::vector<char>& repair) {
    const int k = g.k;
    const int n = static_cast<int>(pts.size());
    search.Begin(&pts, o.ambiguity_margin, o.search_budget);
    search.free_labels.clear();
    for (int l = 0; l < k; ++l) {
      search.fixed[l] = label_point[l];
      if (label_point[l] < 0) search.free_labels.push_back(l);
    }
    if (search.free_labels.empty()) return;
    TrackingSegParams();
    for (int l : search.free_labels) {
      auto& raw = search.raw[l];
      raw.clear();
      has_pred[l] = Predict(l, &pred[l]);
      const int64_t gap = now - tracks[l].last_frame;
      const double r = ReacquireGate(gap);
      gate[l] = r;
      // Found by lengths alone (no prediction, or beyond its gate), a label needs a measured
      // neighbour to measure them against: a reflection anywhere within reach of the hand must
      // not become a fingertip whose neighbour is missing too.
      bool anchored = false;
      for (const auto& [m, sg] : g.adj[l]) anchored = anchored || label_point[m] >= 0;
      const double by_lengths = o.missing_cost - o.ambiguity_margin;  // must fit them well
      double best_predicted = 9;                                      // the gate's edge
      for (int p = 0; p < n; ++p) {
        if (!valid[p] || point_label[p] >= 0) continue;
        double c = by_lengths;
        bool predicted = false;
        if (!has_pred[l] && !anchored) continue;
        if (has_pred[l]) {
          const double d = (pts[p] - pred[l]).norm();
          if (repair[l]) {
            // The track may be the wrong one (a swap): its prediction only breaks ties.
            const double z = d / o.reacquire_max_mm;
            c = std::min(z * z, 4.0);
          } else if (d <= r) {
            const double z = 3 * d / r;  // the gate's edge costs 9
            c = z * z;
            predicted = true;
          } else {
            // After a long gap the neighbours may mislead (a finger that flexed meanwhile): a point
            // beyond the gate may still be the label, if the next frame confirms it.
            if (gap <= o.coast_frames || !anchored) continue;
            c = by_lengths;
          }
        }
        raw.push_back({p, c, predicted});
        if (predicted) best_predicted = std::min(best_predicted, c);
      }
      // Leaving a label out costs more the better a point fits its prediction: otherwise a hidden
      // neighbour whose wide gate reaches that point could take it as cheaply.
      search.miss[l] = o.reacquire_missing_cost + std::max(0.0, 9.0 - best_predicted);
    }
    search.max_missing = static_cast<int>(search.free_labels.size());
    search.Run(0);
    stats.length_checks += search.evals();
    if (search.exhausted()) ++stats.exhausted_searches;
    if (!search.found() || search.exhausted()) return;
    PreferRigid(&decided);
    // Segments to labels fixed or placed by this solution whose length is within half the
    // tolerance of a length tracked until a few frames ago.
    auto tight = [&](int l) {
      int t = 0;
      const int p = search.best_point(l);
      for (const auto& [m, s] : g.adj[l]) {
        const int q = label_point[m] >= 0 ? label_point[m] : search.best_point(m);
        if (q < 0 || !segs[s].valid || now - segs[s].frame > o.coast_frames) continue;
        const double tol = std::min(LengthTolerance(segs[s]), o.length_tolerance_mm);
        if (std::abs((pts[p] - pts[q]).norm() - Expected(segs[s])) <= 0.5 * tol) ++t;
      }
      return t;
    };
    // Decide on a copy of the solution: accepting one label must not change another's count.
    chosen.assign(k, -1);
    for (int l : search.free_labels) {
      const int p = search.best_point(l);
      if (p < 0 || search.ambiguous(l)) continue;
      if (!EndHoldsItsLength(l, p, /*searched=*/true)) continue;
      // A point that has plainly not kept its distance to this label's neighbours (a still
      // reflection beside a moving finger) is not the label's marker, however well it fits now.
      double slope, z;
      if (Trend(l, p, &slope, &z) && z >= o.rigid_z && slope >= o.drift_mm) continue;
      chosen[l] = p;
      // Put back where it was (a neighbour of a swap that was not part of it): nothing new.
      if (repair[l] && before_repair[l] == p) continue;
      // A point its kept distances decided for has been followed for frames: no reflection of one.
      if (tight(l) < 2 && !decided[l]) held[l] = 1;
    }
    for (int l : search.free_labels) {
      if (chosen[l] < 0) continue;
      Assign(l, chosen[l]);
      if (!held[l] && !repair[l]) ++stats.reacquisitions;
    }
  }

  // Labels held back last frame: reported if followed into this frame, else their tracks are
  // restored. A first labelling stands only as a whole.
  void Confirm() {
    const int k = g.k;
    if (pending_init) {
      pending_init = false;
      bool kept = true;
      for (int l = 0; l < k; ++l)
        if (pending[l] && (label_point[l] < 0 || !continuous[l])) kept = false;
      if (!kept) {
        Reset();
        label_point.assign(k, -1);
        point_label.assign(pts.size(), -1);
      }
      std::fill(pending.begin(), pending.end(), 0);
      return;
    }
    for (int l = 0; l < k; ++l) {
      if (!pending[l]) continue;
      pending[l] = 0;
      if (label_point[l] >= 0 && continuous[l] &&
          EndHoldsItsLength(l, label_point[l], /*searched=*/false)) {
        ++stats.reacquisitions;
        continue;
      }
      Unassign(l);
      continuous[l] = 0;
      tracks[l] = backup[l];
    }
  }

  // Step 4: the whole hand from scratch.
  void Initialise() {
    const int k = g.k;
    const int n = static_cast<int>(pts.size());
    search.Begin(&pts, o.ambiguity_margin, o.search_budget, /*shells=*/true);
    search.free_labels.clear();
    for (int l = 0; l < k; ++l) {
      search.fixed[l] = -1;
      search.free_labels.push_back(l);
      auto& raw = search.raw[l];
      raw.clear();
      for (int p = 0; p < n; ++p)
        if (valid[p]) raw.push_back({p, 0.0});
      search.miss[l] = o.missing_cost;
    }
    search.max_missing = std::min(o.init_max_missing, k - 1);
    search.reach_margin = o.range_margin_mm;
    const double half = scale_step / 2;
    for (size_t si = 0; si < scales.size(); ++si) {
      const double s = scales[si];
      for (size_t j = 0; j < set.segments.size(); ++j) {
        const MarkerSet::Segment& seg = set.segments[j];
        SegParam& p = search.seg[j];
        p.lo = seg.min_mm * (s - half) - o.range_margin_mm;
        p.hi = seg.max_mm * (s + half) + o.range_margin_mm;
        p.ref = seg.nominal_mm * s;
        p.inv_sd = 1.0 / (seg.sd_mm * s);
      }
      search.reach_hi_scale = s + half;
      search.reach_lo_scale = s - half;
      search.Run(static_cast<int>(si));
    }
    stats.length_checks += search.evals();
    if (search.exhausted()) {
      ++stats.exhausted_searches;
      return;
    }
    if (!search.found()) return;
    int accepted = 0;
    for (int l = 0; l < k; ++l) accepted += search.best_point(l) >= 0 && !search.ambiguous(l);
    // The labels every rival agrees on are enough to start from; the others are found by the
    // tracking search (step 3), where the labels already named constrain them.
    if (accepted < std::min(o.init_min_labels, k)) return;
    Reset();
    std::fill(held.begin(), held.end(), 0);
    init_labels = 0;
    for (int l = 0; l < k; ++l)
      if (search.best_point(l) >= 0 && !search.ambiguous(l)) {
        Assign(l, search.best_point(l));
        held[l] = 1;
        init_labels |= uint64_t{1} << l;
      }
    scale = scales[search.best_tag()];
    initialised = true;
    pending_init = true;
    ++stats.initialisations;
  }

  // Updates tracks and tracked lengths with this frame's labels.
  void Commit() {
    const int k = g.k;
    const double c2 = o.close_mm * o.close_mm;
    for (int l = 0; l < k; ++l) {
      close[l] = 0;
      if (label_point[l] < 0) continue;
      for (int m = 0; m < k && !close[l]; ++m)
        if (m != l && label_point[m] >= 0 &&
            (pts[label_point[l]] - pts[label_point[m]]).squaredNorm() < c2)
          close[l] = 1;
    }
    uint64_t measured = 0;  // and confirmed: the positions other labels may be predicted from
    for (int l = 0; l < k; ++l)
      if (label_point[l] >= 0 && !held[l]) measured |= uint64_t{1} << l;
    for (int l = 0; l < k; ++l)
      if (label_point[l] >= 0 && held[l]) backup[l] = tracks[l];
    // Velocities of labels that continue their tracks, to start new tracks with.
    for (int l = 0; l < k; ++l) {
      if (label_point[l] < 0) continue;
      Track& t = tracks[l];
      const Eigen::Vector3d& p = pts[label_point[l]];
      const int64_t gap = now - t.last_frame;
      bool cont = t.alive && gap <= o.coast_frames;
      if (cont) {
        const Eigen::Vector3d pr = t.pos + t.vel * static_cast<double>(gap);
        const double e2 = (p - pr).squaredNorm();
        const double gt = TrackGate(t, gap);
        cont = e2 <= std::max(gt, o.reacquire_gate_mm) * std::max(gt, o.reacquire_gate_mm);
        if (cont) {
          t.err2 = 0.9 * t.err2 + 0.1 * std::min(e2, o.gate_max_mm * o.gate_max_mm);
          const Eigen::Vector3d v = (p - t.pos) / static_cast<double>(gap);
          t.vel = 0.6 * v + 0.4 * t.vel;
        }
      }
      continuous[l] = cont;
      t.pos = p;
    }
    for (int l = 0; l < k; ++l) {
      if (label_point[l] < 0) continue;
      Track& t = tracks[l];
      if (!continuous[l]) {
        // A new or re-acquired track moves as its continuing neighbours do.
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        int nv = 0;
        for (const auto& [m, s] : g.adj[l])
          if (label_point[m] >= 0 && continuous[m]) {
            v += tracks[m].vel;
            ++nv;
          }
        t.vel = nv ? Eigen::Vector3d(v / nv) : Eigen::Vector3d::Zero();
        t.err2 = InitialErr2();
      }
      if (!t.alive || now - t.last_frame > o.coast_frames) t.found = now;
      t.alive = true;
      t.last_frame = now;
      for (int m = 0; m < k; ++m)
        if ((measured >> m) & 1) t.snap[m] = pts[label_point[m]];
      t.snap_valid = measured;
    }
    for (size_t s = 0; s < segs.size(); ++s) {
      const int a = set.segments[s].from, b = set.segments[s].to;
      if (label_point[a] < 0 || label_point[b] < 0 || held[a] || held[b]) continue;
      // Two markers close together may have swapped labels without any length noticing yet: their
      // tracked lengths wait, so that the lengths from before judge them once they part.
      if (close[a] || close[b]) continue;
      const double d = (pts[label_point[a]] - pts[label_point[b]]).norm();
      SegTrack& st = segs[s];
      // A label just found again is judged by the lengths from before its gap: a reflection that
      // took a hidden label's place drifts off them, where following it would let it drag them.
      if (st.valid && (now - tracks[a].found < o.probation_frames ||
                       now - tracks[b].found < o.probation_frames))
        continue;
      if (!st.valid) {
        st.ref = d;
        st.rate = 0;
        const double r = o.length_tolerance_mm / o.length_sigmas;
        st.innov2 = r * r;  // starts at the widest tolerance
      } else {
        const int64_t age = now - st.frame;
        const double e = d - Expected(st);
        if (std::abs(e) > LengthTolerance(segs[s])) continue;  // not trusted
        st.ref = Expected(st) + 0.5 * e;
        st.rate = age <= o.coast_frames ? st.rate + 0.1 * e / static_cast<double>(age) : 0.0;
        st.innov2 = 0.95 * st.innov2 + 0.05 * e * e;
      }
      st.valid = true;
      st.frame = now;
    }
  }

  void Update(int64_t frame, LabelledFrame* out) {
    ++stats.frames;
    // A frame number that does not increase is taken as the next frame.
    now = !have_last ? frame : (frame > last_frame ? frame : last_frame + 1);
    have_last = true;
    last_frame = now;
    const int k = g.k;
    const int n = static_cast<int>(pts.size());
    valid.resize(n);
    for (int p = 0; p < n; ++p) valid[p] = Finite(pts[p]);
    FollowLoose();
    point_label.assign(n, -1);
    label_point.assign(k, -1);
    std::fill(continuous.begin(), continuous.end(), 0);
    pending.swap(held);
    std::fill(held.begin(), held.end(), 0);
    std::vector<char>& repair = repair_;
    repair.assign(k, 0);
    auto any_measured = [&] {
      for (int l = 0; l < k; ++l)
        if (label_point[l] >= 0) return true;
      return false;
    };
    // Nothing measured for longer than coasting: the tracks only know where the hand was, and the
    // whole hand is found again from scratch (below).
    if (initialised && now - last_measured > o.coast_frames) initialised = false;
    if (initialised) {
      MatchTracks();
      Verify(&repair);
      Confirm();
      if (initialised) Reacquire(repair);
    }
    // Nothing followed from the last frames: the hand is looked for from scratch (the tracks are
    // kept until that succeeds, so a frame without points costs nothing).
    if (!any_measured()) Initialise();
    if (any_measured()) {
      Commit();
      last_measured = now;
    }
    MeasureNoise();
    RecordLoose();

    out->frame = frame;
    out->point_labels.assign(point_label.begin(), point_label.end());
    out->markers.assign(k, LabelledMarker());
    out->tracking = false;
    for (int l = 0; l < k; ++l) {
      LabelledMarker& m = out->markers[l];
      const Track& t = tracks[l];
      if (held[l] && label_point[l] >= 0) {
        out->point_labels[label_point[l]] = kUnlabeled;
        m.frames_missing =
            backup[l].alive
                ? static_cast<int>(std::min<int64_t>(now - backup[l].last_frame, 1 << 30))
                : -1;
        continue;
      }
      if (label_point[l] >= 0) {
        m.state = MarkerState::kMeasured;
        m.point = label_point[l];
        m.position = pts[label_point[l]];
        m.frames_missing = 0;
        out->tracking = true;
        continue;
      }
      m.frames_missing =
          t.alive ? static_cast<int>(std::min<int64_t>(now - t.last_frame, 1 << 30)) : -1;
      if (o.fill_gaps && initialised && t.alive && now - t.last_frame <= o.fill_max_frames) {
        Eigen::Vector3d p;
        if (Predict(l, &p)) {
          m.state = MarkerState::kFilled;
          m.position = p;
        }
      }
    }
  }

  std::vector<char> repair_;
};

MarkerTracker::MarkerTracker(MarkerSet set, MarkerTrackerOptions options) {
  std::string error;
  if (!set.IsValid(&error)) throw InputError("marker set '" + set.name + "': " + error);
  if (!options.IsValid(&error)) throw InputError(error);
  impl_ = std::make_unique<Impl>(std::move(set), options);
}

MarkerTracker::~MarkerTracker() = default;
MarkerTracker::MarkerTracker(MarkerTracker&&) noexcept = default;
MarkerTracker& MarkerTracker::operator=(MarkerTracker&&) noexcept = default;

void MarkerTracker::Update(int64_t frame, const std::vector<Point3D>& points, LabelledFrame* out) {
  impl_->pts.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) impl_->pts[i] = points[i].position;
  impl_->Update(frame, out);
}

void MarkerTracker::Update(int64_t frame, const std::vector<Eigen::Vector3d>& positions,
                           LabelledFrame* out) {
  impl_->pts.assign(positions.begin(), positions.end());
  impl_->Update(frame, out);
}

void MarkerTracker::Reset() { impl_->Reset(); }
const MarkerSet& MarkerTracker::marker_set() const { return impl_->set; }
double MarkerTracker::scale() const { return impl_->scale; }
const MarkerTracker::Stats& MarkerTracker::stats() const { return impl_->stats; }

void MarkerTracker::SwapTracksForTesting(int a, int b) {
  std::swap(impl_->tracks[a], impl_->tracks[b]);
}

std::vector<TrackedPoint> ToTrackedPoints(const LabelledFrame& frame,
                                          const std::vector<Point3D>& points,
                                          const MarkerSet& set) {
  std::vector<TrackedPoint> out;
  out.reserve(points.size() + 2);
  for (size_t i = 0; i < points.size(); ++i) {
    TrackedPoint t;
    const int l = i < frame.point_labels.size() ? frame.point_labels[i] : kUnlabeled;
    t.label = l >= 0 ? set.label(l) : "unlabeled";
    t.position = points[i].position;
    t.cameras = points[i].cameras();
    out.push_back(std::move(t));
  }
  for (size_t l = 0; l < frame.markers.size(); ++l) {
    if (frame.markers[l].state != MarkerState::kFilled) continue;
    TrackedPoint t;
    t.label = set.label(static_cast<int>(l));
    t.position = frame.markers[l].position;
    t.filled = true;
    out.push_back(std::move(t));
  }
  return out;
}

void ToMarkerPoints(const LabelledFrame& frame, const std::vector<Point3D>& points,
                    const MarkerSet& set, std::vector<MarkerPoint>* out) {
  out->clear();
  for (size_t i = 0; i < points.size(); ++i) {
    MarkerPoint m;
    const int l = i < frame.point_labels.size() ? frame.point_labels[i] : kUnlabeled;
    m.label = l >= 0 ? set.label(l) : "unlabeled";
    m.position = points[i].position;
    m.residual_mm = points[i].residual_mm;
    m.cameras = points[i].cameras();
    out->push_back(std::move(m));
  }
  for (size_t l = 0; l < frame.markers.size(); ++l) {
    if (frame.markers[l].state != MarkerState::kFilled) continue;
    MarkerPoint m;
    m.label = set.label(static_cast<int>(l));
    m.position = frame.markers[l].position;
    m.filled = true;
    out->push_back(std::move(m));
  }
}

std::string SubjectCalibrationReport::ToText() const {
  std::ostringstream os;
  os.setf(std::ios::fixed);
  os.precision(2);
  os << "frames        " << frames << " (" << frames_used << " gave lengths)\n"
     << "scale         " << scale << " of the nominal set\n"
     << "segment    samples   median      sd     seen min..max   nominal before\n";
  for (const SegmentFit& s : segments) {
    os << "  " << s.from << "-" << s.to;
    for (size_t i = s.from.size() + s.to.size() + 1; i < 8; ++i) os << ' ';
    os << " " << s.samples << (s.learnt ? "" : " (too few: kept nominal)") << "   " << s.median_mm
       << "   " << s.sd_mm << "   " << s.min_seen_mm << ".." << s.max_seen_mm << "   "
       << s.nominal_before_mm << "\n";
  }
  return os.str();
}

MarkerSet CalibrateSubject(const std::vector<std::vector<Point3D>>& frames,
                           const MarkerSet& nominal, const SubjectCalibrationOptions& options,
                           SubjectCalibrationReport* report) {
  MarkerTracker tracker(nominal, options.tracker);
  const int k = nominal.size();
  const size_t ns = nominal.segments.size();
  std::vector<std::vector<double>> lengths(ns);
  std::vector<int> run(k, 0);
  LabelledFrame out;
  int64_t used = 0;
  for (size_t f = 0; f < frames.size(); ++f) {
    tracker.Update(static_cast<int64_t>(f), frames[f], &out);
    for (int l = 0; l < k; ++l)
      run[l] = out.markers[l].state == MarkerState::kMeasured ? run[l] + 1 : 0;
    bool any = false;
    for (size_t s = 0; s < ns; ++s) {
      const int a = nominal.segments[s].from, b = nominal.segments[s].to;
      if (run[a] < options.min_run_frames || run[b] < options.min_run_frames) continue;
      lengths[s].push_back((out.markers[a].position - out.markers[b].position).norm());
      any = true;
    }
    used += any;
  }
  // The hand's size: least squares of the medians against the nominal lengths.
  std::vector<double> median(ns, 0), sd(ns, 0), lo(ns, 0), hi(ns, 0);
  std::vector<char> learnt(ns, 0);
  double num = 0, den = 0;
  for (size_t s = 0; s < ns; ++s) {
    auto& v = lengths[s];
    if (static_cast<int>(v.size()) < options.min_samples) continue;
    std::sort(v.begin(), v.end());
    median[s] = v[v.size() / 2];
    std::vector<double> dev(v.size());
    for (size_t i = 0; i < v.size(); ++i) dev[i] = std::abs(v[i] - median[s]);
    std::nth_element(dev.begin(), dev.begin() + dev.size() / 2, dev.end());
    sd[s] = 1.4826 * dev[dev.size() / 2];
    lo[s] = v.front();
    hi[s] = v.back();
    learnt[s] = 1;
    num += median[s] * nominal.segments[s].nominal_mm;
    den += nominal.segments[s].nominal_mm * nominal.segments[s].nominal_mm;
  }
  if (den == 0)
    throw InputError(
        "subject calibration: the hand could not be labelled with confidence in any "
        "of the " +
        std::to_string(frames.size()) + " frames");
  const double scale = num / den;
  MarkerSet out_set = nominal;
  out_set.scale_min = 1 - options.scale_tolerance;
  out_set.scale_max = 1 + options.scale_tolerance;
  out_set.has_subject = true;
  out_set.subject.name = options.subject_name;
  out_set.subject.frames = used;
  out_set.subject.scale = scale;
  if (report) {
    report->frames = static_cast<int64_t>(frames.size());
    report->frames_used = used;
    report->scale = scale;
    report->segments.clear();
  }
  for (size_t s = 0; s < ns; ++s) {
    const MarkerSet::Segment& before = nominal.segments[s];
    MarkerSet::Segment& g = out_set.segments[s];
    const double smin = before.min_mm * scale, smax = before.max_mm * scale;
    if (learnt[s]) {
      g.nominal_mm = median[s];
      g.sd_mm = std::max(sd[s], options.sd_floor_fraction * before.sd_mm * scale);
      g.min_mm = std::max(0.1, std::min(lo[s] - options.margin_mm, smin));
      g.max_mm = std::max(hi[s] + options.margin_mm, smax);
    } else {
      g.nominal_mm = before.nominal_mm * scale;
      g.sd_mm = before.sd_mm * scale;
      g.min_mm = smin;
      g.max_mm = smax;
    }
    if (report) {
      SubjectCalibrationReport::SegmentFit fit;
      fit.from = nominal.label(before.from);
      fit.to = nominal.label(before.to);
      fit.samples = static_cast<int64_t>(lengths[s].size());
      fit.learnt = learnt[s];
      fit.median_mm = learnt[s] ? median[s] : g.nominal_mm;
      fit.sd_mm = learnt[s] ? sd[s] : g.sd_mm;
      fit.min_seen_mm = learnt[s] ? lo[s] : 0;
      fit.max_seen_mm = learnt[s] ? hi[s] : 0;
      fit.nominal_before_mm = before.nominal_mm;
      report->segments.push_back(fit);
    }
  }
  std::string error;
  if (!out_set.IsValid(&error))
    throw InputError("subject calibration produced a bad set: " + error);
  return out_set;
}

}  // namespace yubi
