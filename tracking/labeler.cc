#include "tracking/labeler.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include "tracking/assignment.h"
#include "tracking/label_search.h"
#include "tracking/labelling_frame.h"
#include "tracking/loose_points.h"
#include "tracking/marker_graph.h"
#include "tracking/segment_lengths.h"
#include "tracking/track_prediction.h"
#include "tracking/workspace.h"
#include "util/error.h"

namespace yubi {
namespace {

bool Finite(const Eigen::Vector3d& p) { return p.allFinite(); }

// How far beyond its workspace, in radii, a free end that follows its own track keeps its label,
// and a free end found again (after it was hidden) may be: a capture shows only part of where a
// fingertip can go. The first labelling keeps to the workspaces.
constexpr double kFollowedWorkspaceRadii = 2.0;
constexpr double kReacquiredWorkspaceRadii = 0.5;

// LabellingFrame::held: 1 held back by the matching of tracks, kHeldBySearch by the search
// (Confirm).
constexpr char kHeldBySearch = 2;

// The longest a segment can be: how far from the hand an unlabelled point may be disputed.
double LongestReach(const MarkerSet& set, const MarkerTrackerOptions& o) {
  double reach = 0;
  for (const MarkerSet::Segment& seg : set.segments)
    reach = std::max(reach, seg.max_mm * set.scale_max + o.graph.range_margin_mm);
  return reach;
}

}  // namespace

int LabelledFrame::measured() const {
  int n = 0;
  for (const LabelledMarker& m : markers) n += m.state == MarkerState::kMeasured;
  return n;
}

// The per-frame tracker (the steps in labeler.h), over the parts it is made of: the marker graph,
// track prediction and gates, the assignment solver, segment-length tracking and its noise, the
// label search and following unlabelled points.
struct MarkerTracker::Impl {
  // Fixed for the session.
  MarkerSet set;
  MarkerTrackerOptions o;
  MarkerGraph g;
  Workspaces workspaces;
  TrackGates gates;
  TrackPredictor predictor;
  std::vector<double> scales;  // tried at initialisation, nearest to 1 first
  double scale_step = 0;

  // Session state: what is known of the hand, carried from frame to frame.
  struct Session {
    Session(const MarkerSet& set, const MarkerTrackerOptions& o)
        : lengths(set, o),
          noise(static_cast<int>(set.segments.size())),
          loose(set.size(), o.rigidity.follow_radius_mm, LongestReach(set, o)) {}
    std::vector<MarkerTrack> tracks;
    SegmentLengths lengths;
    LengthNoise noise;
    LoosePoints loose;
    bool initialised = false;
    double scale = 1;  // the hand's size found by the first labelling
    bool have_last = false;
    int64_t last_frame = 0;
    int64_t last_measured = 0;  // the last frame with any label measured
    // [label] held back last frame, to be confirmed by this one; a label the next frame does not
    // confirm gets its track from before back (`backup`).
    std::vector<char> pending;
    std::vector<MarkerTrack> backup;
    // The last frame's Initialise still has to be confirmed: every label it named must be followed
    // into this frame with consistent lengths, or the whole labelling is dropped. A labelling that
    // leans on a reflection present for one frame (a hidden fingertip's label given to the thumb
    // tip, the thumb tip's to a reflection beside it) fails this.
    bool pending_init = false;
    uint64_t init_labels = 0;
    Stats stats;
  } ses;

  // Per-frame state: the frame's points and labels (`f.held`: [label] found again this frame, or
  // by Initialise, without two tight lengths to pin it: tracked, but reported only when the next
  // frame follows it, so that a reflection that fits for a single frame is never named), and what
  // the steps tell each other about this frame.
  LabellingFrame f;
  struct Frame {
    std::vector<char> continuous;       // [label] matched to its own prediction this frame
    std::vector<double> gate;           // [label] gate used this frame
    std::vector<Eigen::Vector3d> pred;  // [label] its prediction
    std::vector<char> has_pred;
    std::vector<int> before_repair;  // [label] its point before Verify took it back
    std::vector<char> close;         // [label] its point is within close_mm of another label's
    std::vector<char> repair;        // [label] taken back by Verify (2: as a swap's neighbour)
    std::vector<char> decided;       // [label] placed by PreferRigid this frame
  } fs;

  // Scratch: buffers reused from frame to frame, meaningless between steps.
  struct Scratch {
    Assignment hungarian;
    std::vector<int> rows, cols, col_of_point, row_col;
    std::vector<double> cost;
    std::vector<int> chosen;
    std::vector<char> kept;      // [label] a held label followed into this frame
    std::vector<int> bad, good;  // [label] failed / passed length and angle checks
    std::vector<Eigen::Vector3d> end_near;
  } tmp;
  LabelSearch search;  // the search's own buffers, and its solutions for the step that ran it

  Impl(MarkerSet s, MarkerTrackerOptions opt)
      : set(std::move(s)),
        o(opt),
        g(set, opt.graph.angle_margin_deg),
        workspaces(set),
        gates(o),
        predictor(g, o),
        ses(set, o),
        search(g) {
    const int k = set.size();
    ses.tracks.resize(k);
    for (MarkerTrack& t : ses.tracks) t.snap.assign(k, Eigen::Vector3d::Zero());
    ses.backup = ses.tracks;
    f.held.assign(k, 0);
    ses.pending.assign(k, 0);
    fs.before_repair.assign(k, -1);
    fs.close.assign(k, 0);
    // Sizes 3 % apart: the ranges of neighbouring scales overlap well within the length spread.
    const int steps =
        std::max(0, static_cast<int>(std::ceil((set.scale_max - set.scale_min) / 0.03)));
    scale_step = steps > 0 ? (set.scale_max - set.scale_min) / steps : 0;
    for (int i = 0; i <= steps; ++i) scales.push_back(set.scale_min + i * scale_step);
    std::sort(scales.begin(), scales.end(),
              [](double a, double b) { return std::abs(a - 1) < std::abs(b - 1); });
    fs.continuous.assign(k, 0);
    fs.gate.assign(k, 0);
    fs.pred.assign(k, Eigen::Vector3d::Zero());
    fs.has_pred.assign(k, 0);
    // A free end on a point between two others costs more than leaving it out, by the margin.
    search.ends = g.ends;
    search.end_clearance = set.end_clearance_mm * set.scale_max;
    search.end_penalty = o.search.missing_cost + o.search.ambiguity_margin;
    if (!workspaces.empty()) search.workspaces = &workspaces;
  }

  // Whether label l has a workspace whose frame is labelled this frame; `inside`: whether its point
  // p is in it.
  bool WorkspaceJudges(int l, int p, bool* inside, double extra_mm = 0) const {
    const int w = workspaces.Of(l);
    if (w < 0) return false;
    const int* fr = workspaces.get(w).frame;
    const int o = f.label_point[fr[0]], x = f.label_point[fr[1]], y = f.label_point[fr[2]];
    if (o < 0 || x < 0 || y < 0) return false;
    *inside = workspaces.Inside(w, f.pts[p], f.pts[o], f.pts[x], f.pts[y], extra_mm);
    return true;
  }

  void Reset() {
    ses.loose.Reset();
    for (MarkerTrack& t : ses.tracks) {
      t.alive = false;
      t.snap_valid = 0;
    }
    std::fill(ses.pending.begin(), ses.pending.end(), 0);
    ses.lengths.Reset();
    ses.initialised = false;
    ses.pending_init = false;
    ses.scale = 1;
  }

  // Where a missing label should be now (track_prediction.h).
  bool Predict(int l, Eigen::Vector3d* out) const {
    return predictor.Predict(ses.tracks, l, f, out);
  }

  // Step 1: labels matched to points by optimal assignment on the squared distance to their
  // predictions, within their gates. First the labels seen within coast_frames (constant
  // velocity); then, among the points left, the labels missing for longer, predicted from the
  // neighbours just matched, within the confirmation radius. A point right where a label is
  // expected goes to that label before the search of step 3 could give it to a neighbour.
  void MatchTracks() {
    const int k = g.k;
    tmp.rows.clear();
    for (int l = 0; l < k; ++l) {
      const MarkerTrack& t = ses.tracks[l];
      if (!t.alive) continue;
      const int64_t gap = f.now - t.last_frame;
      if (gap > o.predict.coast_frames) continue;
      fs.pred[l] = t.pos + t.vel * static_cast<double>(gap);
      fs.gate[l] = gates.Track(t, gap);
      tmp.rows.push_back(l);
    }
    const size_t tracked = tmp.rows.size();
    Match(tracked);
    // Labels missing for longer, predicted from the neighbours just matched. When there are any,
    // all labels are matched again together: a hidden fingertip reappearing beside the other one
    // (two markers that merged into one blob and part again) must compete for the two points in
    // one assignment, not come second.
    bool any = false;
    for (int l = 0; l < k; ++l) {
      const MarkerTrack& t = ses.tracks[l];
      if (!t.alive || f.label_point[l] >= 0) continue;
      const int64_t gap = f.now - t.last_frame;
      if (gap <= o.predict.coast_frames || !Predict(l, &fs.pred[l])) continue;
      fs.gate[l] = gates.Accept(gap);
      tmp.rows.push_back(l);
      any = true;
    }
    if (!any) return;
    for (size_t i = 0; i < tracked; ++i) {
      f.Unassign(tmp.rows[i]);
      fs.continuous[tmp.rows[i]] = 0;
    }
    Match(tracked);
  }

  // Assigns `rows` (labels with pred and gate set) to free points; the first `tracked` rows are
  // labels that continue their tracks, the others labels found again.
  void Match(size_t tracked) {
    if (tmp.rows.empty()) return;
    const int n = static_cast<int>(f.pts.size());
    tmp.cols.clear();
    tmp.col_of_point.assign(n, -1);
    for (int l : tmp.rows) {
      const double g2 = fs.gate[l] * fs.gate[l];
      for (int p = 0; p < n; ++p) {
        if (!f.valid[p] || f.point_label[p] >= 0 || tmp.col_of_point[p] >= 0) continue;
        if ((f.pts[p] - fs.pred[l]).squaredNorm() <= g2) {
          tmp.col_of_point[p] = static_cast<int>(tmp.cols.size());
          tmp.cols.push_back(p);
        }
      }
    }
    if (tmp.cols.empty()) return;
    const int r = static_cast<int>(tmp.rows.size());
    const int c = static_cast<int>(tmp.cols.size());
    const int m = c + r;  // one "missing" column per row
    tmp.cost.assign(static_cast<size_t>(r) * m, Assignment::kForbidden);
    for (int i = 0; i < r; ++i) {
      const int l = tmp.rows[i];
      const double g2 = fs.gate[l] * fs.gate[l];
      for (int j = 0; j < c; ++j) {
        const double d2 = (f.pts[tmp.cols[j]] - fs.pred[l]).squaredNorm();
        if (d2 <= g2) tmp.cost[i * m + j] = d2 / g2;
      }
      // Missing costs as much as a point on the gate's edge.
      for (int j = c; j < m; ++j) tmp.cost[i * m + j] = 1.0;
    }
    tmp.hungarian.Solve(r, m, tmp.cost, &tmp.row_col);
    for (int i = 0; i < r; ++i) {
      const int j = tmp.row_col[i];
      if (j >= 0 && j < c && tmp.cost[i * m + j] < Assignment::kForbidden) {
        f.Assign(tmp.rows[i], tmp.cols[j]);
        if (static_cast<size_t>(i) < tracked) {
          fs.continuous[tmp.rows[i]] = 1;
        } else if ((f.pts[tmp.cols[j]] - fs.pred[tmp.rows[i]]).norm() > o.reacquire.immediate_mm) {
          f.held[tmp.rows[i]] = 1;
        } else {
          ++ses.stats.reacquisitions;
        }
      }
    }
  }

  // A chain's end (a fingertip) has one segment to tell it from a reflection beside its neighbour:
  // found again at point p (and confirmed the next frame), that length must be within half its
  // tolerance of the tracked length, where one is tracked. The neighbour is its labelled point,
  // else (`searched`) the point the same search gives it, else not there to check against.
  bool EndHoldsItsLength(int l, int p, bool searched) const {
    if (g.adj[l].size() != 1) return true;
    const auto& [m, sg] = g.adj[l][0];
    const int q = f.label_point[m] >= 0 ? f.label_point[m] : searched ? search.best_point(m) : -1;
    if (q < 0 || !ses.lengths.track(sg).valid) return true;
    return std::abs((f.pts[p] - f.pts[q]).norm() - ses.lengths.Expected(sg, f.now)) <=
           0.5 * ses.lengths.Tolerance(sg, f.now);
  }

  // How the distances from label l at point p to its measured neighbours trend (LoosePoints);
  // false where that is not known, as before the length noise is.
  bool Trend(int l, int p, double* slope, double* z) const {
    if (!ses.noise.known()) return false;
    return ses.loose.Trend(g, l, p, f, o.rigidity.samples, ses.noise.variance(), slope, z);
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
               z_w < o.rigidity.z && z_s >= o.rigidity.z && slope_s >= o.rigidity.ratio * slope_w;
        if (!wins) break;
      }
      if (!wins) continue;
      for (int s = 0; s < ns; ++s) {
        if (s == w || !search.Disputes(s, w)) continue;
        for (int l : search.free_labels)
          if (search.point(w, l) >= 0 && search.point(s, l) != search.point(w, l)) (*placed)[l] = 1;
      }
      search.Settle(w);
      ++ses.stats.rigid_decisions;
      return;
    }
  }

  // Step 2: labels whose segment lengths mostly disagree with the tracked lengths are taken back.
  void Verify(std::vector<char>* repair) {
    const int k = g.k;
    repair->assign(k, 0);
    tmp.bad.assign(k, 0);
    tmp.good.assign(k, 0);
    for (size_t s = 0; s < set.segments.size(); ++s) {
      const int a = set.segments[s].from, b = set.segments[s].to;
      if (f.label_point[a] < 0 || f.label_point[b] < 0) continue;
      const double d = (f.pts[f.label_point[a]] - f.pts[f.label_point[b]]).norm();
      if (ses.lengths.Fits(static_cast<int>(s), d, f.now)) {
        tmp.good[a]++;
        tmp.good[b]++;
      } else if (fs.continuous[a] != fs.continuous[b]) {
        // Between a label that follows its track and one just found again: the newcomer is the
        // likelier mistake.
        tmp.bad[fs.continuous[a] ? b : a]++;
      } else {
        tmp.bad[a]++;
        tmp.bad[b]++;
      }
    }
    for (const MarkerGraph::Angle& an : g.angles) {
      const int pa = f.label_point[an.at], pb = f.label_point[an.a], pc = f.label_point[an.b];
      if (pa < 0 || pb < 0 || pc < 0) continue;
      const bool ok = AngleOk(an, f.pts[pa], f.pts[pb], f.pts[pc]);
      for (int m : {an.at, an.a, an.b}) (ok ? tmp.good : tmp.bad)[m]++;
    }
    for (int l = 0; l < k; ++l) {
      if (f.label_point[l] < 0 || tmp.bad[l] == 0 || tmp.bad[l] < tmp.good[l]) continue;
      (*repair)[l] = 1;
    }
    // A label whose neighbours are all missing has no length to check it, and a wrong one (a
    // reflection that took a hidden fingertip's label) keeps those neighbours from coming back, for
    // they would not fit it. Where a missing neighbour's marker is plainly there — an unlabelled
    // point within its gate that fits the neighbour's other measured segments — but does not fit
    // this label, the label is taken back and searched again with it.
    for (int l = 0; l < k; ++l) {
      if (f.label_point[l] < 0 || tmp.good[l] > 0 || (*repair)[l]) continue;
      for (const auto& [m, sg] : g.adj[l]) {
        if (f.label_point[m] >= 0) continue;
        Eigen::Vector3d p;
        if (!Predict(m, &p)) continue;
        const double r2 = std::pow(gates.Reacquire(f.now - ses.tracks[m].last_frame), 2);
        int q = -1;
        double best = r2;
        for (int i = 0; i < static_cast<int>(f.pts.size()); ++i) {
          if (!f.valid[i] || f.point_label[i] >= 0) continue;
          const double d2 = (f.pts[i] - p).squaredNorm();
          if (d2 <= best) {
            best = d2;
            q = i;
          }
        }
        if (q < 0) continue;
        bool fits = false;
        bool misfit = false;
        for (const auto& [n, s2] : g.adj[m]) {
          if (n == l || f.label_point[n] < 0) continue;
          (ses.lengths.Fits(s2, (f.pts[q] - f.pts[f.label_point[n]]).norm(), f.now) ? fits
                                                                                    : misfit) =
              true;
        }
        if (!fits || misfit) continue;
        if (!ses.lengths.Fits(sg, (f.pts[q] - f.pts[f.label_point[l]]).norm(), f.now)) {
          (*repair)[l] = 1;
          break;
        }
      }
    }
    // A free end outside its workspace. One that follows its own track may go twice as far again
    // beyond it (a capture shows only part of where a fingertip can go): it had to be inside to be
    // found. Judged after the steps that take back the frame's markers, and not from one of them.
    for (int l = 0; l < k; ++l) {
      const int w = workspaces.Of(l);
      if (w < 0 || f.label_point[l] < 0 || (*repair)[l]) continue;
      const int* fr = workspaces.get(w).frame;
      if ((*repair)[fr[0]] || (*repair)[fr[1]] || (*repair)[fr[2]]) continue;
      bool inside = true;
      const double extra =
          (fs.continuous[l] ? kFollowedWorkspaceRadii : kReacquiredWorkspaceRadii) *
          workspaces.get(w).radius_mm;
      if (WorkspaceJudges(l, f.label_point[l], &inside, extra) && !inside) (*repair)[l] = 1;
    }
    // A free end on a point between two unlabelled points (the marker set's end clearance) is in
    // the middle of a limb, where a marker the set lacks took it while the end was hidden: it is
    // searched again, and the limb's last point wins it back.
    for (int l : search.ends)
      if (f.label_point[l] >= 0 && !(*repair)[l] && EndBetween(f.label_point[l])) (*repair)[l] = 1;
    // A label that lost its lengths may have swapped with a marker that passed close by (a
    // fingertip over the other): labels on points near it are searched again with it.
    const double r2 = o.lengths.swap_radius_mm * o.lengths.swap_radius_mm;
    for (int l = 0; l < k; ++l) {
      if (!(*repair)[l]) continue;
      for (int m = 0; m < k; ++m)
        if (!(*repair)[m] && f.label_point[m] >= 0 &&
            (f.pts[f.label_point[m]] - f.pts[f.label_point[l]]).squaredNorm() <= r2)
          (*repair)[m] = 2;
    }
    for (int l = 0; l < k; ++l)
      if ((*repair)[l]) {
        fs.before_repair[l] = f.label_point[l];
        f.Unassign(l);
        fs.continuous[l] = 0;
        if ((*repair)[l] == 1) ++ses.stats.repairs;
      }
  }

  // Whether point p has unlabelled points on two opposite sides within the end clearance.
  bool EndBetween(int p) {
    if (search.end_clearance <= 0) return false;
    const double r2 = search.end_clearance * search.end_clearance;
    tmp.end_near.clear();
    for (int i = 0; i < static_cast<int>(f.pts.size()); ++i) {
      if (i == p || !f.valid[i] || f.point_label[i] >= 0) continue;
      const Eigen::Vector3d d = f.pts[i] - f.pts[p];
      if (d.squaredNorm() <= r2 && d.squaredNorm() > 1e-6) tmp.end_near.push_back(d);
    }
    for (size_t i = 0; i < tmp.end_near.size(); ++i)
      for (size_t j = i + 1; j < tmp.end_near.size(); ++j)
        if (tmp.end_near[i].dot(tmp.end_near[j]) < 0) return true;
    return false;
  }

  // Segment limits for searches while tracking: tracked lengths where known, else the marker set's.
  void TrackingSegmentLimitss() {
    for (size_t s = 0; s < set.segments.size(); ++s) {
      SegmentLimits& p = search.seg[s];
      const MarkerSet::Segment& seg = set.segments[s];
      ses.lengths.Range(static_cast<int>(s), &p.lo, &p.hi);
      if (ses.lengths.track(s).valid) {
        const double tol = ses.lengths.Tolerance(s, f.now);
        p.ref = ses.lengths.Expected(s, f.now);
        p.lo = std::max(p.lo, p.ref - tol);
        p.hi = std::min(p.hi, p.ref + tol);
        p.inv_sd = 2.0 / tol;  // the tolerance's edge costs 4
      } else {
        p.ref = seg.nominal_mm * ses.scale;
        p.inv_sd = 1.0 / (seg.sd_mm * ses.scale);
      }
    }
    search.reach_hi_scale = set.scale_max;
    search.reach_lo_scale = set.scale_min;
    search.reach_margin = o.graph.range_margin_mm;
  }

  // Step 3: labels without a point, searched among the unlabelled points.
  void Reacquire(const std::vector<char>& repair) {
    const int k = g.k;
    const int n = static_cast<int>(f.pts.size());
    search.Begin(&f.pts, o.search.ambiguity_margin, o.search.budget);
    search.ends_need_frames = false;
    search.workspace_extra_radii = kReacquiredWorkspaceRadii;
    search.free_labels.clear();
    for (int l = 0; l < k; ++l) {
      search.fixed[l] = f.label_point[l];
      if (f.label_point[l] < 0) search.free_labels.push_back(l);
    }
    if (search.free_labels.empty()) return;
    TrackingSegmentLimitss();
    for (int l : search.free_labels) {
      auto& raw = search.raw[l];
      raw.clear();
      fs.has_pred[l] = Predict(l, &fs.pred[l]);
      const int64_t gap = f.now - ses.tracks[l].last_frame;
      const double r = gates.Reacquire(gap);
      fs.gate[l] = r;
      // Found by lengths alone (no prediction, or beyond its gate), a label needs a measured
      // neighbour to measure them against: a reflection anywhere within reach of the hand must
      // not become a fingertip whose neighbour is missing too.
      bool anchored = false;
      for (const auto& [m, sg] : g.adj[l]) anchored = anchored || f.label_point[m] >= 0;
      const double by_lengths =
          o.search.missing_cost - o.search.ambiguity_margin;  // must fit them well
      double best_predicted = 9;                              // the gate's edge
      for (int p = 0; p < n; ++p) {
        if (!f.valid[p] || f.point_label[p] >= 0) continue;
        double c = by_lengths;
        bool predicted = false;
        if (!fs.has_pred[l] && !anchored) continue;
        if (fs.has_pred[l]) {
          const double d = (f.pts[p] - fs.pred[l]).norm();
          if (repair[l]) {
            // The track may be the wrong one (a swap): its prediction only breaks ties.
            const double z = d / o.reacquire.max_mm;
            c = std::min(z * z, 4.0);
          } else if (d <= r) {
            const double z = 3 * d / r;  // the gate's edge costs 9
            c = z * z;
            predicted = true;
          } else {
            // After a long gap the neighbours may mislead (a finger that flexed meanwhile): a point
            // beyond the gate may still be the label, if the next frame confirms it.
            if (gap <= o.predict.coast_frames || !anchored) continue;
            c = by_lengths;
          }
        }
        raw.push_back({p, c, predicted});
        if (predicted) best_predicted = std::min(best_predicted, c);
      }
      // Leaving a label out costs more the better a point fits its prediction: otherwise a hidden
      // neighbour whose wide gate reaches that point could take it as cheaply.
      search.miss[l] = o.search.reacquire_missing_cost + std::max(0.0, 9.0 - best_predicted);
    }
    search.max_missing = static_cast<int>(search.free_labels.size());
    search.Run(0);
    ses.stats.length_checks += search.evals();
    if (search.exhausted()) ++ses.stats.exhausted_searches;
    if (!search.found() || search.exhausted()) return;
    PreferRigid(&fs.decided);
    // Segments to labels fixed or placed by this solution whose length is within half the
    // tolerance of a length tracked until a few frames ago.
    auto tight = [&](int l) {
      int t = 0;
      const int p = search.best_point(l);
      for (const auto& [m, s] : g.adj[l]) {
        const int q = f.label_point[m] >= 0 ? f.label_point[m] : search.best_point(m);
        if (q < 0 || !ses.lengths.track(s).valid ||
            f.now - ses.lengths.track(s).frame > o.predict.coast_frames)
          continue;
        const double tol = std::min(ses.lengths.Tolerance(s, f.now), o.lengths.tolerance_mm);
        if (std::abs((f.pts[p] - f.pts[q]).norm() - ses.lengths.Expected(s, f.now)) <= 0.5 * tol)
          ++t;
      }
      return t;
    };
    // Decide on a copy of the solution: accepting one label must not change another's count.
    tmp.chosen.assign(k, -1);
    for (int l : search.free_labels) {
      const int p = search.best_point(l);
      if (p < 0 || search.ambiguous(l)) continue;
      if (!EndHoldsItsLength(l, p, /*searched=*/true)) continue;
      // A point that has plainly not kept its distance to this label's neighbours (a still
      // reflection beside a moving finger) is not the label's marker, however well it fits now.
      double slope, z;
      if (Trend(l, p, &slope, &z) && z >= o.rigidity.z && slope >= o.rigidity.drift_mm) continue;
      tmp.chosen[l] = p;
      // Put back where it was (a neighbour of a swap that was not part of it): nothing new.
      if (repair[l] && fs.before_repair[l] == p) continue;
      // A point its kept distances decided for has been followed for frames: no reflection of one.
      if (tight(l) < 2 && !fs.decided[l]) f.held[l] = kHeldBySearch;
    }
    for (int l : search.free_labels) {
      if (tmp.chosen[l] < 0) continue;
      f.Assign(l, tmp.chosen[l]);
      if (!f.held[l] && !repair[l]) ++ses.stats.reacquisitions;
    }
  }

  // Labels held back last frame: reported if followed into this frame, else their tracks are
  // restored. A first labelling stands only as a whole.
  void Confirm() {
    const int k = g.k;
    if (ses.pending_init) {
      ses.pending_init = false;
      bool kept = true;
      for (int l = 0; l < k; ++l)
        if (ses.pending[l] && (f.label_point[l] < 0 || !fs.continuous[l])) kept = false;
      if (!kept) {
        Reset();
        f.label_point.assign(k, -1);
        f.point_label.assign(f.pts.size(), -1);
      }
      std::fill(ses.pending.begin(), ses.pending.end(), 0);
      return;
    }
    // Labels the search held back (kHeldBySearch) were found together, as one solution: each was
    // judged with the others in place (naming two labels beats leaving one out). If one of them
    // was not followed (a reflection), the others stand on nothing and are taken back too:
    // otherwise a fingertip hidden for long could keep the other fingertip's marker, which it took
    // while a reflection beside that marker held the other's label for one frame. Labels held back
    // by the matching of tracks stand on their own.
    bool search_kept = true;
    tmp.kept.assign(k, 0);
    for (int l = 0; l < k; ++l) {
      if (!ses.pending[l]) continue;
      tmp.kept[l] = f.label_point[l] >= 0 && fs.continuous[l] &&
                    EndHoldsItsLength(l, f.label_point[l], /*searched=*/false);
      if (ses.pending[l] == kHeldBySearch) search_kept = search_kept && tmp.kept[l];
    }
    for (int l = 0; l < k; ++l) {
      if (!ses.pending[l]) continue;
      const bool kept = tmp.kept[l] && (ses.pending[l] != kHeldBySearch || search_kept);
      ses.pending[l] = 0;
      if (kept) {
        ++ses.stats.reacquisitions;
        continue;
      }
      if (f.label_point[l] >= 0) f.Unassign(l);
      fs.continuous[l] = 0;
      ses.tracks[l] = ses.backup[l];
    }
  }

  // With workspaces: whether every workspace's frame is named beyond dispute and only free ends
  // (fingertips) are in doubt. The back of the hand is then certain, and a fingertip hidden at the
  // start (or standing where either tip could be) is left to the tracking search, which places
  // each tip in its workspace of the frame already named. Without this, a session that starts
  // with one fingertip hidden and the other where either could be would name nothing at all.
  bool OnlyFingertipsInDoubt() const {
    if (workspaces.empty()) return false;
    auto certain = [&](int l) { return search.best_point(l) >= 0 && !search.ambiguous(l); };
    for (int w = 0; w < workspaces.size(); ++w)
      for (int m : workspaces.get(w).frame)
        if (!certain(m)) return false;
    for (int l = 0; l < g.k; ++l)
      if (!certain(l) && workspaces.Of(l) < 0) return false;
    return true;
  }

  // Step 4: the whole hand from scratch.
  void Initialise() {
    const int k = g.k;
    const int n = static_cast<int>(f.pts.size());
    search.Begin(&f.pts, o.search.ambiguity_margin, o.search.budget, /*shells=*/true);
    search.ends_need_frames = true;
    search.workspace_extra_radii = 0;
    search.free_labels.clear();
    for (int l = 0; l < k; ++l) {
      search.fixed[l] = -1;
      search.free_labels.push_back(l);
      auto& raw = search.raw[l];
      raw.clear();
      for (int p = 0; p < n; ++p)
        if (f.valid[p]) raw.push_back({p, 0.0});
      search.miss[l] = o.search.missing_cost;
    }
    search.max_missing = std::min(o.search.init_max_missing, k - 1);
    search.reach_margin = o.graph.range_margin_mm;
    const double half = scale_step / 2;
    for (size_t si = 0; si < scales.size(); ++si) {
      const double s = scales[si];
      for (size_t j = 0; j < set.segments.size(); ++j) {
        const MarkerSet::Segment& seg = set.segments[j];
        SegmentLimits& p = search.seg[j];
        p.lo = seg.min_mm * (s - half) - o.graph.range_margin_mm;
        p.hi = seg.max_mm * (s + half) + o.graph.range_margin_mm;
        p.ref = seg.nominal_mm * s;
        p.inv_sd = 1.0 / (seg.sd_mm * s);
      }
      search.reach_hi_scale = s + half;
      search.reach_lo_scale = s - half;
      search.Run(static_cast<int>(si));
    }
    ses.stats.length_checks += search.evals();
    if (search.exhausted()) {
      ++ses.stats.exhausted_searches;
      return;
    }
    if (!search.found()) return;
    int accepted = 0;
    for (int l = 0; l < k; ++l) accepted += search.best_point(l) >= 0 && !search.ambiguous(l);
    // The labels every rival agrees on are enough to start from; the others are found by the
    // tracking search (step 3), where the labels already named constrain them.
    if (accepted < std::min(o.search.init_min_labels, k) && !OnlyFingertipsInDoubt()) return;
    Reset();
    std::fill(f.held.begin(), f.held.end(), 0);
    ses.init_labels = 0;
    for (int l = 0; l < k; ++l)
      if (search.best_point(l) >= 0 && !search.ambiguous(l)) {
        f.Assign(l, search.best_point(l));
        f.held[l] = 1;
        ses.init_labels |= uint64_t{1} << l;
      }
    ses.scale = scales[search.best_tag()];
    ses.initialised = true;
    ses.pending_init = true;
    ++ses.stats.initialisations;
  }

  // Updates tracks and tracked lengths with this frame's labels.
  void Commit() {
    const int k = g.k;
    const double c2 = o.lengths.close_mm * o.lengths.close_mm;
    for (int l = 0; l < k; ++l) {
      fs.close[l] = 0;
      if (f.label_point[l] < 0) continue;
      for (int m = 0; m < k && !fs.close[l]; ++m)
        if (m != l && f.label_point[m] >= 0 &&
            (f.pts[f.label_point[l]] - f.pts[f.label_point[m]]).squaredNorm() < c2)
          fs.close[l] = 1;
    }
    uint64_t measured = 0;  // and confirmed: the positions other labels may be predicted from
    for (int l = 0; l < k; ++l)
      if (f.label_point[l] >= 0 && !f.held[l]) measured |= uint64_t{1} << l;
    for (int l = 0; l < k; ++l)
      if (f.label_point[l] >= 0 && f.held[l]) ses.backup[l] = ses.tracks[l];
    // Velocities of labels that continue their tracks, to start new tracks with.
    for (int l = 0; l < k; ++l) {
      if (f.label_point[l] < 0) continue;
      MarkerTrack& t = ses.tracks[l];
      const Eigen::Vector3d& p = f.pts[f.label_point[l]];
      const int64_t gap = f.now - t.last_frame;
      bool cont = t.alive && gap <= o.predict.coast_frames;
      if (cont) {
        const Eigen::Vector3d pr = t.pos + t.vel * static_cast<double>(gap);
        const double e2 = (p - pr).squaredNorm();
        const double gt = gates.Track(t, gap);
        cont = e2 <= std::max(gt, o.reacquire.gate_mm) * std::max(gt, o.reacquire.gate_mm);
        if (cont) {
          t.err2 = 0.9 * t.err2 + 0.1 * std::min(e2, o.gate.max_mm * o.gate.max_mm);
          const Eigen::Vector3d v = (p - t.pos) / static_cast<double>(gap);
          t.vel = 0.6 * v + 0.4 * t.vel;
        }
      }
      fs.continuous[l] = cont;
      t.pos = p;
    }
    for (int l = 0; l < k; ++l) {
      if (f.label_point[l] < 0) continue;
      MarkerTrack& t = ses.tracks[l];
      if (!fs.continuous[l]) {
        // A new or re-acquired track moves as its continuing neighbours do.
        Eigen::Vector3d v = Eigen::Vector3d::Zero();
        int nv = 0;
        for (const auto& [m, s] : g.adj[l])
          if (f.label_point[m] >= 0 && fs.continuous[m]) {
            v += ses.tracks[m].vel;
            ++nv;
          }
        t.vel = nv ? Eigen::Vector3d(v / nv) : Eigen::Vector3d::Zero();
        t.err2 = gates.InitialErr2();
      }
      if (!t.alive || f.now - t.last_frame > o.predict.coast_frames) t.found = f.now;
      t.alive = true;
      t.last_frame = f.now;
      for (int m = 0; m < k; ++m)
        if ((measured >> m) & 1) t.snap[m] = f.pts[f.label_point[m]];
      t.snap_valid = measured;
    }
    for (size_t s = 0; s < set.segments.size(); ++s) {
      const int a = set.segments[s].from, b = set.segments[s].to;
      if (f.label_point[a] < 0 || f.label_point[b] < 0 || f.held[a] || f.held[b]) continue;
      // Two markers close together may have swapped labels without any length noticing yet: their
      // tracked lengths wait, so that the lengths from before judge them once they part.
      if (fs.close[a] || fs.close[b]) continue;
      const double d = (f.pts[f.label_point[a]] - f.pts[f.label_point[b]]).norm();
      // A label just found again is judged by the lengths from before its gap: a reflection that
      // took a hidden label's place drifts off them, where following it would let it drag them.
      if (ses.lengths.track(static_cast<int>(s)).valid &&
          (f.now - ses.tracks[a].found < o.lengths.probation_frames ||
           f.now - ses.tracks[b].found < o.lengths.probation_frames))
        continue;
      ses.lengths.Update(static_cast<int>(s), d, f.now);
    }
  }

  void Update(int64_t frame, LabelledFrame* out) {
    ++ses.stats.frames;
    // A frame number that does not increase is taken as the next frame.
    f.now = !ses.have_last ? frame : (frame > ses.last_frame ? frame : ses.last_frame + 1);
    ses.have_last = true;
    ses.last_frame = f.now;
    const int k = g.k;
    const int n = static_cast<int>(f.pts.size());
    f.valid.resize(n);
    for (int p = 0; p < n; ++p) f.valid[p] = Finite(f.pts[p]);
    ses.loose.Follow(f);
    f.point_label.assign(n, -1);
    f.label_point.assign(k, -1);
    std::fill(fs.continuous.begin(), fs.continuous.end(), 0);
    ses.pending.swap(f.held);
    std::fill(f.held.begin(), f.held.end(), 0);
    std::vector<char>& repair = fs.repair;
    repair.assign(k, 0);
    auto any_measured = [&] {
      for (int l = 0; l < k; ++l)
        if (f.label_point[l] >= 0) return true;
      return false;
    };
    // Nothing measured for longer than coasting: the tracks only know where the hand was, and the
    // whole hand is found again from scratch (below).
    if (ses.initialised && f.now - ses.last_measured > o.predict.coast_frames)
      ses.initialised = false;
    if (ses.initialised) {
      MatchTracks();
      Verify(&repair);
      Confirm();
      if (ses.initialised) Reacquire(repair);
    }
    // Nothing followed from the last frames: the hand is looked for from scratch (the tracks are
    // kept until that succeeds, so a frame without points costs nothing).
    if (!any_measured()) Initialise();
    if (any_measured()) {
      Commit();
      ses.last_measured = f.now;
    }
    // The noise of a measured length: this frame's segment lengths against the last frame's (a
    // label held back last frame and followed into this one had the same point then).
    for (size_t s = 0; s < set.segments.size(); ++s) {
      const int a = set.segments[s].from, b = set.segments[s].to;
      if (f.label_point[a] < 0 || f.label_point[b] < 0) continue;
      ses.noise.Add(static_cast<int>(s), (f.pts[f.label_point[a]] - f.pts[f.label_point[b]]).norm(),
                    f.now, !f.held[a] && !f.held[b]);
    }
    ses.loose.Record(f);

    out->frame = frame;
    out->point_labels.assign(f.point_label.begin(), f.point_label.end());
    out->markers.assign(k, LabelledMarker());
    out->tracking = false;
    for (int l = 0; l < k; ++l) {
      LabelledMarker& m = out->markers[l];
      const MarkerTrack& t = ses.tracks[l];
      if (f.held[l] && f.label_point[l] >= 0) {
        out->point_labels[f.label_point[l]] = kUnlabeled;
        m.frames_missing =
            ses.backup[l].alive
                ? static_cast<int>(std::min<int64_t>(f.now - ses.backup[l].last_frame, 1 << 30))
                : -1;
        continue;
      }
      if (f.label_point[l] >= 0) {
        m.state = MarkerState::kMeasured;
        m.point = f.label_point[l];
        m.position = f.pts[f.label_point[l]];
        m.frames_missing = 0;
        out->tracking = true;
        continue;
      }
      m.frames_missing =
          t.alive ? static_cast<int>(std::min<int64_t>(f.now - t.last_frame, 1 << 30)) : -1;
      if (o.fill.enabled && ses.initialised && t.alive &&
          f.now - t.last_frame <= o.fill.max_frames) {
        Eigen::Vector3d p;
        if (Predict(l, &p)) {
          m.state = MarkerState::kFilled;
          m.position = p;
        }
      }
    }
  }
};

MarkerTracker::MarkerTracker(MarkerSet set, MarkerTrackerOptions options) {
  std::string error;
  if (!set.IsValid(&error)) throw InputError("marker set '" + set.name + "': " + error);
  if (const std::string p = options.Check(); !p.empty())
    throw InputError("marker tracker options: " + p);
  impl_ = std::make_unique<Impl>(std::move(set), options);
}

MarkerTracker::~MarkerTracker() = default;
MarkerTracker::MarkerTracker(MarkerTracker&&) noexcept = default;
MarkerTracker& MarkerTracker::operator=(MarkerTracker&&) noexcept = default;

void MarkerTracker::Update(int64_t frame, const std::vector<Point3D>& points, LabelledFrame* out) {
  impl_->f.pts.resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) impl_->f.pts[i] = points[i].position;
  impl_->Update(frame, out);
}

void MarkerTracker::Update(int64_t frame, const std::vector<Eigen::Vector3d>& positions,
                           LabelledFrame* out) {
  impl_->f.pts.assign(positions.begin(), positions.end());
  impl_->Update(frame, out);
}

void MarkerTracker::Reset() { impl_->Reset(); }
const MarkerSet& MarkerTracker::marker_set() const { return impl_->set; }
double MarkerTracker::scale() const { return impl_->ses.scale; }
const MarkerTracker::Stats& MarkerTracker::stats() const { return impl_->ses.stats; }

void MarkerTracker::SwapTracksForTesting(int a, int b) {
  std::swap(impl_->ses.tracks[a], impl_->ses.tracks[b]);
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

}  // namespace yubi
