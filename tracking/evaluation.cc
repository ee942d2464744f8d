#include "tracking/evaluation.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cmath>
#include <sstream>

namespace yubi {
namespace {

// A letter and a number: ground truth's wand (W1…) and L-frame (L1…) points (docs/formats.md).
bool Numbered(const std::string& l, char c) {
  return l.size() >= 2 && l[0] == c &&
         std::all_of(l.begin() + 1, l.end(), [](char d) { return d >= '0' && d <= '9'; });
}
bool Listed(const std::string& l, const EvaluationOptions& o) {
  return std::find(o.markers.begin(), o.markers.end(), l) != o.markers.end();
}
// Ground truth's stray objects (S1…, and any true point named S…), unless a listed marker.
bool IsStrayLabel(const std::string& l, const EvaluationOptions& o) {
  return !l.empty() && l[0] == 'S' && !Listed(l, o);
}
// A true marker: one of the listed labels, else any true point but a stray, the wand's and the
// L-frame's.
bool IsMarkerLabel(const std::string& l, const EvaluationOptions& o) {
  if (!o.markers.empty()) return Listed(l, o);
  return !l.empty() && !IsStrayLabel(l, o) && !Numbered(l, 'W') && !Numbered(l, 'L');
}
bool IsLabelled(const std::string& l) { return !l.empty() && l != "unlabeled"; }

}  // namespace

MarkerEvaluation EvaluateMarkers(const std::vector<std::vector<TrackedPoint>>& points,
                                 const std::vector<std::vector<TruthRow>>& truth,
                                 const EvaluationOptions& o) {
  MarkerEvaluation e;
  std::vector<double> errors;
  double sq_all = 0;
  const size_t frames = std::min(points.size(), truth.size());
  std::map<std::string, int64_t> wrong_run;       // per true marker: current wrong-label run
  std::map<std::string, std::string> last_label;  // per true marker: label last frame
  std::map<std::string, int64_t> gone_since;  // per true marker: frame it reappeared, unlabelled
  std::map<std::string, bool> was_visible;
  for (size_t f = 0; f < frames; ++f) {
    const auto& pts = points[f];
    const auto& gt = truth[f];
    if (gt.empty() && pts.empty()) continue;
    ++e.frames;
    for (const auto& p : pts)
      if (p.label != "unlabeled" && !p.label.empty()) e.has_labels = true;
    // Match each point to its nearest true point (markers and strays), greedily by distance.
    struct Pair {
      double d;
      size_t p, t;
    };
    std::vector<Pair> pairs;
    for (size_t i = 0; i < pts.size(); ++i)
      for (size_t t = 0; t < gt.size(); ++t) {
        const double d = (pts[i].position - gt[t].position).norm();
        if (d <= o.match_mm) pairs.push_back({d, i, t});
      }
    std::sort(pairs.begin(), pairs.end(), [](const Pair& a, const Pair& b) { return a.d < b.d; });
    std::vector<int> point_of(gt.size(), -1), truth_of(pts.size(), -1);
    // A labelled point goes to its own marker first when that is within reach: where two markers
    // merge into one point (fingertips touching), the point is right for the label it carries
    // even if the other marker is a little nearer.
    for (int same_label = 1; same_label >= 0; --same_label)
      for (const Pair& pr : pairs) {
        if (point_of[pr.t] >= 0 || truth_of[pr.p] >= 0) continue;
        if (same_label && pts[pr.p].label != gt[pr.t].label) continue;
        point_of[pr.t] = static_cast<int>(pr.p);
        truth_of[pr.p] = static_cast<int>(pr.t);
      }
    bool ghost = false;
    for (size_t i = 0; i < pts.size(); ++i) {
      if (pts[i].filled) continue;
      if (truth_of[i] < 0) {
        ++e.ghosts;
        ghost = true;
      }
    }
    if (ghost) ++e.frames_with_ghost;
    for (size_t t = 0; t < gt.size(); ++t) {
      const TruthRow& g = gt[t];
      const int pi = point_of[t];
      if (IsStrayLabel(g.label, o)) {
        if (pi >= 0) {
          ++e.strays_reconstructed;
          if (IsLabelled(pts[pi].label)) ++e.strays_labelled;
        }
        continue;
      }
      if (!IsMarkerLabel(g.label, o)) continue;
      const bool visible = g.visible_cameras.size() >= 2;
      if (visible) ++e.visible2;
      if (pi >= 0 && !pts[pi].filled) {
        if (visible) ++e.reconstructed2;
        const double d = (pts[pi].position - g.position).norm();
        errors.push_back(d);
        if (pts[pi].cameras >= static_cast<int>(g.visible_cameras.size())) {
          sq_all += d * d;
          ++e.matched_all_views;
        }
      }
      // Labels.
      const std::string got = pi >= 0 ? pts[pi].label : "";
      const bool measured = pi >= 0 && !pts[pi].filled;
      // Labels are judged where the marker has a point: one that was not reconstructed counts
      // under reconstruction (visible2 - reconstructed2), not as a labelling miss.
      if (measured) {
        if (got == g.label) {
          ++e.labelled_right;
        } else if (got.empty() || got == "unlabeled") {
          ++e.unlabelled;
        } else {
          ++e.labelled_wrong;
        }
      }
      const bool wrong = !got.empty() && got != "unlabeled" && got != g.label;
      int64_t& run = wrong_run[g.label];
      run = wrong ? run + 1 : 0;
      e.longest_wrong_run = std::max(e.longest_wrong_run, run);
      if (wrong && last_label[g.label] != got) ++e.swaps;
      last_label[g.label] = got;
      // Recovery: from the frame the marker is measurable again to its first right label.
      const bool vis_now = measured;
      if (vis_now && !was_visible[g.label]) gone_since[g.label] = static_cast<int64_t>(f);
      if (vis_now && got == g.label && gone_since.count(g.label)) {
        const int64_t r = static_cast<int64_t>(f) - gone_since[g.label];
        if (f > 0 && r >= 0) e.recovery_frames.push_back(r);
        gone_since.erase(g.label);
      }
      if (!vis_now && gone_since.count(g.label)) {
        // Seen again but never labelled right before it went: a recovery that did not happen
        // counts with the frames it was visible, so that it shows in the maximum.
        e.recovery_frames.push_back(static_cast<int64_t>(f) - gone_since[g.label]);
        ++e.unrecovered;
        gone_since.erase(g.label);
      }
      was_visible[g.label] = vis_now;
    }
  }
  // Markers still waiting for their label when the data ends.
  for (const auto& [label, since] : gone_since) {
    if (static_cast<int64_t>(frames) - since <= 0) continue;
    e.recovery_frames.push_back(static_cast<int64_t>(frames) - since);
    ++e.unrecovered;
  }
  e.matched = static_cast<int64_t>(errors.size());
  if (!errors.empty()) {
    double sq = 0;
    for (double d : errors) sq += d * d;
    e.rms_mm = std::sqrt(sq / errors.size());
    std::sort(errors.begin(), errors.end());
    e.p95_mm = errors[std::min(errors.size() - 1, size_t(0.95 * errors.size()))];
    e.max_mm = errors.back();
  }
  if (e.matched_all_views) e.rms_all_views_mm = std::sqrt(sq_all / e.matched_all_views);
  for (int64_t r : e.recovery_frames) e.recovery_max = std::max<double>(e.recovery_max, r);
  return e;
}

std::string MarkerEvaluation::ToJson() const {
  nlohmann::json j;
  j["frames"] = frames;
  j["error_mm"] = {{"rms", rms_mm},
                   {"p95", p95_mm},
                   {"max", max_mm},
                   {"matched", matched},
                   {"rms_all_views", rms_all_views_mm},
                   {"matched_all_views", matched_all_views}};
  j["reconstruction"] = {{"visible_2plus", visible2},
                         {"reconstructed", reconstructed2},
                         {"fraction", reconstructed_fraction()},
                         {"missed", visible2 - reconstructed2}};
  j["ghosts"] = {{"points", ghosts},
                 {"frames_with_ghost", frames_with_ghost},
                 {"ghost_free_fraction", ghost_free_fraction()}};
  j["strays"] = {{"reconstructed", strays_reconstructed}, {"labelled", strays_labelled}};
  if (has_labels) {
    j["labels"] = {{"right", labelled_right},
                   {"wrong", labelled_wrong},
                   {"unlabelled", unlabelled},
                   {"accuracy", label_accuracy()},
                   {"swaps", swaps},
                   {"longest_wrong_run_frames", longest_wrong_run},
                   {"recoveries", recovery_frames.size()},
                   {"unrecovered", unrecovered},
                   {"recovery_max_frames", recovery_max}};
  }
  return j.dump(2);
}

std::string MarkerEvaluation::ToText() const {
  std::ostringstream os;
  os.precision(4);
  os << "frames                 " << frames << "\n"
     << "3-D error (mm)         rms " << rms_mm << "  p95 " << p95_mm << "  max " << max_mm << "  ("
     << matched << " marker-frames)\n"
     << "  seen by all cameras  rms " << rms_all_views_mm << "  (" << matched_all_views << ")\n"
     << "reconstructed          " << reconstructed2 << " of " << visible2
     << " marker-frames seen by >= 2 cameras (" << 100 * reconstructed_fraction() << " %), missed "
     << visible2 - reconstructed2 << "\n"
     << "ghost points           " << ghosts << " in " << frames_with_ghost << " frames ("
     << 100 * ghost_free_fraction() << " % of frames ghost-free)\n"
     << "stray objects          " << strays_reconstructed << " reconstructed, " << strays_labelled
     << " labelled as markers\n";
  if (has_labels) {
    os << "labels                 " << 100 * label_accuracy() << " % right (" << labelled_right
       << " right, " << labelled_wrong << " wrong, " << unlabelled << " unlabelled)\n"
       << "swaps                  " << swaps << ", longest wrong run " << longest_wrong_run
       << " frames\n"
       << "recovery               " << recovery_frames.size() << " reappearances, max "
       << recovery_max << " frames to label, " << unrecovered << " never labelled\n";
  }
  return os.str();
}

}  // namespace yubi
