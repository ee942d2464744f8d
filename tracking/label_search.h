#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "tracking/marker_graph.h"
#include "tracking/workspace.h"

namespace yubi {

// Length limits of one segment for one search: hard range [lo, hi], and a fit cost
// min(((d - ref) * inv_sd)², cap).
struct SegmentLimits {
  double lo = 0, hi = std::numeric_limits<double>::infinity(), ref = 0, inv_sd = 0;
};

// A point a label may take in a search, with the label's own cost of it (its distance to the
// label's prediction, say).
struct LabelCandidate {
  int point;
  double cost;
  bool predicted = false;  // within the label's prediction gate: placed even with no neighbour
};

// Branch-and-bound search for the assignment of points to a set of free labels, given labels that
// are already fixed to points. Every segment between two assigned labels must be within its range
// and adds its fit cost; labels without a segment between them must respect the graph's reach; a
// free label may be left out at its missing cost (at most max_missing of them). All assignments
// within `margin` of the best are kept, so that the caller can see which labels they disagree on.
// Several runs (e.g. at different scales) may add to one set of solutions.
class LabelSearch {
 public:
  explicit LabelSearch(const MarkerGraph& g) : g_(g) {}

  // Inputs of a run, set by the caller.
  std::vector<SegmentLimits> seg;  // [segment]
  double reach_hi_scale = 1, reach_lo_scale = 1, reach_margin = 0;
  std::vector<int> fixed;                        // [label] → point, or -1
  std::vector<int> free_labels;                  // labels to search
  std::vector<std::vector<LabelCandidate>> raw;  // [label] → candidate points with their own cost
  std::vector<double> miss;                      // [label] → cost of leaving it out
  int max_missing = 0;
  double cost_cap = 9;
  // Free ends (a chain's end on no other chain) and the marker set's end clearance: a solution that
  // puts a free end on a point with points outside the solution on two opposite sides (within
  // end_clearance mm) costs end_penalty more; 0 clearance: no such cost.
  std::vector<int> ends;
  double end_clearance = 0, end_penalty = 0;
  // The marker set's workspaces (none: null): a solution that places a free end outside its
  // workspace, seen from where that workspace's frame is, is not followed further (an end already
  // fixed is not judged here). Each check counts the cubes and points it looks at against the
  // budget.
  const Workspaces* workspaces = nullptr;
  // With workspaces: a free end may be placed only with every marker of its workspace's frame (the
  // first labelling). Otherwise a rival that leaves a frame marker out may put the end anywhere the
  // lengths allow, where no workspace can judge it, and dispute the frame it left out.
  bool ends_need_frames = false;
  // How far beyond its workspace, in the workspace's radii, the search may place a free end.
  double workspace_extra_radii = 0;

  // `shells`: index the points by distance (worth it for a search over all points of a crowded
  // frame, not for one limited by prediction gates).
  void Begin(const std::vector<Eigen::Vector3d>* pts, double margin, int64_t budget,
             bool shells = false);

  // Searches with the current inputs; `tag` is remembered with each solution.
  void Run(int tag);

  bool found() const { return best_ >= 0; }
  bool exhausted() const { return exhausted_; }
  double best_cost() const { return sol_cost_[best_]; }
  int best_tag() const { return sol_tag_[best_]; }
  // The best solution's point for a label (free labels of the last run; -1: left out).
  int best_point(int label) const { return sol_assign_[static_cast<size_t>(best_) * g_.k + label]; }
  // True when some solution within the margin gives the label another point, or its point to
  // another label. A rival that merely leaves the label out does not count: whether a marker is
  // there is decided by the costs (its fit against missing_cost).
  bool ambiguous(int label) const;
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
  void Settle(int w);

  // Whether points p (label a) and q (label b) may be where they are together; adds the fit cost.
  bool Pair(int a, const Eigen::Vector3d& p, int b, const Eigen::Vector3d& q, double* cost);

 private:
  static constexpr double kInfinity = std::numeric_limits<double>::infinity();
  static constexpr int kMaxSolutions = 32;
  static constexpr size_t kShellPoints = 24;

  double Bound() const { return best_ >= 0 ? sol_cost_[best_] + margin_ : kInfinity; }

  // Position of label m while label l is being tried at point p.
  const Eigen::Vector3d& Pos(int m, int l, int p) const { return (*pts_)[m == l ? p : assign_[m]]; }
  bool Placed(int m, int l) const { return m == l || assign_[m] >= 0; }
  bool Connected(size_t depth) const;
  bool FramesKept(size_t depth) const;
  bool AllFixedBut(const MarkerGraph::Angle& an, int l) const {
    for (int m : {an.at, an.a, an.b})
      if (m != l && fixed[m] < 0) return false;
    return true;
  }

  void Dfs(size_t depth, double cost, int missing);

  // Places order_[depth] at candidate c if everything placed so far allows it, and goes on.
  void Try(size_t depth, const LabelCandidate& c, double cost, int missing, double rest);

  // The cost of the free ends this solution places in the middle of a row of points: the point
  // of a marker the set does not have (a finger joint, when only the tips are worn) lies between
  // two others, where a limb's last marker has points on one side only.
  double EndPenalty();

  void Record(double cost);

  // Keeps the solutions marked in keep_ (the best among them), in order, at the front of the list.
  void Compact();

  const MarkerGraph& g_;
  const std::vector<Eigen::Vector3d>* pts_ = nullptr;
  double margin_ = 0;
  int64_t budget_ = 0, evals_ = 0;
  bool exhausted_ = false;
  int tag_ = 0;
  std::vector<std::vector<LabelCandidate>> cands_;
  std::vector<int> assign_, order_, fixed_list_;
  std::vector<std::vector<int>> checks_, angle_checks_, conn_checks_, ws_checks_;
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

}  // namespace yubi
